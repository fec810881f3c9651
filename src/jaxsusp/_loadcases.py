"""Load cases (SPEC section 3) as data, and the paper's eq. 10 / 15 check along them.

A :class:`LoadCase` is a swept input plus what is held: the base wheel travel, what holds the
steering (the steering wheel at an angle, or the rack at a travel), whether the wheels are held
at their height (the jack force is what it takes) or carry a constant wheel load, and constant
extra loads. :func:`run` turns it into per-step drivers and loads and solves them by
continuation (``lax.scan``, each step warm-started from the last): jit-able, vmap-able over
designs and differentiable end to end.

Types and their swept input (user units):

======================  =============================================================
``parallel_travel``     wheel travel of both wheels (mm, + bump)
``opposite_travel``     left wheel travel (mm); the right wheel moves the opposite way
``single_travel``       travel of ``side`` (mm); the other wheel is held at its base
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
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from ._characteristics import characteristics
from ._compliance import compliance_from_factors
from ._config import ConfigError, Section
from ._equilibrium import (
    Drivers,
    EquilibriumError,
    Loads,
    State,
    _solve_factored,
    blank_factors,
    complete_multipliers,
    diagnose,
    failure_message,
)
from ._linalg import with_model_linalg
from ._model import Model

RAMP_STEPS = 5  # continuation steps from design to the first point of a sweep
TRAVEL_TYPES = ("parallel_travel", "opposite_travel", "single_travel")
FORCE_TYPES = ("braking", "traction", "lateral", "aligning_torque", "vertical_force")
TYPES = TRAVEL_TYPES + ("steering",) + FORCE_TYPES
SIDES = ("left", "right", "both")

# (CSV column of the swept input, axis label)
INPUTS = {
    "parallel_travel": ("wheel_travel_mm", "wheel travel [mm]"),
    "opposite_travel": ("wheel_travel_mm", "left wheel travel (right opposite) [mm]"),
    "single_travel": ("wheel_travel_mm", "wheel travel [mm]"),
    "braking": ("braking_force_N", "braking force at the contact patch [N]"),
    "traction": ("traction_force_N", "traction force at the wheel centre [N]"),
    "lateral": ("lateral_force_N", "lateral force at the contact patch (+y) [N]"),
    "aligning_torque": ("aligning_torque_Nm", "aligning torque (about +z) [N·m]"),
    "vertical_force": ("vertical_force_N", "extra vertical wheel load [N]"),
}
LOAD_KEYS = ("contact_force", "center_force", "center_moment")


@dataclasses.dataclass(frozen=True)
class LoadCase:
    """One load case: a swept input and what is held (user units, see the module doc).

    **Arguments:**

    - `name`: used for file names and messages.
    - `type`: one of :data:`TYPES`.
    - `values`: the swept input, one entry per step.
    - `side`: ``"left"``, ``"right"`` or ``"both"`` (single travel and force cases).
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
        if self.type not in TYPES:
            raise ValueError(f"load case {self.name!r}: unknown type {self.type!r}")
        if self.side not in SIDES:
            raise ValueError(f"load case {self.name!r}: side must be one of {SIDES}")
        if self.steering not in ("steering_wheel", "rack"):
            raise ValueError(f"load case {self.name!r}: steering must be steering_wheel or rack")
        if self.wheels not in ("height", "load"):
            raise ValueError(f"load case {self.name!r}: wheels must be 'height' or 'load'")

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
        return INPUTS[self.type][1]

    def _mask(self):
        return {"left": (1.0, 0.0), "right": (0.0, 1.0), "both": (1.0, 1.0)}[self.side]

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


def loadcase(name, type, start, stop, steps=21, **kw) -> LoadCase:
    """A load case sweeping its input linearly from `start` to `stop` in `steps` steps."""
    if type in FORCE_TYPES and "wheels" not in kw:
        kw["wheels"] = "load"
    if type == "opposite_travel":
        kw.setdefault("side", "both")
    if type in ("parallel_travel",):
        kw.setdefault("side", "both")
    return LoadCase(name, type, tuple(np.linspace(start, stop, steps).tolist()), **kw)


