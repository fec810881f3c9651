"""Design variables: hardpoint coordinates and element rates, read from ``[optimize]``.

A :class:`Design` maps a vector of variable values (config units: mm, N/mm, N*mm/deg, or a
curve's scale factor) onto a :class:`jaxsusp.Model` with :meth:`Design.apply`, differentiably,
and writes a design back as a config with :meth:`Design.write`. Everything the loader derives
from hardpoints (the rack centre, the design lengths of spring and stops, a spring's preload
from its free length) is derived again, so ``apply(x)`` equals ``load(write(x))``.

Hardpoint variables are optimised linearly between their bounds; rates and curve scales in log
space (``z = log(k / lo) / log(hi / lo)``). The optimiser works on ``z`` in ``[0, 1]``.
"""

from __future__ import annotations

import copy
import dataclasses
import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ._config import ConfigError, Section
from ._model import Bushing, Model
from ._parameters import (
    AXES,
    CURVE_BY_PATH,
    RATE_BY_PATH,
    BeamRate,
    BushingCurve,
    BushingRate,
)
from ._units import MM
from .templates._builder import derived

# Hardpoints on the centre line (y = 0), shared by both sides: they move in x and z only.
CENTRE_LINE = ("beam_shear_center",)


@dataclasses.dataclass(frozen=True)
class Variable:
    """One design variable (config units).

    - `kind`: ``"hardpoint"``, ``"rate"`` or ``"curve"`` (a scale factor on a curve's forces).
    - `path`: hardpoint name, or the config path (``"bushings.strut.stiffness.z"``).
    - `sides`: the corners it moves, ``("L", "R")`` when tied by symmetry.
    """

    name: str
    kind: str
    path: str
    lo: float
    hi: float
    init: float
    unit: str
    sides: tuple = ("L", "R")
    axis: int = 0

    @property
    def log(self) -> bool:
        return self.kind != "hardpoint"

    def to_z(self, x):
        if self.log:
            return jnp.log(x / self.lo) / math.log(self.hi / self.lo)
        return (x - self.lo) / (self.hi - self.lo)

    def from_z(self, z):
        if self.log:
            return self.lo * jnp.exp(z * math.log(self.hi / self.lo))
        return self.lo + z * (self.hi - self.lo)


VAR_KEYS = ("hardpoint", "axis", "rate", "curve", "bounds", "range", "split")


def parse_variables(sec: Section, cfg: Section, model: Model) -> tuple:
    """``[[optimize.variable]]`` tables -> Variables, every entry checked."""
    table = f"[[{sec.path.strip('[]') or 'optimize'}.variable]]"  # [optimize] or [fit]
    raw = sec.data.get("variable")
    if raw is None:
        raise sec.error("variable", f"missing: give one or more {table} tables")
    if not isinstance(raw, list) or not raw or not all(isinstance(t, dict) for t in raw):
        raise sec.error("variable", f"expected one or more {table} tables")
    out = []
    for n, data in enumerate(raw):
        v = Section(data, f"{table} #{n + 1}", sec.file)
        v.check_keys(VAR_KEYS)
        kinds = [k for k in ("hardpoint", "rate", "curve") if v.has(k)]
        if len(kinds) != 1:
            raise v.error(None, "give exactly one of 'hardpoint', 'rate' or 'curve'")
        if kinds[0] == "hardpoint":
            out.extend(_hardpoint_vars(v, cfg, model))
        else:
            out.extend(_rate_vars(v, cfg, model, kinds[0]))
    names = [x.name for x in out]
    for name in names:
        if names.count(name) > 1:
            raise sec.error("variable", f"{name} is given twice")
    return tuple(out)


