"""Load cases (SPEC section 3) as data.

A :class:`LoadCase` is a swept input plus what is held: the base wheel travel, what holds the
steering (the steering wheel at an angle, or the rack at a travel), whether the wheels are held
at their height (the jack force is what it takes) or carry a constant wheel load, and constant
extra loads. :meth:`LoadCase.arrays` turns it into per-step drivers and loads;
:func:`jaxsusp.run` (:mod:`jaxsusp._continuation`) solves them by continuation. Parsing
``[[loadcase]]`` tables is :mod:`jaxsusp._loadcase_config`; neither imports the solver.

Types and their swept input (user units):

======================  =============================================================
``parallel_travel``     wheel travel of both wheels (mm, + bump)
``opposite_travel``     left wheel travel (mm); the right wheel moves the opposite way
``single_travel``       travel of ``side`` (mm); the other wheel is held at its base
``roll_vertical_force`` roll angle (deg, + left wheel up), the total vertical force held
``steering``            rack travel (mm, + toward +y) or steering-wheel angle (deg)
``braking``             braking force at the contact patch (N, + = +x, rearward)
``traction``            traction force at the wheel centre (N, + = forward, -x)
``lateral``             lateral force at the contact patch (N, + = toward +y)
``aligning_torque``     moment about +z at the wheel centre (N*m)
``vertical_force``      extra upward wheel load at the wheel centre (N), wheels free
======================  =============================================================

Force sweeps default to ``wheels = "load"``: the wheels are freed vertically and carry the wheel
load the jacks hold at the base point (base wheel travel, steering and the case's constant extra
loads, before the swept force), so the swept force acts at constant wheel load (the condition
under which eq. 10 / 15 hold). ``wheels = "height"`` holds the wheel heights instead.
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._config import InputError, _close_match, shown
from ._inputs import Drivers, Loads

TRAVEL_TYPES = ("parallel_travel", "opposite_travel", "single_travel", "roll_vertical_force")
ROLL = "roll_vertical_force"  # solved by :func:`jaxsusp.run` alone (an outer iteration)
FORCE_TYPES = ("braking", "traction", "lateral", "aligning_torque", "vertical_force")
TYPES = TRAVEL_TYPES + ("steering",) + FORCE_TYPES
SIDES = ("left", "right", "both", "opposed")
OPPOSED_TYPES = ("lateral", "aligning_torque")  # the rig's "opposed" tests

# (CSV column of the swept input, axis label)
INPUTS = {
    "parallel_travel": ("wheel_travel_mm", "wheel travel, + bump [mm]"),
    "opposite_travel": ("wheel_travel_mm", "left wheel travel, + bump (right opposite) [mm]"),
    "single_travel": ("wheel_travel_mm", "wheel travel, + bump [mm]"),
    "roll_vertical_force": ("roll_angle_deg", "roll angle, left wheel up [deg]"),
    "braking": ("braking_force_N", "braking force at the contact patch (rearward, +x) [N]"),
    "traction": ("traction_force_N", "traction force at the wheel centre (forward, −x) [N]"),
    "lateral": ("lateral_force_N", "lateral force at the contact patch (+y, to the right) [N]"),
    "aligning_torque": ("aligning_torque_Nm", "aligning torque (about +z) [N·m]"),
    "vertical_force": ("vertical_force_N", "extra vertical wheel load, + up [N]"),
}
OPPOSED_LABELS = {
    "lateral": "opposed lateral force, left +y [N]",
    "aligning_torque": "opposed aligning torque, left +z [N·m]",
}
LOAD_KEYS = ("contact_force", "center_force", "center_moment")
# The most steps of one load case (loadcase(), [[loadcase]] steps and values, --steps): more
# is a typing slip (each step is a Newton solve and an 18 x 18 matrix in the results).
MAX_STEPS = 10_000


def _real(owner: str, name: str, v) -> float:
    """`v` as a finite float, or an :class:`InputError` naming `owner` and `name`. Python and
    NumPy numbers and concrete 0-d arrays are numbers; a traced value is refused (load cases
    are static data)."""
    if isinstance(v, jax.core.Tracer):
        raise InputError(
            f"{owner}: {name}: expected a concrete number, got a traced value (a load case is "
            "static data: build it outside jit/vmap)"
        )
    ok = isinstance(v, (int, float, np.integer, np.floating)) or (
        getattr(v, "shape", None) == ()
        and getattr(getattr(v, "dtype", None), "kind", "") in ("i", "u", "f")
    )
    if isinstance(v, (bool, np.bool_)) or not ok:
        raise InputError(f"{owner}: {name}: expected a number, got {shown(v)}")
    f = float(v)
    if not np.isfinite(f):
        raise InputError(f"{owner}: {name}: expected a finite number, got {f!r}")
    return f


def _choice(owner: str, name: str, v, choices) -> str:
    if isinstance(v, str) and v in choices:
        return v
    hint = _close_match(v, choices) if isinstance(v, str) else None
    raise InputError(
        f"{owner}: {name}: unknown {name} {shown(v)}"
        + (f" (did you mean {hint!r}?)" if hint else "")
        + f"; expected one of {', '.join(choices)}"
    )


def check_steps(owner: str, name: str, steps) -> int:
    """`steps` as an int in 2 .. :data:`MAX_STEPS`, or an :class:`InputError`."""
    if isinstance(steps, (bool, np.bool_)) or not isinstance(steps, (int, np.integer)):
        raise InputError(
            f"{owner}: {name}: expected an integer from 2 to {MAX_STEPS}, got {shown(steps)}"
        )
    if not 2 <= steps <= MAX_STEPS:
        raise InputError(f"{owner}: {name}: expected an integer from 2 to {MAX_STEPS}, got {steps}")
    return int(steps)


@dataclasses.dataclass(frozen=True)
class LoadCase:
    """One load case: a swept input and what is held (user units, see the module doc).

    **Arguments:**

    - `name`: used for file names and messages.
    - `type`: one of :data:`TYPES`.
    - `values`: the swept input, one entry per step.
    - `side`: ``"left"``, ``"right"`` or ``"both"`` (single travel and force cases; ``both``
      loads the two wheels alike in the global frame, the rig's "parallel" test);
      ``"opposed"`` (lateral force, aligning torque): the right wheel gets the opposite of the
      left one's, equal and opposite, mirror-symmetric loads (the rig's "opposed" test).
    - `wheel_travel`: base (left, right) wheel travel (mm) the case runs at.
    - `steering`: what is held, ``"steering_wheel"`` or ``"rack"``; for a steering sweep,
      what is swept.
    - `steer`: the held steering-wheel angle (deg) or rack travel (mm).
    - `wheels`: ``"height"`` or ``"load"`` (force cases; see the module doc).
    - `loads`: constant extra loads, ``{"contact_force": ((Fx, Fy, Fz), (..)), ...}``
      with keys of :class:`Loads` (N, N, N*mm per wheel; ``rack_force`` in N).
    """

    name: str
    type: str
    values: tuple
    side: str = "left"
    wheel_travel: tuple = (0.0, 0.0)
    steering: str = "steering_wheel"
    steer: float = 0.0
    wheels: str = "height"
    loads: tuple = ()  # ((key, value), ...), hashable

    def __post_init__(self):
        # Every field checked (InputError naming the case and the field); values, the base
        # wheel travel, the steer and the loads stored as tuples of floats (hashable).
        if not isinstance(self.name, str) or not self.name:
            raise InputError(f"LoadCase: name: expected a non-empty string, got {self.name!r}")
        who = f"load case {self.name!r}"
        _choice(who, "type", self.type, TYPES)
        v = self.values
        if isinstance(v, (str, bytes)) or not hasattr(v, "__len__"):
            raise InputError(f"{who}: values: expected a sequence of numbers, got {shown(v)}")
        if not 2 <= len(v) <= MAX_STEPS:
            raise InputError(f"{who}: values: expected 2 to {MAX_STEPS} steps, got {len(v)}")
        set_ = object.__setattr__
        set_(self, "values", tuple(_real(who, "values", x) for x in v))
        _choice(who, "side", self.side, SIDES)
        wt = self.wheel_travel
        if isinstance(wt, (str, bytes)) or not hasattr(wt, "__len__") or len(wt) != 2:
            raise InputError(
                f"{who}: wheel_travel: expected (left, right) in mm, two numbers, got {shown(wt)}"
            )
        set_(self, "wheel_travel", tuple(_real(who, "wheel_travel", x) for x in wt))
        set_(self, "steer", _real(who, "steer", self.steer))
        if self.side == "opposed" and self.type not in OPPOSED_TYPES:
            raise InputError(
                f"load case {self.name!r}: side = 'opposed' is for {' and '.join(OPPOSED_TYPES)}"
                " cases"
            )
        _choice(who, "steering", self.steering, ("steering_wheel", "rack"))
        if self.type == ROLL and not all(abs(v) < 30.0 for v in self.values):
            raise InputError(f"load case {self.name!r}: roll angles must lie within +-30 deg")
        _choice(who, "wheels", self.wheels, ("height", "load"))
        set_(self, "loads", _check_loads(who, self.loads))

    @property
    def n(self) -> int:
        return len(self.values)

    @property
    def input_column(self) -> str:
        if self.type == "steering":
            return "rack_travel_mm" if self.steering == "rack" else "steering_wheel_angle_deg"
        return INPUTS[self.type][0]

    @property
    def input_label(self) -> str:
        if self.type == "steering":
            return "rack travel [mm]" if self.steering == "rack" else "steering-wheel angle [deg]"
        if self.side == "opposed":  # the right wheel's load is the opposite
            return OPPOSED_LABELS[self.type]
        return INPUTS[self.type][1]

    def _mask(self):
        sides = {"left": (1.0, 0.0), "right": (0.0, 1.0), "both": (1.0, 1.0)}
        return {**sides, "opposed": (1.0, -1.0)}[self.side]

    def arrays(self):
        """Per-step :class:`Drivers` and :class:`Loads` (leading axis: step), and the constant
        base :class:`Loads` (the case's extra ``loads``, at which the base wheel load is read)."""
        x = np.asarray(self.values, float)
        n = len(x)
        m = np.asarray(self._mask())
        wt = np.tile(np.asarray(self.wheel_travel, float), (n, 1))
        wf = np.zeros((n, 2))
        steer = np.full(n, float(self.steer))
        base = dict(self.loads)
        loads = {
            k: np.tile(np.asarray(base.get(k, np.zeros((2, 3))), float), (n, 1, 1))
            for k in LOAD_KEYS
        }
        if self.type == "parallel_travel":
            wt = wt + x[:, None]
        elif self.type == "opposite_travel":
            wt = wt + x[:, None] * np.array([1.0, -1.0])
        elif self.type == "single_travel":
            wt = wt + x[:, None] * m
        elif self.type == "steering":
            steer = x
        # roll_vertical_force: the base wheel travel here; jaxsusp.run sets the heights.
        elif self.type == "braking":
            loads["contact_force"][:, :, 0] += x[:, None] * m
        elif self.type == "traction":
            loads["center_force"][:, :, 0] -= x[:, None] * m
        elif self.type == "lateral":
            loads["contact_force"][:, :, 1] += x[:, None] * m
        elif self.type == "aligning_torque":
            loads["center_moment"][:, :, 2] += 1e3 * x[:, None] * m
        elif self.type == "vertical_force":
            wf = x[:, None] * m
        held_load = self.wheels == "load" or self.type == "vertical_force"
        drivers = Drivers(
            jnp.asarray(wt),
            jnp.asarray(steer),
            wheel_force=jnp.asarray(wf),
            steering_wheel=self.steering == "steering_wheel",
        )
        fm = jnp.ones((n, 2)) if held_load else jnp.zeros((n, 2))
        drivers = eqx.tree_at(
            lambda d: (d.force_mode, d.steer_mode),
            drivers,
            (fm, jnp.broadcast_to(drivers.steer_mode, (n,))),
        )
        lo = Loads(
            contact_force=jnp.asarray(loads["contact_force"]),
            center_force=jnp.asarray(loads["center_force"]),
            center_moment=jnp.asarray(loads["center_moment"]),
            rack_force=jnp.full(n, float(base.get("rack_force", 0.0))),
        )
        const = Loads(
            **{k: jnp.asarray(base.get(k, np.zeros((2, 3))), float) for k in LOAD_KEYS},
            rack_force=float(base.get("rack_force", 0.0)),
        )
        return drivers, lo, const

    def replace(self, **kw) -> LoadCase:
        return dataclasses.replace(self, **kw)


def _check_loads(who: str, loads) -> tuple:
    """A case's constant loads as ``((key, value), ...)``: keys of :data:`LOAD_KEYS` with
    (2, 3) values, ``rack_force`` a number."""
    items = loads.items() if isinstance(loads, dict) else loads
    try:
        items = [(k, x) for k, x in items]
    except (TypeError, ValueError):
        raise InputError(
            f"{who}: loads: expected ((key, value), ...) or a dict, got {shown(loads)}"
        ) from None
    out: list[tuple] = []
    for k, x in items:
        if k == "rack_force":
            out.append((k, _real(who, "loads rack_force", x)))
            continue
        _choice(who, "loads key", k, LOAD_KEYS + ("rack_force",))
        try:
            a = np.asarray(x, float)
        except (TypeError, ValueError):
            a = None
        if a is None or a.shape != (2, 3):
            raise InputError(
                f"{who}: loads {k}: expected ((x, y, z) left, (x, y, z) right), shape (2, 3), "
                f"got {shown(x)}"
            )
        if not np.all(np.isfinite(a)):
            raise InputError(f"{who}: loads {k}: expected finite numbers, got {shown(x)}")
        out.append((k, tuple(tuple(float(c) for c in row) for row in a)))
    return tuple(out)


_LOADCASE_KW = ("side", "wheel_travel", "steering", "steer", "wheels", "loads")


def loadcase(name, type, start, stop, steps=21, **kw) -> LoadCase:
    """A load case sweeping its input linearly from `start` to `stop` in `steps` steps.

    `type` is one of :data:`TYPES`, `start` and `stop` finite numbers that differ, `steps` an
    integer from 2 to :data:`MAX_STEPS`; the keywords are the other fields of
    :class:`LoadCase`. A bad argument raises :class:`jaxsusp.InputError` naming it."""
    who = "jaxsusp.loadcase"
    if not isinstance(name, str) or not name:
        raise InputError(f"{who}: name: expected a non-empty string, got {name!r}")
    _choice(who, "type", type, TYPES)
    start = _real(who, "start", start)
    stop = _real(who, "stop", stop)
    if start == stop:
        raise InputError(f"{who}: start and stop are equal ({start:g}); nothing is swept")
    steps = check_steps(who, "steps", steps)
    for k in kw:
        if k not in _LOADCASE_KW:
            hint = _close_match(k, _LOADCASE_KW)
            raise InputError(
                f"{who}: unknown keyword {k!r}"
                + (f" (did you mean {hint!r}?)" if hint else "")
                + f"; expected {', '.join(_LOADCASE_KW)}"
            )
    if type in FORCE_TYPES and "wheels" not in kw:
        kw["wheels"] = "load"
    if type == "opposite_travel":
        kw.setdefault("side", "both")
    if type in ("parallel_travel", ROLL):
        kw.setdefault("side", "both")
    return LoadCase(name, type, tuple(np.linspace(start, stop, steps).tolist()), **kw)


def unsteered_problem(case: LoadCase) -> str | None:
    """What an unsteered axle (no rack, :attr:`jaxsusp.Model.steered`) cannot do in `case`,
    or ``None``: a steering sweep, a held rack travel or steering-wheel angle other than
    zero, or a rack force."""
    if case.type == "steering":
        return "a steering sweep needs a rack; an unsteered axle (toe links) has none"
    if case.steer != 0.0:
        return (
            f"{'rack travel' if case.steering == 'rack' else 'steering-wheel angle'} "
            f"{case.steer:g}: an unsteered axle (toe links) has no rack to steer"
        )
    if dict(case.loads).get("rack_force", 0.0) != 0.0:
        return "loads rack_force: an unsteered axle (toe links) has no rack"
    return None


def default_loadcases(steps: int = 21, steered: bool = True) -> tuple:
    """The standard K&C suite run when a config lists no ``[[loadcase]]``: the travel sweeps
    (Adams/Car's roll & vertical force among them) and the steering sweep, and the rig's
    compliance tests, single-wheel (eq. 10 / 15 apply to those), parallel (both wheels alike)
    and opposed (equal and opposite): longitudinal compliance under braking (at the contact
    patch) and traction (at the wheel centre), lateral force and aligning torque. Without
    `steered` (an axle without a rack) the steering sweep is left out."""
    cases = (
        loadcase("parallel_travel", "parallel_travel", -50.0, 50.0, steps),
        loadcase("opposite_travel", "opposite_travel", -50.0, 50.0, steps),
        loadcase("roll_vertical_force", "roll_vertical_force", -3.0, 3.0, steps),
        loadcase("steering", "steering", -30.0, 30.0, steps, steering="rack"),
        loadcase("braking_left", "braking", 0.0, 5000.0, steps),
        loadcase("braking", "braking", 0.0, 3000.0, steps, side="both"),
        loadcase("traction", "traction", 0.0, 3000.0, steps, side="both"),
        loadcase("lateral_left", "lateral", 0.0, 4000.0, steps),
        loadcase("lateral_parallel", "lateral", 0.0, 3000.0, steps, side="both"),
        loadcase("lateral_opposed", "lateral", 0.0, 3000.0, steps, side="opposed"),
        loadcase("aligning_torque", "aligning_torque", -100.0, 100.0, steps, side="both"),
        loadcase(
            "aligning_torque_opposed", "aligning_torque", -100.0, 100.0, steps, side="opposed"
        ),
        loadcase("vertical_force_left", "vertical_force", 0.0, 2000.0, steps),
    )
    return cases if steered else tuple(c for c in cases if c.type != "steering")


def stacked(cases, steps: int | None = None) -> tuple:
    """:meth:`LoadCase.arrays` of several load cases stacked on a leading case axis: the input
    of :func:`jaxsusp.continuation` for many cases at once. Cases shorter than `steps` (default:
    the longest case's count) are padded by repeating their last step; the padded rows repeat
    that step's result."""
    cases = tuple(cases)
    if not cases:
        raise InputError("jaxsusp.stacked: no load cases given")
    for c in cases:
        if not isinstance(c, LoadCase):
            raise InputError(f"jaxsusp.stacked: expected LoadCase objects, got {shown(c)}")
        if c.type == ROLL:
            raise ValueError(
                f"load case {c.name!r}: a {ROLL} case is solved by jaxsusp.run (its wheel "
                "heights by an outer iteration on the total vertical force), not in a stacked "
                "batch"
            )
    steps = max(c.n for c in cases) if steps is None else int(steps)
    if steps < max(c.n for c in cases):
        raise ValueError(f"steps = {steps} is fewer than a load case's {max(c.n for c in cases)}")
    arrs = []
    for c in cases:
        d, lo, base = c.arrays()
        idx = np.minimum(np.arange(steps), c.n - 1)
        d, lo = jax.tree_util.tree_map(lambda x, i=idx: x[i], (d, lo))
        arrs.append((d, lo, base))
    return jax.tree_util.tree_map(lambda *xs: jnp.stack(xs), *arrs)