def default_loadcases(steps: int = 21) -> tuple:
    """The standard K&C suite run when a config lists no ``[[loadcase]]``."""
    return (
        loadcase("parallel_travel", "parallel_travel", -50.0, 50.0, steps),
        loadcase("opposite_travel", "opposite_travel", -50.0, 50.0, steps),
        loadcase("steering", "steering", -30.0, 30.0, steps, steering="rack"),
        loadcase("braking_left", "braking", 0.0, 5000.0, steps),
        loadcase("traction", "traction", 0.0, 3000.0, steps, side="both"),
        loadcase("lateral_left", "lateral", 0.0, 4000.0, steps),
        loadcase("aligning_torque", "aligning_torque", -100.0, 100.0, steps, side="both"),
        loadcase("vertical_force_left", "vertical_force", 0.0, 2000.0, steps),
    )


# --------------------------------------------------------------------------- the sweep


class SweepResult(eqx.Module):
    """Per-step results of a sweep (leading axis: step).

    - `values`: ``characteristics`` output (``left``, ``right``, ``rack``, ``axle``), each
      leaf shaped ``(n,)``; ``axle`` also has the steer angles and the Ackermann error.
    - `C`: ``(n, 18, 18)`` compliance matrices (SI).
    - `states`: the :class:`State` of every step (batched).
    """

    values: dict
    C: jax.Array
    states: object

    @property
    def converged(self):
        return self.states.result == optx.RESULTS.successful


def _design_state(model: Model) -> State:
    """The unsolved design configuration as a starting point (what ``init=None`` starts at)."""
    from ._equilibrium import n_joint_eqs

    return State(
        poses=model.design_poses(),
        lam=jnp.zeros(n_joint_eqs(model)),
        vertical_force=jnp.zeros(2),
        phi_sw=jnp.zeros(()),
        drivers=Drivers(),
        loads=Loads(),
        result=optx.RESULTS.successful,
        residual=jnp.zeros(()),
        steps=jnp.zeros((), int),
        chords=jnp.zeros((), int),
    )


def _ramped(d, lo, base, f, ph, fb):
    """A row's drivers and loads: ramp 1 scales drivers and base loads by `f` with the wheels
    held; ramp 2 goes from the base loads to the step's by `f`, wheels under the base wheel
    load `fb` plus the step's relative ``wheel_force``; the steps take them as they are."""
    ramp1, ramp2 = ph == 0, ph == 1
    scale = jnp.where(ramp1, f, 1.0)
    d = eqx.tree_at(
        lambda d: (d.wheel_travel, d.steer, d.force_mode, d.wheel_force),
        d,
        (
            scale * d.wheel_travel,
            scale * d.steer,
            jnp.where(ramp1, 0.0, d.force_mode),
            fb + jnp.where(ramp2, f, 1.0) * d.wheel_force,
        ),
    )
    lo = jax.tree_util.tree_map(
        lambda b, x: jnp.where(ramp1, f * b, jnp.where(ramp2, b + f * (x - b), x)),
        base,
        lo,
    )
    return d, lo


def _no_grad(tree):
    return jax.tree_util.tree_map(
        lambda x: jax.lax.stop_gradient(x) if eqx.is_inexact_array(x) else x, tree
    )


def _step_outputs(model, st, factors, ph):
    """C (from the solver's factors) on step rows (phase 2), zeros on ramp rows; not
    differentiated here (:func:`_with_derivative` gives the sweep's C its derivative)."""
    return jax.lax.cond(
        ph == 2,
        lambda st, f: compliance_from_factors(_no_grad(model), _no_grad(st), f),
        lambda st, f: jnp.zeros((18, 18), st.lam.dtype),
        st,
        factors,
    )