def _bounds(v: Section, init: float, *, log: bool, sign: float = 1.0) -> tuple:
    """(lo, hi) from ``bounds`` (absolute) or ``range`` (relative to the initial value)."""
    if v.has("bounds") == v.has("range"):
        raise v.error(None, "give exactly one of 'bounds' (absolute) or 'range' (from initial)")
    key = "bounds" if v.has("bounds") else "range"
    a, b = v.vector(key, 2)
    if a > b:
        raise v.error(key, f"lower bound {a:g} is above upper bound {b:g}")
    if a == b:
        raise v.error(key, f"empty bound: lower and upper are both {a:g}")
    if key == "range":
        if log:
            if a <= 0:
                raise v.error(key, "a rate's range is a pair of factors > 0, e.g. [0.5, 2.0]")
            lo, hi = init * a, init * b
        else:
            lo, hi = init + a, init + b
    else:
        lo, hi = (a, b) if sign > 0 else (-b, -a)
        if log and lo <= 0:
            raise v.error(key, f"a rate's bounds must be positive, got {[a, b]}")
    if not lo - 1e-9 * abs(lo) <= init <= hi + 1e-9 * abs(hi):
        raise v.error(key, f"the initial value {init:g} lies outside the bounds [{lo:g}, {hi:g}]")
    return lo, hi


def _hardpoint_vars(v: Section, cfg: Section, model: Model) -> list:
    name = v.string("hardpoint")
    hp = cfg.data.get("hardpoints", {})
    if name not in hp:
        from difflib import get_close_matches

        m = get_close_matches(name, list(hp), n=1)
        hint = f" (did you mean '{m[0]}'?)" if m else ""
        raise v.error(
            "hardpoint", f"unknown hardpoint {name!r}{hint}; the config has {', '.join(hp)}"
        )
    axes = v.data.get("axis", ["x", "z"] if name in CENTRE_LINE else list(AXES))
    if isinstance(axes, str):
        axes = [axes]
    if not isinstance(axes, list) or not axes or any(a not in AXES for a in axes):
        raise v.error("axis", f"expected 'x', 'y', 'z' or a list of them, got {axes!r}")
    if name in CENTRE_LINE and "y" in axes:
        raise v.error("axis", f"{name} lies on the centre line (y = 0); it moves in x and z only")
    split = v.boolean("split", False)
    right = cfg.data.get("hardpoints_right", {})
    out = []
    for a in axes:
        i = AXES.index(a)
        if not split and name in right:
            mirror = -1.0 if i == 1 else 1.0
            if abs(float(right[name][i]) - mirror * float(hp[name][i])) > 1e-9:
                raise v.error(
                    "split",
                    f"{name}.{a} differs between [hardpoints] and [hardpoints_right]; "
                    "set split = true to optimise the two sides separately",
                )
        for side in ("L", "R") if split else ("LR",):
            if side == "R" and name in right:
                init = float(right[name][i])
                sign = 1.0
            else:
                init = float(hp[name][i])
                sign = -1.0 if (side == "R" and i == 1) else 1.0
                init *= sign
            lo, hi = _bounds(v, init, log=False, sign=sign)
            label = f"{name}.{a}" + {"L": " (left)", "R": " (right)", "LR": ""}[side]
            out.append(
                Variable(
                    label,
                    "hardpoint",
                    name,
                    lo,
                    hi,
                    init,
                    "mm",
                    ("L", "R") if side == "LR" else (side,),
                    i,
                )
            )
    return out


def _rate_vars(v: Section, cfg: Section, model: Model, kind: str) -> list:
    path = v.string(kind)
    parts = path.split(".")
    sides = ("L", "R")
    if v.boolean("split", False):
        raise v.error("split", "only hardpoint variables can be split; rates act on both sides")
    if kind == "rate":
        unit, init, axis = _rate_path(v, cfg, model, parts)
    else:
        unit, axis = "x", 0
        init = 1.0
        _curve_path(v, cfg, parts)
    lo, hi = _bounds(v, init, log=True)
    return [Variable(path, kind, path, lo, hi, init, unit, sides, axis)]


