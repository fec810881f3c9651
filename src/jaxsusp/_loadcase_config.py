"""``[[loadcase]]`` tables of a config: parsed and checked into :class:`~jaxsusp.LoadCase`
data (SPEC section 3). Config layer only: nothing here imports the solver."""

from __future__ import annotations

import numpy as np

from ._config import ConfigError, InputError, Section
from ._loadcases import (
    FORCE_TYPES,
    LOAD_KEYS,
    MAX_STEPS,
    OPPOSED_TYPES,
    SIDES,
    TRAVEL_TYPES,
    TYPES,
    LoadCase,
    default_loadcases,
    unsteered_problem,
)


def loadcases_from_config(cfg: Section, steered: bool = True) -> tuple:
    """``[[loadcase]]`` tables of a config, or the default suite when there are none;
    without `steered` (an axle without a rack) a case that steers is refused, and the
    default suite has no steering sweep."""
    raw = cfg.data.get("loadcase")
    if raw is None:
        return default_loadcases(steered=steered)
    if not isinstance(raw, list) or not all(isinstance(t, dict) for t in raw) or not raw:
        raise cfg.error("loadcase", "expected one or more [[loadcase]] tables")
    out, names = [], set()
    for i, data in enumerate(raw):
        sec = Section(data, f"[[loadcase]] #{i + 1}", cfg.file)
        case = parse_case(sec)
        if not steered and (why := unsteered_problem(case)) is not None:
            raise sec.error(None, why)
        if case.name in names:
            raise sec.error("name", f"duplicate load case name {case.name!r}")
        names.add(case.name)
        out.append(case)
    return tuple(out)


CASE_KEYS = (
    "name",
    "type",
    "range",
    "steps",
    "values",
    "side",
    "wheel_travel",
    "rack_travel",
    "steering_wheel_angle",
    "input",
    "wheels",
    "loads",
)


def parse_case(sec: Section) -> LoadCase:
    """One ``[[loadcase]]`` table (also ``[[optimize.loadcase]]``)."""
    sec.check_keys(CASE_KEYS, required=("name", "type"))
    name = sec.string("name")
    if not name.replace("_", "").replace("-", "").isalnum():
        raise sec.error("name", f"use letters, digits, '_' or '-' (a file name), got {name!r}")
    kind = sec.path.split(" ")[0]  # [[loadcase]] or [[optimize.loadcase]]
    sec.path = f"{kind} '{name}'"
    typ = sec.string("type", choices=TYPES)
    if sec.has("values"):
        if sec.has("range"):
            raise sec.error("values", "give either 'values' or 'range', not both")
        v = sec.data["values"]
        if not isinstance(v, list) or len(v) < 2:
            raise sec.error("values", f"expected a list of at least 2 numbers, got {v!r}")
        if len(v) > MAX_STEPS:
            raise sec.error("values", f"at most {MAX_STEPS} steps, got {len(v)}")
        values = tuple(sec.vector("values", len(v)))
    else:
        if not sec.has("range"):
            raise sec.error("range", "missing (required): [start, stop] of the swept input")
        a, b = sec.vector("range", 2)
        if a == b:
            raise sec.error("range", f"start and stop are equal ({a:g})")
        steps = sec.data.get("steps", 21)
        if isinstance(steps, bool) or not isinstance(steps, int) or not 2 <= steps <= MAX_STEPS:
            raise sec.error("steps", f"expected an integer >= 2 and <= {MAX_STEPS}, got {steps!r}")
        values = tuple(np.linspace(a, b, steps).tolist())
    if typ == "roll_vertical_force" and not all(abs(v) < 30.0 for v in values):
        key = "values" if sec.has("values") else "range"
        raise sec.error(key, "roll angles (deg) must lie within +-30")
    both = ("parallel_travel", "opposite_travel", "roll_vertical_force")
    default_side = "both" if typ in both else "left"
    side = sec.string("side", default=default_side, choices=SIDES)
    if typ in both and side != "both":
        raise sec.error("side", f"a {typ} case moves both wheels; leave 'side' out")
    if side == "opposed" and typ not in OPPOSED_TYPES:
        raise sec.error("side", f"'opposed' is for {' and '.join(OPPOSED_TYPES)} cases, not {typ}")
    if typ == "single_travel" and side == "both":
        raise sec.error("side", "single_travel needs side = 'left' or 'right'")
    wt = (0.0, 0.0)
    if sec.has("wheel_travel"):
        v = sec.data["wheel_travel"]
        wt = (
            tuple(sec.vector("wheel_travel", 2))
            if isinstance(v, list)
            else (sec.number("wheel_travel"),) * 2
        )
    if sec.has("rack_travel") and sec.has("steering_wheel_angle"):
        raise sec.error("rack_travel", "give either rack_travel or steering_wheel_angle")
    if typ == "steering":
        if sec.has("rack_travel") or sec.has("steering_wheel_angle"):
            raise sec.error("range", "a steering case sweeps its input; set 'input' instead")
        inp = sec.string(
            "input", default="rack_travel", choices=("rack_travel", "steering_wheel_angle")
        )
        steering, steer = ("rack" if inp == "rack_travel" else "steering_wheel"), 0.0
    else:
        if sec.has("input"):
            raise sec.error("input", "only a steering case has an 'input'")
        if sec.has("rack_travel"):
            steering, steer = "rack", sec.number("rack_travel")
        else:
            steering, steer = "steering_wheel", sec.number("steering_wheel_angle", default=0.0)
    wheels_default = "load" if typ in FORCE_TYPES else "height"
    wheels = sec.string("wheels", default=wheels_default, choices=("height", "load"))
    if typ in TRAVEL_TYPES + ("steering",) and wheels == "load":
        raise sec.error("wheels", f"a {typ} case holds the wheel heights")
    if typ == "vertical_force" and wheels == "height":
        raise sec.error("wheels", "a vertical_force case frees the wheels under load")
    loads = ()
    lsec = sec.table("loads")
    if lsec is not None:
        loads = _parse_loads(lsec)
    try:
        return LoadCase(name, typ, values, side, wt, steering, steer, wheels, loads)
    except InputError as exc:  # what the checks above let through
        raise sec.error(None, str(exc)) from None


def _parse_loads(sec: Section) -> tuple:
    keys = [f"{k}_{s}" for k in LOAD_KEYS for s in ("left", "right")] + ["rack_force"]
    sec.check_keys(keys)
    out = {}
    for k in LOAD_KEYS:
        rows = []
        for s in ("left", "right"):
            rows.append(tuple(sec.vector(f"{k}_{s}")) if sec.has(f"{k}_{s}") else (0.0,) * 3)
        if any(any(r) for r in rows):
            out[k] = tuple(rows)
    if sec.has("rack_force"):
        out["rack_force"] = sec.number("rack_force")
    return tuple(out.items())


def check_loadcase_names(cases, wanted, file) -> tuple:
    """The cases named in `wanted` (CLI ``--loadcase``), in that order."""
    by = {c.name: c for c in cases}
    out = []
    for w in wanted:
        if w not in by:
            raise ConfigError(f"{file}: no load case named {w!r}; the config has: {', '.join(by)}")
        out.append(by[w])
    return tuple(out)
