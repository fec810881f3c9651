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
from . import (
    double_wishbone,
    macpherson,
    multilink_5,
    multilink_rear,
    multilink_trailing,
    semi_trailing_arm,
    twist_beam,
)
from ._builder import (
    TOE_LINK,
    TemplateSpec,
    build_axle,
    distinct_check,
    required_points,
    steered_points,
)

TEMPLATES: dict[str, TemplateSpec] = {
    "double_wishbone": double_wishbone.SPEC,
    "macpherson": macpherson.SPEC,
    "multilink_5": multilink_5.SPEC,
    "multilink_trailing": multilink_trailing.SPEC,
    "multilink_rear": multilink_rear.SPEC,
    "semi_trailing_arm": semi_trailing_arm.SPEC,
    "twist_beam": twist_beam.SPEC,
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
    "beam",
    "vehicle",
    "loadcase",
    "optimize",
    "doe",
    "fit",
)


def _hardpoints(sec: Section, spec: TemplateSpec, frame: str, side: str) -> dict:
    allowed = spec.hardpoints + spec.optional_hardpoints
    if spec.toe == "tierod":
        allowed += TOE_LINK
        steered = steered_points(spec, sec.data)
        if steered is False:
            both = [n for n in ("tierod_inner", "tierod_outer") if n in sec.data]
            if both:
                raise sec.error(
                    both[0],
                    "give the tie rod's points (a steered axle, with [steering]) or the toe "
                    "link's, toe_link_inner and toe_link_outer (an unsteered one), not both",
                )
    else:
        steered = False
    sec.check_keys(allowed, required=required_points(spec, steered))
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
    cfg.check_keys(TOP_LEVEL, required=("template", "hardpoints", "wheel", "spring"))
    template = cfg.string("template", choices=tuple(TEMPLATES))
    spec = TEMPLATES[template]
    if spec.axle is None and cfg.table("beam") is not None:
        raise cfg.error("beam", f"a cross beam belongs to template 'twist_beam', not {template!r}")
    hp = cfg.table("hardpoints", required=True)
    if steered_points(spec, hp.data) and cfg.table("steering") is None:
        raise cfg.error(
            "steering",
            "missing (required with tie rods to a rack; an unsteered axle gives "
            "toe_link_inner / toe_link_outer in [hardpoints] in place of the tie rod's points)",
        )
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
        links = ("toe_link", "toe_link_outer") if "L.toe_link_inner" in pts else ()
        bsec.check_keys(spec.bushings + links)
    steered = steered_points(spec, hp.data)
    loadcases_from_config(cfg, steered)  # report a bad [[loadcase]] when the config is loaded
    return check_design(build_axle(cfg, spec, {**pts, **rp}, mode, file), cfg)


def load(
    path,
    *,
    mode: str | None = None,
    steering=None,
    loaded_radius: float | None = None,
    unsteered: bool = False,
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
    - `unsteered`: Chrono JSON only: a rear suspension, its tie rods toe links to the body
      (no rack; a ``SemiTrailingArm`` is unsteered anyway).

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
        data, note = chrono_config(
            path, steering=steering, loaded_radius=loaded_radius, unsteered=unsteered
        )
        warn_note(note)
        return load_config(Section(data, "", str(path)), mode=mode)
    if steering is not None or loaded_radius is not None or unsteered:
        raise ConfigError(
            f"{path}: steering=, loaded_radius= and unsteered= apply to Chrono JSON files only; "
            "a TOML config gives [steering] and [wheel] loaded_radius"
        )
    cfg = read_toml(path)
    return load_config(cfg, mode=mode)


def config_steered(cfg: Section) -> bool:
    """Whether a parsed config's axle steers (tie rods to a rack; :attr:`Model.steered`);
    a config whose template or hardpoints are not valid counts as steered (load reports
    what is wrong)."""
    spec = TEMPLATES.get(str(cfg.data.get("template")))
    hp = cfg.data.get("hardpoints")
    if spec is None or not isinstance(hp, dict):
        return True
    return steered_points(spec, hp)


def load_loadcases(path) -> tuple:
    """The load cases of a config (its ``[[loadcase]]`` tables, or the standard suite; an
    unsteered axle's has no steering sweep).

    **Raises:** :class:`jaxsusp.ConfigError` naming the file, the load case and the key.
    """
    cfg = read_toml(Path(path))
    return loadcases_from_config(cfg, config_steered(cfg))