@eqx.filter_custom_jvp
def _with_derivative(C, model, states, factors):
    """`C` of every step row (leading axis; computed inside the continuation, cache-sized
    batches) with the derivative of :func:`compliance_from_factors` at those rows, taken
    after the continuation as one batch. Inside the scan it was differentiated one row at
    a time in the reverse pass: that derivative, a forward-mode derivative of the assembled
    Jacobian, was about 60 % of a sweep's gradient time and of its compile time (double
    wishbone, 41 steps)."""
    del model, states, factors
    return C


@_with_derivative.def_jvp
def _with_derivative_jvp(primals, tangents):
    C, model, states, factors = primals
    t_C, t_model, t_states, _ = tangents
    rows = lambda m, s: jax.vmap(lambda st, f: compliance_from_factors(m, st, f))(s, factors)  # noqa: E731
    _, dC = eqx.filter_jvp(rows, (model, states), (t_model, t_states))
    if t_C is not None:  # (none: `C` is computed from inputs without derivatives)
        dC = t_C if dC is None else dC + t_C
    return C, dC


def _row_values(model, states, C):
    """The characteristic values of every row (leading axis), evaluated after the
    continuation as one batch: inside the scan they would run one row at a time, each as
    many small kernels (their cost, not their arithmetic, dominates a single sweep)."""
    return jax.vmap(lambda st, c: characteristics(model, st, c))(states, C)


def _ramp_rows(n):
    r1 = jnp.linspace(0.0, 1.0, RAMP_STEPS + 1)
    r2 = jnp.linspace(1.0 / 3.0, 1.0, 3)
    frac = jnp.concatenate([r1, r2, jnp.ones(n)])
    phase = jnp.concatenate([jnp.zeros(r1.shape[0], int), jnp.ones(3, int), jnp.full(n, 2)])
    return frac, phase, r1.shape[0] + r2.shape[0]


@eqx.filter_jit
@with_model_linalg
def _sweep(
    model: Model,
    drivers: Drivers,
    loads: Loads,
    base_loads: Loads,
    max_steps: int,
):
    # One scan over the continuation from design to the first operating point and then the
    # operating points themselves, so the solver is traced (and compiled) once:
    # - ramp 1 (rows 0..RAMP_STEPS): the design point, then wheels held at their height while
    #   drivers and the constant `base_loads` go linearly from design to the base point; the
    #   jack forces there are the base wheel loads;
    # - ramp 2: to the first step's loads (and, where a step's ``force_mode`` is 1, wheels free
    #   under the base wheel load plus the step's ``wheel_force``, which is relative);
    # - the steps, each with C and the characteristic values.
    n = drivers.steer.shape[0]
    frac, phase, nr = _ramp_rows(n)
    pad = lambda x: jnp.concatenate([jnp.broadcast_to(x[:1], (nr,) + x.shape[1:]), x])  # noqa: E731
    xs = (frac, phase, jax.tree_util.tree_map(pad, (drivers, loads)))

    # The carry's factors are placeholders until a solve has converged (`have`): the first
    # row forms its own (``fresh``), so the Jacobian is traced only inside the solver.
    def body(carry, x):
        prev, fb, fac, have = carry
        f, ph, (d, lo) = x
        d, lo = _ramped(d, lo, base_loads, f, ph, fb)
        st, st_fac = _solve_factored(model, d, lo, prev, fac, max_steps, False, ~have)
        C = _step_outputs(model, st, st_fac, ph)
        new, fac = _keep_converged((st, st_fac), (prev, fac), st)
        have = have | st.converged
        return (new, jnp.where(ph == 0, new.vertical_force, fb), fac, have), (st, st_fac, C)

    start = _design_state(model)
    carry = (start, jnp.zeros(2), blank_factors(model), jnp.array(False))
    _, out = jax.lax.scan(body, carry, xs)
    ref_toe = characteristics_toe(
        model, jax.tree_util.tree_map(lambda x: x[0] if eqx.is_array(x) else x, out[0])
    )
    states, facs, C = jax.tree_util.tree_map(lambda x: x[nr:] if eqx.is_array(x) else x, out)
    C = _with_derivative(C, model, states, facs)
    states = jax.vmap(lambda st: complete_multipliers(model, st))(states)
    cv = _row_values(model, states, C)
    cv["axle"].update(_ackermann(model, cv, ref_toe))
    return SweepResult(values=cv, C=C, states=states)