def _rate_path(v: Section, cfg: Section, model: Model, parts: list):
    path = ".".join(parts)
    if parts[0] == "bushings":
        if len(parts) != 4 or parts[2] not in ("stiffness", "torsional") or parts[3] not in AXES:
            raise v.error(
                "rate",
                f"expected 'bushings.NAME.stiffness.x|y|z' or '...torsional.x|y|z', got {path!r}",
            )
        b = cfg.data.get("bushings", {}).get(parts[1])
        if not isinstance(b, dict):
            names = ", ".join(cfg.data.get("bushings", {}))
            raise v.error("rate", f"no bushing {parts[1]!r} in [bushings] (it has {names})")
        if model.meta("mode") == "kinematic" or b.get("rigid", False):
            raise v.error(
                "rate", f"bushing {parts[1]!r} is rigid in this model; its rate is unused"
            )
        ax = AXES.index(parts[3])
        curve = f"curve_{'r' if parts[2] == 'torsional' else ''}{parts[3]}"
        if curve in b:
            raise v.error(
                "rate",
                f"{path}: the bushing has {curve}, which replaces this rate; "
                f"optimise curve = 'bushings.{parts[1]}.{curve}' (a scale factor) instead",
            )
        if ax < 2:
            frames = {
                getattr(e, "frame", None)
                for e in model.elements
                if e.name.split(".", 1)[-1] == parts[1]
            }
            if "any" in frames:
                raise v.error(
                    "rate",
                    f"{path} varies one radial rate of bushing {parts[1]!r}, whose axis is "
                    "between the default frames for near-vertical and horizontal axes; give "
                    "the bushing x_axis or x_point so that its radial axes are defined",
                )
        unit = "N/mm" if parts[2] == "stiffness" else "N*mm/deg"
        return unit, float(b[parts[2]][ax]), ax
    if parts[0] == "beam":
        if len(parts) != 3 or parts[1] not in ("stiffness", "torsional") or parts[2] not in AXES:
            raise v.error(
                "rate", f"expected 'beam.stiffness.x|y|z' or 'beam.torsional.x|y|z', got {path!r}"
            )
        beam = cfg.data.get("beam")
        if not isinstance(beam, dict) or parts[1] not in beam:
            raise v.error("rate", f"{path}: the config has no [beam] {parts[1]}")
        unit = "N/mm" if parts[1] == "stiffness" else "N*mm/deg"
        ax = AXES.index(parts[2])
        return unit, float(beam[parts[1]][ax]), ax
    rate = RATE_BY_PATH.get(path)
    if rate is None:
        known = ", ".join(RATE_BY_PATH)
        raise v.error(
            "rate", f"unknown rate {path!r}; expected bushings.NAME.stiffness.x|y|z, ... or {known}"
        )
    table = cfg.data.get(parts[0], {})
    if parts[1] not in table:
        raise v.error("rate", f"{path}: the config has no {parts[1]} in [{parts[0]}]")
    return rate.unit, float(table[parts[1]]), 0


def _curve_path(v: Section, cfg: Section, parts: list):
    path = ".".join(parts)
    if parts[0] == "bushings" and len(parts) == 3:
        b = cfg.data.get("bushings", {}).get(parts[1])
        if not isinstance(b, dict) or parts[2] not in b or not parts[2].startswith("curve_"):
            raise v.error("curve", f"no curve {path!r} in the config")
        return
    if path not in CURVE_BY_PATH or parts[1] not in cfg.data.get(parts[0], {}):
        raise v.error("curve", f"no curve {path!r} in the config")


# --------------------------------------------------------------------------- apply / write


def _set_point(model: Model, key: str, axis: int, value) -> Model:
    pts = dict(model.points)
    pts[key] = pts[key].at[axis].set(value)
    return eqx.tree_at(lambda m: m.points, model, pts)


def parameter(v: Variable):
    """The registry entry (:mod:`jaxsusp._parameters`) a rate or curve variable acts through."""
    parts = v.path.split(".")
    if parts[0] == "bushings":
        if v.kind == "rate":
            return BushingRate(parts[1], parts[2], v.axis)
        return BushingCurve(parts[1], parts[2])
    if parts[0] == "beam":
        return BeamRate(parts[1], v.axis)
    return (RATE_BY_PATH if v.kind == "rate" else CURVE_BY_PATH)[v.path]


