"""Suspension templates and the config loader.

A template names the hardpoints of a left corner and the bushings it has; the shared
builder mirrors the corner, adds the rack and steering system and the optional anti-roll
bar. ``TEMPLATES`` maps the config's ``template`` value to its :class:`TemplateSpec`.
"""

from __future__ import annotations

import os
from pathlib import Path

from .._chrono import chrono_config, warn_note
from .._config import ConfigError, InputError, Section, _close_match, read_toml
from .._loadcase_config import loadcases_from_config
from .._model import Model
from .._plausibility import check_design
from .._precision import require_float64
from . import double_wishbone, macpherson, multilink_5, multilink_trailing
from ._builder import TemplateSpec, build_axle, distinct_check

TEMPLATES: dict[str, TemplateSpec] = {
    "double_wishbone": double_wishbone.SPEC,
    "macpherson": macpherson.SPEC,
    "multilink_5": multilink_5.SPEC,
    "multilink_trailing": multilink_trailing.SPEC,
}

MODES = ("elastokinematic", "kinematic")

TOP_LEVEL = (
    "template",
    "frame",
    "mode",
    "name",
    "description",
    "wheel",
    "hardpoints",
    "hardpoints_right",
    "bushings",
    "spring",
    "bump_stop",
    "rebound_stop",
    "steering",
    "arb",
    "vehicle",
    "loadcase",
    "optimize",
    "doe",
)


def _hardpoints(sec: Section, spec: TemplateSpec, frame: str, side: str) -> dict:
    allowed = spec.hardpoints + spec.optional_hardpoints
    sec.check_keys(allowed, required=spec.hardpoints)
    out = {}
    for name in sec.data:
        x, y, z = sec.vector(name)
        if frame == "iso":
            x, y = -x, -y
        out[f"{side}.{name}"] = (x, y, z)
    return out


def load_config(cfg: Section, mode: str | None = None) -> Model:
    """Build a model from a parsed config (see :func:`load`)."""
    require_float64()
    file = cfg.file
    cfg.check_keys(TOP_LEVEL, required=("template", "hardpoints", "wheel", "spring", "steering"))
    template = cfg.string("template", choices=tuple(TEMPLATES))
    spec = TEMPLATES[template]
    frame = cfg.string("frame", default="adams", choices=("adams", "iso"))
    mode = mode or cfg.string(
        "mode", default="elastokinematic", choices=("elastokinematic", "kinematic")
    )
    if mode not in ("elastokinematic", "kinematic"):
        raise ConfigError(f"{file}: mode: expected 'elastokinematic' or 'kinematic', got {mode!r}")
    cfg.string("name", default="-")
    cfg.string("description", default="-")

    pts = _hardpoints(cfg.table("hardpoints", required=True), spec, frame, "L")
    wc = pts["L.wheel_center"]
    if wc[1] >= 0:
        raise ConfigError(
            f"{file}: [hardpoints] wheel_center: the left wheel must have y < 0 in the Adams "
            f"frame (x rearward, y right), got y = {wc[1]:g} mm; for ISO coordinates set "
            'frame = "iso"'
        )
    distinct_check(file, spec, pts)
    right = cfg.table("hardpoints_right")
    if right is not None:
        rp = _hardpoints(right, spec, frame, "R")
        if set(k[2:] for k in rp) != set(k[2:] for k in pts):
            raise ConfigError(
                f"{file}: [hardpoints_right]: must list the same points as [hardpoints]"
            )
        mirrored = {f"L.{k[2:]}": (x, -y, z) for k, (x, y, z) in rp.items()}
        distinct_check(file, spec, mirrored, table="hardpoints_right")
    else:
        rp = {f"R.{k[2:]}": (x, -y, z) for k, (x, y, z) in pts.items()}
    bsec = cfg.table("bushings")
    if bsec is not None:
        bsec.check_keys(spec.bushings)
    loadcases_from_config(cfg)  # report a bad [[loadcase]] when the config is loaded
    return check_design(build_axle(cfg, spec, {**pts, **rp}, mode, file), cfg)


def load(
    path, *, mode: str | None = None, steering=None, loaded_radius: float | None = None
) -> Model:
    """Load an axle model from a TOML config or a Project Chrono::Vehicle suspension file.

    **Arguments:**

    - `path`: the config file (SPEC section 8 format; see ``configs/`` for examples), or a
      Chrono::Vehicle suspension JSON file (``.json``; converted as ``python -m
      jaxsusp.convert chrono`` does, with one :class:`ChronoWarning` naming what is dropped
      and what is assumed).
    - `mode`: override the config's ``mode`` (``"elastokinematic"`` or ``"kinematic"``;
      anything else raises :class:`jaxsusp.InputError`).
    - `steering`: Chrono JSON only: a Chrono ``RackPinion`` steering file.
    - `loaded_radius`: Chrono JSON only: the loaded radius (mm) in place of the default.

    **Returns:** a :class:`jaxsusp.Model`.

    **Raises:** :class:`jaxsusp.ConfigError` naming the file and key for any invalid entry.
    """
    if not isinstance(path, (str, os.PathLike)) or isinstance(path, bytes):
        raise InputError(
            f"jaxsusp.load: path: expected a file path (str or pathlib.Path), got "
            f"{type(path).__name__}"
        )
    if mode is not None and mode not in MODES:
        hint = _close_match(mode, MODES) if isinstance(mode, str) else None
        raise InputError(
            f"jaxsusp.load: mode: expected one of {', '.join(map(repr, MODES))} or None (the "
            f"config's), got {mode!r}" + (f" (did you mean {hint!r}?)" if hint else "")
        )
    path = Path(path)
    if path.suffix.lower() == ".json":
        data, note = chrono_config(path, steering=steering, loaded_radius=loaded_radius)
        warn_note(note)
        return load_config(Section(data, "", str(path)), mode=mode)
    if steering is not None or loaded_radius is not None:
        raise ConfigError(
            f"{path}: steering= and loaded_radius= apply to Chrono JSON files only; "
            "a TOML config gives [steering] and [wheel] loaded_radius"
        )
    cfg = read_toml(path)
    return load_config(cfg, mode=mode)


def load_loadcases(path) -> tuple:
    """The load cases of a config (its ``[[loadcase]]`` tables, or the standard suite).

    **Raises:** :class:`jaxsusp.ConfigError` naming the file, the load case and the key.
    """
    return loadcases_from_config(read_toml(Path(path)))