@eqx.filter_jit
@with_model_linalg
def _sweep_cases(
    model: Model,
    drivers: Drivers,
    loads: Loads,
    base_loads: Loads,
    max_steps: int,
):
    """Load cases with a leading case axis (same step count), solved one after another in a
    single scan: each case is :func:`_sweep`'s continuation, started from the design state (the
    carry is reset at its first row). The solver is traced and compiled once whatever the
    number of cases, which is what the optimiser needs."""
    nc, n = drivers.steer.shape
    frac, phase, nr = _ramp_rows(n)
    rows = nr + n

    def pad(x):  # (nc, n, ...) -> (nc * rows, ...): the first step repeated through the ramps
        x = jnp.concatenate([jnp.broadcast_to(x[:, :1], (nc, nr) + x.shape[2:]), x], axis=1)
        return x.reshape((nc * rows,) + x.shape[2:])

    xs = (
        jnp.tile(frac, nc),
        jnp.tile(phase, nc),
        jnp.tile(jnp.arange(rows) == 0, nc),
        jax.tree_util.tree_map(pad, (drivers, loads)),
        jax.tree_util.tree_map(lambda x: jnp.repeat(jnp.asarray(x), rows, axis=0), base_loads),
    )
    start = _design_state(model)
    fac0 = blank_factors(model)  # each case's first row forms its own factors (``fresh``)

    def body(carry, x):
        prev, fb, fac, have = carry
        f, ph, first, (d, lo), base = x
        prev, fac = jax.tree_util.tree_map(
            lambda a, b: jnp.where(first, a, b) if eqx.is_array(a) else a,
            (start, fac0),
            (prev, fac),
        )
        fb = jnp.where(first, 0.0, fb)
        have = have & ~first
        d, lo = _ramped(d, lo, base, f, ph, fb)
        st, st_fac = _solve_factored(model, d, lo, prev, fac, max_steps, False, ~have)
        C = _step_outputs(model, st, st_fac, ph)
        new, fac = _keep_converged((st, st_fac), (prev, fac), st)
        have = have | st.converged
        return (new, jnp.where(ph == 0, new.vertical_force, fb), fac, have), (st, st_fac, C)

    _, out = jax.lax.scan(body, (start, jnp.zeros(2), fac0, jnp.array(False)), xs)
    out = jax.tree_util.tree_map(
        lambda x: x.reshape((nc, rows) + x.shape[1:]) if eqx.is_array(x) else x, out
    )
    design_rows = jax.tree_util.tree_map(lambda x: x[:, 0] if eqx.is_array(x) else x, out[0])
    ref_toe = jax.vmap(lambda st: characteristics_toe(model, st))(design_rows)
    states, facs, C = jax.tree_util.tree_map(lambda x: x[:, nr:] if eqx.is_array(x) else x, out)
    C = jax.vmap(lambda c, st, f: _with_derivative(c, model, st, f))(C, states, facs)
    states = jax.vmap(jax.vmap(lambda st: complete_multipliers(model, st)))(states)
    cv = jax.vmap(lambda st, c: _row_values(model, st, c))(states, C)
    cv["axle"].update(jax.vmap(lambda c, t: _ackermann(model, c, t))(cv, ref_toe))
    return SweepResult(values=cv, C=C, states=states)


def _keep_converged(new, prev, st):
    """`new` (the state and its factors) where `st` converged, else `prev`: the last
    converged point and its factors are where the next step starts."""
    ok = st.result == optx.RESULTS.successful
    return jax.tree_util.tree_map(
        lambda a, b: jnp.where(ok, a, b) if eqx.is_array(a) else a, new, prev
    )