class Design(eqx.Module):
    """The design variables of a config and how they act on its model.

    An equinox Module: the model's arrays are data (a jit-compiled function of a design takes
    them as inputs, not as constants), the variables and the config are static (compared by
    value: designs read from the same config text share their compilations).
    """

    model: Model
    x0: np.ndarray  # the variables' initial values (config units)
    variables: tuple = eqx.field(static=True)
    cfg: Section = eqx.field(static=True)
    iso: bool = eqx.field(static=True)
    free_length: bool = eqx.field(static=True)

    def __init__(self, cfg: Section, model: Model, variables: tuple):
        self.cfg = cfg
        self.model = model
        self.variables = tuple(variables)
        self.iso = cfg.data.get("frame") == "iso"
        self.free_length = "free_length" in cfg.data.get("spring", {})
        self.x0 = np.array([v.init for v in variables])

    @property
    def names(self) -> list:
        return [v.name for v in self.variables]

    def to_z(self, x):
        return jnp.stack([v.to_z(x[i]) for i, v in enumerate(self.variables)])

    def from_z(self, z):
        return jnp.stack([v.from_z(z[i]) for i, v in enumerate(self.variables)])

    def apply(self, x) -> Model:
        """The model with the variables at `x` (config units), derived values refreshed."""
        m = self.model
        for i, v in enumerate(self.variables):
            m = self._apply_one(m, v, x[i])
        return self._refresh(m)

    def _apply_one(self, m: Model, v: Variable, x) -> Model:
        if v.kind == "hardpoint":
            sign = -1.0 if (self.iso and v.axis < 2) else 1.0
            for s in v.sides:
                # Tied right side: mirrored in y (the left value, negated for y).
                mirror = -1.0 if (len(v.sides) == 2 and s == "R" and v.axis == 1) else 1.0
                m = _set_point(m, f"{s}.{v.path}", v.axis, sign * mirror * x * MM)
            return m
        p = parameter(v)
        if isinstance(p, (BushingRate, BushingCurve, BeamRate)):
            return p.apply(m, x, v.sides)
        return p.apply(m, x)

    def _refresh(self, m: Model) -> Model:
        """Recompute what the loader derives from hardpoints (the loader's own functions)."""
        free = float(self.cfg.data["spring"]["free_length"]) if self.free_length else None
        return derived(m, free)

    # -- writing a design back

    def config_data(self, x) -> dict:
        """The config's TOML data with the variables at `x` (the input is not modified)."""
        data = copy.deepcopy(self.cfg.data)
        x = [float(v) for v in np.asarray(x)]
        split = []
        for v, val in zip(self.variables, x):
            if v.kind == "hardpoint":
                if len(v.sides) == 1:
                    split.append((v, val))
                    continue
                data["hardpoints"][v.path][v.axis] = val
                if v.path in data.get("hardpoints_right", {}):
                    data["hardpoints_right"][v.path][v.axis] = -val if v.axis == 1 else val
            else:
                parameter(v).write(data, val)
        if split and "hardpoints_right" not in data:
            # The right corner becomes its own table: the mirror of the (updated) left one.
            data["hardpoints_right"] = {
                k: [p[0], -p[1], p[2]] for k, p in copy.deepcopy(data["hardpoints"]).items()
            }
        for v, val in split:
            table = "hardpoints" if v.sides == ("L",) else "hardpoints_right"
            data[table][v.path][v.axis] = val
        return data

    def rounded(self, x):
        """`x` as written to a config: hardpoints to 1e-4 mm, rates to 7 significant digits."""
        out = []
        for v, val in zip(self.variables, np.asarray(x, float)):
            if v.kind == "hardpoint":
                r = round(float(val), 4)
            else:
                r = float(f"{float(val):.7g}")
            out.append(min(max(r, v.lo), v.hi))
        return np.asarray(out)

    def write(self, x, path, header: str = ""):
        """Write the design at `x` as a loadable config (atomically; never over the input)."""
        from pathlib import Path

        from ._files import write_text
        from ._toml import dumps

        path = Path(path)
        if path.resolve() == Path(self.cfg.file).resolve():
            raise ConfigError(f"{path}: refusing to overwrite the input config")
        text = dumps(self.config_data(self.rounded(x)), header=header)
        write_text(path, text)


def bushing_names(model: Model) -> list:
    return sorted({e.name[2:] for e in model.elements if isinstance(e, Bushing)})


__all__ = ["Design", "Variable", "parse_variables", "bushing_names"]