def characteristics_toe(model: Model, state):
    from ._characteristics import spin_axis
    from ._kc import toe_camber

    return jnp.stack([toe_camber(spin_axis(model, state, i))[0] for i in range(2)])


def _ackermann(model: Model, cv: dict, ref_toe) -> dict:
    """Steer angles (+ = turning left, from the design toe) and the Ackermann error.

    Ackermann error: inner-wheel steer angle minus the one that would make both wheels' axes
    meet on the rear-axle line, ``cot d_i* = cot d_o - t / L`` for the outer angle ``d_o``
    (``t``: wheel-centre track, ``L``: wheelbase); + when the inner wheel steers more.
    """
    from ._kc import RAD2DEG, vehicle

    L = vehicle(model)["wheelbase"]
    d_left = -(cv["left"]["toe_deg"] / RAD2DEG - ref_toe[0])
    d_right = cv["right"]["toe_deg"] / RAD2DEG - ref_toe[1]
    t = cv["axle"]["track_mm"] * 1e-3
    turn_left = d_left + d_right >= 0
    d_out = jnp.where(turn_left, d_right, d_left)
    d_in = jnp.where(turn_left, d_left, d_right)
    tan_o = jnp.tan(d_out)
    ideal = jnp.arctan(tan_o / (1.0 - t / L * jnp.abs(tan_o)))
    sign = jnp.where(turn_left, 1.0, -1.0)
    return {
        "steer_angle_left_deg": d_left * RAD2DEG,
        "steer_angle_right_deg": d_right * RAD2DEG,
        "ackermann_error_deg": sign * (d_in - ideal) * RAD2DEG,
    }


def _check(model, res: SweepResult, name: str, n: int):
    ok = np.asarray(res.converged)
    if not bool(np.all(ok)):
        k = int(np.argmin(ok))
        st = jax.tree_util.tree_map(lambda x: x[k] if eqx.is_array(x) else x, res.states)
        raise EquilibriumError(
            f"{name}, step {k + 1} of {n}: " + failure_message(st) + "; " + diagnose(model, st)
        )


def _traced(x) -> bool:
    return isinstance(x, jax.core.Tracer)


def run(
    model: Model,
    case: LoadCase,
    *,
    max_steps: int = 64,
    throw: bool = True,
    chunk: int | None = None,
    progress=None,
) -> SweepResult:
    """Solve a load case by continuation; see :class:`LoadCase`.

    `throw`: raise :class:`EquilibriumError` naming the load case and the first failed step
    (outside ``jit``/``vmap``; inside, check ``result.converged``).

    `chunk`: solve in pieces of this many steps (outside ``jit``), each reached from design by
    the ramp and then continued step by step, and call ``progress(done, total)`` after each.
    Every piece has the same shape, so one compilation serves every load case of any length
    (the last piece is padded by repeating its last step). The equilibrium of the elastic axle
    does not depend on the path to it, so the result equals the unchunked one to the solver's
    tolerance.
    """
    drivers, loads, base = case.arrays()
    if chunk is None:
        res = _sweep(model, drivers, loads, base, max_steps)
    else:
        n = case.n
        pieces = []
        for a in range(0, n, chunk):
            idx = np.minimum(np.arange(a, a + chunk), n - 1)
            d, lo = jax.tree_util.tree_map(lambda x, i=idx: x[i], (drivers, loads))
            pieces.append(_sweep(model, d, lo, base, max_steps))
            if progress is not None:
                progress(min(a + chunk, n), n)
        res = jax.tree_util.tree_map(
            lambda *xs: jnp.concatenate(xs)[:n] if eqx.is_array(xs[0]) else xs[0], *pieces
        )
    if throw and not _traced(res.C):
        _check(model, res, f"load case '{case.name}'", case.n)
    return res


def sweep(
    model: Model,
    wheel_travel,
    rack_travel=None,
    *,
    loads: Loads | None = None,
    max_steps: int = 64,
    throw: bool = True,
    name: str = "sweep",
) -> SweepResult:
    """Solve a sequence of operating points by continuation, the rack held.

    **Arguments:**

    - `wheel_travel`: ``(n, 2)`` left/right wheel travel per step (mm), or ``(n,)`` for
      parallel travel.
    - `rack_travel`: ``(n,)`` rack travel per step (mm); default 0.
    - `loads`: a :class:`Loads` whose leaves have a leading step axis, or ``None``.
    - `throw`: raise :class:`EquilibriumError` naming the first failed step.

    **Returns:** a :class:`SweepResult`. For the standard load cases see :func:`run`.
    """
    wt = jnp.asarray(wheel_travel, float)
    if wt.ndim == 1:
        wt = jnp.stack([wt, wt], axis=1)
    n = wt.shape[0]
    rt = (
        jnp.zeros(n)
        if rack_travel is None
        else jnp.broadcast_to(jnp.asarray(rack_travel, float), (n,))
    )
    if loads is None:
        loads = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (n,) + x.shape), Loads())
    drivers = jax.vmap(lambda w, r: Drivers(w, r))(wt, rt)
    res = _sweep(model, drivers, loads, Loads(), max_steps)
    if throw and not _traced(res.C):
        _check(model, res, name, n)
    return res


# --------------------------------------------------------------------------- eq. 10 / 15

VALIDATED = ("braking", "lateral", "vertical_force")


def eq10_15(model: Model, case: LoadCase, res: SweepResult | None = None, **kw) -> dict:
    """The paper's eq. 10 and 15 along a one-sided force sweep, beside the simulation.

    - rack force: ``dF_rack = int lever_k / i_steer dF`` with the characteristic values of a
      companion sweep with the **rack held** (at the rack travel of the case's first step),
      against that sweep's simulated rack force: the force the tie rods put on the held rack
      (+y; for a right-side case mirrored to left-wheel conventions);
    - toe: ``d r_z = int lever_e * c6,6 dF`` along the case itself (steering held as the case
      says), against the simulated rotation of the wheel about z from the first step (the
      z component of the rotation vector of ``R_k R_1^T``; the static toe is left out, as in
      the paper). The toe angle proper (heading of the spin axis) is returned beside it: with
      camber, the brake wind-up rotation about y also turns the spin axis's heading, so toe
      and ``r_z`` part by a few per cent under large braking forces.

    ``lever`` is ``r_k`` / ``r_e`` for braking, ``n_k`` / ``n_e`` for lateral force and
    ``-p_k`` / ``-p_e`` for vertical force. Integrals by the trapezoid rule over the steps.

    **Returns:** dict of ``(n,)`` arrays: ``force_N`` (the swept input, in the loaded side's
    frame), ``rack_force_eq10_N``, ``rack_force_sim_N``, ``rz_change_eq15_deg``,
    ``rz_change_sim_deg`` (rotations about +z in the loaded side's frame), ``toe_change_sim_deg``
    (+ toe-in) and ``rack_held`` (the companion :class:`SweepResult`).
    """
    if case.type not in VALIDATED or case.side == "both":
        raise ValueError(
            f"load case '{case.name}': eq. 10/15 apply to one-sided braking, lateral or "
            "vertical force sweeps"
        )
    if res is None:
        res = run(model, case, **kw)
    u0 = float(np.asarray(res.values["rack"]["rack_travel_mm"])[0])
    held = run(
        model, case.replace(name=case.name + " (rack held)", steering="rack", steer=u0), **kw
    )
    side = case.side
    mirror = 1.0 if side == "left" else -1.0
    F = np.asarray(case.values, float) * (mirror if case.type == "lateral" else 1.0)
    lever = {
        "braking": ("r_k_mm", "r_e_mm"),
        "lateral": ("n_k_mm", "n_e_mm"),
        "vertical_force": ("p_k_mm", "p_e_mm"),
    }[case.type]
    sgn = -1.0 if case.type == "vertical_force" else 1.0
    vk = {k: np.asarray(v) for k, v in held.values[side].items()}
    ve = {k: np.asarray(v) for k, v in res.values[side].items()}
    # r_k / i_steer: mm / (mm/rad), so the product with dF is N.
    gk = sgn * vk[lever[0]] / (vk["i_steer_mm_per_deg"] * 180.0 / math.pi)
    ge = sgn * ve[lever[1]] * ve["c66_deg_per_kNm"] * 1e-6  # deg per N
    f_sim = -np.asarray(held.values["rack"]["rack_force_N"]) * mirror
    rz = np.asarray(wheel_rotation(model, res, side)[:, 2]) * mirror * 180.0 / math.pi
    toe = ve["toe_deg"]
    return {
        "force_N": F,
        "rack_force_eq10_N": _cumtrapz(gk, F),
        "rack_force_sim_N": f_sim - f_sim[0],
        "rz_change_eq15_deg": _cumtrapz(ge, F),
        "rz_change_sim_deg": rz,
        "toe_change_sim_deg": toe - toe[0],
        "rack_held": held,
    }


def wheel_rotation(model: Model, res: SweepResult, side: str):
    """Rotation vector (rad, global axes) of a wheel carrier relative to the first step."""
    from ._rotation import log_so3

    Rk = res.states.poses.R[:, model.wheels[0 if side == "left" else 1].carrier]
    return jax.vmap(lambda R: log_so3(R @ Rk[0].T))(Rk)


def _cumtrapz(y, x):
    out = np.zeros_like(np.asarray(x, float))
    out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(x))
    return out


# --------------------------------------------------------------------------- config


def loadcases_from_config(cfg: Section) -> tuple:
    """``[[loadcase]]`` tables of a config, or the default suite when there are none."""
    raw = cfg.data.get("loadcase")
    if raw is None:
        return default_loadcases()
    if not isinstance(raw, list) or not all(isinstance(t, dict) for t in raw) or not raw:
        raise cfg.error("loadcase", "expected one or more [[loadcase]] tables")
    out, names = [], set()
    for i, data in enumerate(raw):
        sec = Section(data, f"[[loadcase]] #{i + 1}", cfg.file)
        case = _parse_case(sec)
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


def _parse_case(sec: Section) -> LoadCase:
    sec.check_keys(CASE_KEYS, required=("name", "type"))
    name = sec.string("name")
    if not name.replace("_", "").replace("-", "").isalnum():
        raise sec.error("name", f"use letters, digits, '_' or '-' (a file name), got {name!r}")
    sec.path = f"[[loadcase]] '{name}'"
    typ = sec.string("type", choices=TYPES)
    if sec.has("values"):
        if sec.has("range"):
            raise sec.error("values", "give either 'values' or 'range', not both")
        v = sec.data["values"]
        if not isinstance(v, list) or len(v) < 2:
            raise sec.error("values", f"expected a list of at least 2 numbers, got {v!r}")
        values = tuple(sec.vector("values", len(v)))
    else:
        if not sec.has("range"):
            raise sec.error("range", "missing (required): [start, stop] of the swept input")
        a, b = sec.vector("range", 2)
        if a == b:
            raise sec.error("range", f"start and stop are equal ({a:g})")
        steps = sec.data.get("steps", 21)
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 2:
            raise sec.error("steps", f"expected an integer >= 2, got {steps!r}")
        values = tuple(np.linspace(a, b, steps).tolist())
    default_side = "both" if typ in ("parallel_travel", "opposite_travel") else "left"
    side = sec.string("side", default=default_side, choices=SIDES)
    if typ in ("parallel_travel", "opposite_travel") and side != "both":
        raise sec.error("side", f"a {typ} case moves both wheels; leave 'side' out")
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
    return LoadCase(name, typ, values, side, wt, steering, steer, wheels, loads)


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
