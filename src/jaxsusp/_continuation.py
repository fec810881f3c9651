"""The continuation kernel: operating points solved one after another from the design state.

:func:`continuation` is the one kernel for one load case or many (a leading case axis on its
inputs, same step count): a single ``lax.scan`` over all rows, so the solver is traced and
compiled once whatever the number of cases. Each case runs

- ramp 1 (rows 0..``RAMP_STEPS``): the design point, then the wheels held at their height
  while the drivers and the case's constant base loads go linearly from design to the base
  point; the jack forces there are the base wheel loads;
- ramp 2 (3 rows): to the first step's loads (and, where a step's ``force_mode`` is 1, wheels
  free under the base wheel load plus the step's relative ``wheel_force``);
- its steps, each warm-started from the last converged point with the solver's factors
  (the tangent predictor), and each with its compliance matrix from those same factors.

After the scan, as one batch over every step row: the derivative of C, the multipliers of the
eliminated joints (unless ``multipliers=False``), the characteristic values
(:func:`jaxsusp.characteristics`) and the Ackermann output. Everything is jit-able,
vmap-able over designs and differentiable end to end.

:func:`run` solves a :class:`~jaxsusp.LoadCase` (optionally in fixed-size pieces, one
compilation for every case), :func:`sweep` a list of wheel and rack travels.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from ._characteristics import ackermann, caster_slopes, characteristics, reference_toe
from ._compliance import N_EXTRA, compliance_from_factors
from ._config import InputError, shown
from ._equilibrium import (
    Drivers,
    EquilibriumError,
    Loads,
    State,
    _solve_factored,
    blank_factors,
    check_model,
    complete_multipliers,
    design_state,
    diagnose,
    failure_message,
    no_grad,
)
from ._loadcases import ROLL, LoadCase, unsteered_problem
from ._model import Model, strong_floats
from ._precision import require_float64
from ._solver import tied
from ._units import DEG, MM
from ._xla import jit

RAMP_STEPS = 5  # continuation steps from design to the first point of a sweep


class SweepResult(eqx.Module):
    """Per-step results of a sweep (leading axis: step; for several load cases solved
    together, a case axis before it).

    - `values`: ``characteristics`` output (``left``, ``right``, ``rack``, ``axle``), each
      leaf shaped ``(n,)``; ``axle`` also has the steer angles and the Ackermann error.
    - `C`: ``(n, 18, 18)`` compliance matrices (SI).
    - `states`: the :class:`State` of every step (batched).
    """

    values: dict
    C: jax.Array
    states: State

    @property
    def converged(self):
        return self.states.result == optx.RESULTS.successful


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


def _step_outputs(model, st, factors, ph):
    """The extended C (24 x 24, with the spring-length DOFs that Adams/Car's steer axis locks;
    from the solver's factors) on step rows (phase 2), zeros on ramp rows; not differentiated
    here (:func:`_with_derivative` gives the sweep's C its derivative)."""
    return jax.lax.cond(
        ph == 2,
        lambda st, f: compliance_from_factors(no_grad(model), no_grad(st), f, True),
        lambda st, f: jnp.zeros((18 + N_EXTRA,) * 2, st.lam.dtype),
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
    rows = lambda m, s: jax.vmap(lambda st, f: compliance_from_factors(m, st, f, True))(s, factors)  # noqa: E731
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


def _keep_converged(new, prev, st):
    """`new` (the state and its factors) where `st` converged, else `prev`: the last
    converged point and its factors are where the next step starts."""
    ok = st.result == optx.RESULTS.successful
    return jax.tree_util.tree_map(
        lambda a, b: jnp.where(ok, a, b) if eqx.is_array(a) else a, new, prev
    )


def _is_array(x):
    return eqx.is_array(x)


@jit
def _kernel(
    model: Model,
    drivers: Drivers,
    loads: Loads,
    base_loads: Loads,
    max_steps: int,
    multipliers: bool = True,
):
    """:func:`continuation`, compiled: one case (a step axis) or several (a case axis first)."""
    if drivers.steer.ndim == 2:
        return _cases(model, drivers, loads, base_loads, max_steps, multipliers)
    one = lambda x: x[None] if _is_array(x) else x  # noqa: E731
    d, lo, base = jax.tree_util.tree_map(one, (drivers, loads, base_loads))
    res = _cases(model, d, lo, base, max_steps, multipliers)
    return jax.tree_util.tree_map(lambda x: x[0] if _is_array(x) else x, res)


def _cases(
    model: Model,
    drivers: Drivers,
    loads: Loads,
    base_loads: Loads,
    max_steps: int,
    multipliers: bool,
):
    """The continuation of inputs with a leading case axis ``(cases, steps, ...)``."""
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
    start = design_state(model)
    fac0 = blank_factors(model)  # each case's first row forms its own factors (``fresh``)
    # The carry starts tied to the design (plus zero times a design coordinate, or an exact
    # zero where that coordinate is not finite, so a NaN design stays a failed sample): JAX's
    # scan linearisation then finds the carry's nonzero tangents in its first pass over the
    # body instead of a second one (the five-link gradient's trace about 1.5 s shorter).
    p00 = start.poses.p[0, 0]
    tie = jnp.where(jnp.isfinite(p00), 0.0 * p00, 0.0)
    start = jax.tree_util.tree_map(lambda x: x + tie if eqx.is_inexact_array(x) else x, start)
    fb0 = jnp.zeros(2) + tie
    # Under `vmap` the rest of the carry is tied to the design too: the design state's
    # integer leaves, the placeholder factors and the flag (without a tangent: the factors
    # carry none), so that the scan's body is batched once (`tied`; the state's floats, tied
    # above, pass through it unchanged).
    start, fac0, have0 = tied((start, fac0, jnp.array(False)), jax.lax.stop_gradient(p00))

    # The carry's factors are placeholders until a solve has converged (`have`): each case's
    # first row forms its own (``fresh``), so the Jacobian is traced only inside the solver.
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

    _, out = jax.lax.scan(body, (start, fb0, fac0, have0), xs)
    out = jax.tree_util.tree_map(
        lambda x: x.reshape((nc, rows) + x.shape[1:]) if _is_array(x) else x, out
    )
    design_rows = jax.tree_util.tree_map(lambda x: x[:, 0] if _is_array(x) else x, out[0])
    ref_toe = jax.vmap(lambda st: reference_toe(model, st))(design_rows)
    # The step rows of every case as one batch (nc * n rows) for what follows the scan.
    flat = lambda x: x[:, nr:].reshape((nc * n,) + x.shape[2:]) if _is_array(x) else x  # noqa: E731
    states, facs, C = jax.tree_util.tree_map(flat, out)
    C = _with_derivative(C, model, states, facs)
    if multipliers:
        states = jax.vmap(lambda st: complete_multipliers(model, st))(states)
    cv = _row_values(model, states, C)
    C = C[:, :18, :18]  # the extended matrix's spring-length DOFs served the steer axis
    cases = lambda x: x.reshape((nc, n) + x.shape[1:]) if _is_array(x) else x  # noqa: E731
    cv, C, states = jax.tree_util.tree_map(cases, (cv, C, states))
    if model.steered:  # steer angles and caster: not defined without a rack
        cv["axle"].update(jax.vmap(lambda c, t: ackermann(model, c, t))(cv, ref_toe))
        for side, values in caster_slopes(model, cv, drivers).items():
            cv[side].update(values)
    return SweepResult(values=cv, C=C, states=states)


def continuation(
    model: Model,
    drivers: Drivers,
    loads: Loads,
    base_loads: Loads,
    max_steps: int = 64,
    *,
    multipliers: bool = True,
) -> SweepResult:
    """Solve operating points by continuation from the design state; see the module doc.

    **Arguments:**

    - `drivers`, `loads`: per-step :class:`Drivers` and :class:`Loads` with a leading step
      axis ``(steps, ...)``, as :meth:`LoadCase.arrays` gives them, or with a leading case axis
      before it ``(cases, steps, ...)`` for several load cases solved together
      (:func:`jaxsusp.stacked`).
    - `base_loads`: the constant base :class:`Loads` (per case, with a case axis).
    - `max_steps`: Newton steps per operating point.
    - `multipliers`: recover the multipliers of the joints the reduced coordinates eliminate
      (the ball joints of the tree, and the joints of the one-unknown bodies), so that
      ``states.lam`` holds every joint's force. With ``False`` their entries of ``lam`` are
      zero and the rest is unchanged; the recovery (a second pass through the generalized
      forces at every step) is then not traced at all: what the optimiser, the DOE and the
      sensitivities do, which read no joint force.

    **Returns:** a :class:`SweepResult` with the inputs' leading axes. Does not raise on a
    point that does not converge (see :attr:`SweepResult.converged`; :func:`run` raises).
    """
    require_float64()
    if jnp.ndim(drivers.steer) not in (1, 2):
        raise ValueError(
            "drivers need a leading step axis, or a case axis and a step axis; got steer of "
            f"shape {jnp.shape(drivers.steer)}"
        )
    # One set of array types for every model of a structure: a leaf replaced by a weakly
    # typed array (``jnp.asarray(2e5)``) would compile the sweep anew.
    model = strong_floats(model)
    return _kernel(model, drivers, loads, base_loads, max_steps, multipliers)


def _check(model, res: SweepResult, name: str, n: int, inputs=None):
    """Raise :class:`EquilibriumError` at the first step that did not converge. `inputs`:
    the case's ``(drivers, loads, base_loads)`` (leading step axis), for the diagnosis of an
    elastic axle: the same step solved with the kinematic axle tells a geometry that does not
    assemble from an elastic solve that did not converge
    (:func:`jaxsusp._plausibility.explain_failure`)."""
    ok = np.asarray(res.converged)
    if not bool(np.all(ok)):
        k = int(np.argmin(ok))
        st = jax.tree_util.tree_map(lambda x: x[k] if eqx.is_array(x) else x, res.states)
        msg = f"{name}, step {k + 1} of {n}: " + failure_message(st) + "; " + diagnose(model, st)
        if inputs is not None:
            from ._plausibility import explain_failure

            d, lo, base = inputs
            one = lambda x: x[k] if eqx.is_array(x) else x  # noqa: E731
            d, lo = jax.tree_util.tree_map(one, (d, lo))
            try:
                why = explain_failure(model, d, lo, base)
            except Exception:  # (the diagnosis must not hide the failure it explains)
                why = None
            if why is not None:
                msg += "; " + why
        raise EquilibriumError(msg)


def _traced(x) -> bool:
    return isinstance(x, jax.core.Tracer)


def _steps_array(who: str, name: str, value, ndims: tuple, what: str):
    """`value` as a float array of `ndims` dimensions (shape only for JAX arrays, finite
    numbers too for Python and NumPy inputs), or an :class:`InputError`."""
    a: jax.Array | np.ndarray
    if isinstance(value, jax.Array):
        a = value
    else:
        try:
            a = np.asarray(value)
        except (TypeError, ValueError):
            raise InputError(f"{who}: {name}: expected {what}, got {shown(value)}") from None
        if a.dtype.kind not in "iuf" or a.dtype == np.bool_:
            raise InputError(f"{who}: {name}: expected {what}, got {shown(value)}")
        if not np.all(np.isfinite(a)):
            raise InputError(f"{who}: {name}: expected finite numbers, got {shown(value)}")
    if a.ndim not in ndims:
        raise InputError(f"{who}: {name}: expected {what}, got shape {tuple(a.shape)}")
    return jnp.asarray(a, float)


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

    A ``roll_vertical_force`` case is solved by :func:`_run_roll`, each of its sweeps in
    pieces of `chunk` steps too (its base point and its steps).

    `chunk`: solve in pieces of this many steps (outside ``jit``), each reached from design by
    the ramp and then continued step by step, and call ``progress(done, total)`` after each.
    Every piece has the same shape, so one compilation serves every load case of any length
    (the last piece is padded by repeating its last step). The equilibrium of the elastic axle
    does not depend on the path to it, so the result equals the unchunked one to the solver's
    tolerance.
    """
    check_model("jaxsusp.run", model)
    if not isinstance(case, LoadCase):
        raise InputError(
            f"jaxsusp.run: case: expected a jaxsusp.LoadCase (jaxsusp.loadcase(...) or "
            f"jaxsusp.load_loadcases(config)), got {type(case).__name__}"
        )
    if not model.steered and (why := unsteered_problem(case)) is not None:
        raise InputError(f"jaxsusp.run: load case {case.name!r}: {why}")
    if case.type == ROLL:
        return _run_roll(model, case, max_steps, throw, progress, chunk)
    drivers, loads, base = case.arrays()
    if chunk is None:
        res = continuation(model, drivers, loads, base, max_steps)
    else:
        res = _in_pieces(model, (drivers, loads, base), max_steps, chunk, progress, throw)
        if throw and not _traced(res.C) and not bool(np.all(res.converged)):
            _check(model, res, f"load case '{case.name}'", case.n, (drivers, loads, base))
        # The slopes along the sweep, over the whole of it (a piece alone has no neighbours
        # across its ends).
        one = lambda x: x[None]  # noqa: E731
        values = jax.tree_util.tree_map(one, res.values)
        if model.steered:
            slopes = caster_slopes(model, values, jax.tree_util.tree_map(one, drivers))
            for side, v in slopes.items():
                res.values[side].update({k: x[0] for k, x in v.items()})
    if throw and not _traced(res.C):
        _check(model, res, f"load case '{case.name}'", case.n, (drivers, loads, base))
        from ._plausibility import check_results

        check_results(model, f"load case '{case.name}'", res)
    return res


def _in_pieces(model, inputs, max_steps, chunk, progress=None, stop=False) -> SweepResult:
    """:func:`continuation` of ``inputs = (drivers, loads, base)`` (a step axis) in pieces of
    `chunk` steps, the last padded by repeating its last step, concatenated: every piece has
    one shape, so one compilation serves any step count. ``progress(done, total)`` after each
    piece; with `stop`, the pieces end at the first (concrete) one that did not converge."""
    drivers, loads, base = inputs
    n = drivers.steer.shape[0]
    pieces = []
    for a in range(0, n, chunk):
        idx = np.minimum(np.arange(a, a + chunk), n - 1)
        d, lo = jax.tree_util.tree_map(lambda x, i=idx: x[i], (drivers, loads))
        piece = continuation(model, d, lo, base, max_steps)
        pieces.append(piece)
        if stop and not _traced(piece.C) and not bool(np.all(piece.converged)):
            break  # reported by the caller; the progress does not count the failed piece
        if progress is not None:
            progress(min(a + chunk, n), n)
    return jax.tree_util.tree_map(
        lambda *xs: jnp.concatenate(xs)[:n] if eqx.is_array(xs[0]) else xs[0], *pieces
    )


ROLL_ITERATIONS = 3  # Newton iterations on the wheel heights before the final sweep
ROLL_TOLERANCE = 1e-6  # N (plus 1e-9 of the total): the total vertical force held


def _run_roll(model: Model, case: LoadCase, max_steps, throw, progress, chunk=None) -> SweepResult:
    """Adams/Car's "roll & vertical force" analysis: the axle rolled by the case's angles
    while the total vertical force stays what it is at the base point (no roll).

    Each step drives the wheel heights (pads, where the wheels have tyres) to ``base + h
    +- t / 2 * tan(roll)`` (+ on the left wheel; ``t`` the wheel centres' design track) and
    finds the common height ``h`` by Newton iterations on the total vertical force, each one
    a sweep of all steps with the base point first (one compiled kernel; with `chunk`, in
    pieces of that many steps, the compilation the other load cases use), the slope from the
    ride rates of both wheels. The result is the final sweep at the heights of one more
    Newton step taken with derivatives (the converged heights' tangent is then exact: the
    implicit function of the held total)."""
    drivers, loads, base = case.arrays()
    n = case.n
    idx = np.concatenate([[0], np.arange(n)])  # the base point, then the steps
    d0, lo = jax.tree_util.tree_map(lambda x: x[idx], (drivers, loads))
    y = [model.points[w.center_key][1] for w in model.wheels]
    roll = jnp.asarray((0.0,) + tuple(case.values)) * DEG
    half = 0.5 * jnp.abs(y[1] - y[0]) * jnp.tan(roll) / MM  # mm
    at_base = jnp.arange(n + 1) == 0

    def solve_at(h):
        wt = d0.wheel_travel + h[:, None] + half[:, None] * jnp.array([1.0, -1.0])
        d = eqx.tree_at(lambda d: d.wheel_travel, d0, wt)
        if chunk is None:
            return continuation(model, d, lo, base, max_steps)
        return _in_pieces(model, (d, lo, base), max_steps, chunk)

    def newton(h, res):
        total = jnp.sum(res.states.vertical_force, axis=-1)
        rate = res.values["left"]["ride_rate_N_per_mm"] + res.values["right"]["ride_rate_N_per_mm"]
        err = total - total[0]
        return h - jnp.where(at_base, 0.0, err / jax.lax.stop_gradient(rate)), err

    h = jnp.zeros(n + 1)
    for k in range(ROLL_ITERATIONS):
        res = solve_at(jax.lax.stop_gradient(h))
        h, _ = newton(jax.lax.stop_gradient(h), res)
        if progress is not None:
            progress(round(n * (k + 1) / (ROLL_ITERATIONS + 1)), n)
    full = solve_at(h)
    if progress is not None:
        progress(n, n)
    res = jax.tree_util.tree_map(lambda x: x[1:] if _is_array(x) else x, full)
    # The slopes along the steps alone (the base point is not a neighbour of the first),
    # every step a roll (its common height moves as the springs' and stops' forces change,
    # so the driven increments are not opposite).
    wt = (d0.wheel_travel + h[:, None] + half[:, None] * jnp.array([1.0, -1.0]))[1:]
    d = eqx.tree_at(lambda d: d.wheel_travel, drivers, wt)
    one = lambda x: x[None]  # noqa: E731
    slopes = (
        caster_slopes(
            model,
            jax.tree_util.tree_map(one, res.values),
            jax.tree_util.tree_map(one, d),
            rolling=np.ones((1, n), bool),
        )
        if model.steered
        else {}
    )
    for side, v in slopes.items():
        res.values[side].update({k: x[0] for k, x in v.items()})
    if throw and not _traced(res.C):
        _check(model, res, f"load case '{case.name}'", n, (d, loads, base))
        total = np.asarray(full.states.vertical_force).sum(-1)
        err = np.abs(total[1:] - total[0])
        k = int(np.argmax(err))
        if err[k] > ROLL_TOLERANCE + 1e-9 * abs(total[0]):
            raise EquilibriumError(
                f"load case '{case.name}', step {k + 1} of {n}: the total vertical force is "
                f"{total[k + 1]:.6g} N, {err[k]:.3g} N from the base point's {total[0]:.6g} N "
                f"after {ROLL_ITERATIONS} Newton iterations on the wheel heights (the ride "
                "rates change too fast over the step: a stop or a tyre lifting off?)"
            )
        from ._plausibility import check_results

        check_results(model, f"load case '{case.name}'", res)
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
    who = "jaxsusp.sweep"
    check_model(who, model)
    wt = _steps_array(
        who, "wheel_travel", wheel_travel, (1, 2), "(n,) parallel or (n, 2) left/right travel (mm)"
    )
    if wt.ndim == 1:
        wt = jnp.stack([wt, wt], axis=1)
    n = wt.shape[0]
    if n < 1 or wt.shape[1] != 2:
        raise InputError(
            f"{who}: wheel_travel: expected (n,) or (n, 2) with n >= 1 steps, got shape "
            f"{tuple(wt.shape)}"
        )
    if rack_travel is None:
        rt = jnp.zeros(n)
    else:
        rt = _steps_array(who, "rack_travel", rack_travel, (0, 1), f"a number or ({n},) (mm)")
        if rt.ndim == 1 and rt.shape[0] != n:
            raise InputError(
                f"{who}: rack_travel: expected one value per step of wheel_travel ({n},), got "
                f"shape {tuple(rt.shape)}"
            )
        rt = jnp.broadcast_to(rt, (n,))
    if loads is None:
        loads = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (n,) + x.shape), Loads())
    elif not isinstance(loads, Loads):
        raise InputError(f"{who}: loads: expected a jaxsusp.Loads, got {type(loads).__name__}")
    else:
        for f in ("contact_force", "center_force", "center_moment", "rack_force"):
            shape = tuple(getattr(loads, f).shape)
            if shape[:1] != (n,) or len(shape) != (1 if f == "rack_force" else 3):
                raise InputError(
                    f"{who}: loads: every array needs a leading step axis of {n} (one row per "
                    f"step of wheel_travel); {f} has shape {shape}"
                )
    if not isinstance(max_steps, int) or isinstance(max_steps, bool) or max_steps < 1:
        raise InputError(f"{who}: max_steps: expected an integer >= 1, got {max_steps!r}")
    if not model.steered:
        for what, v in (("rack_travel", rt), ("loads.rack_force", loads.rack_force)):
            if not _traced(v) and bool(np.any(np.asarray(v) != 0.0)):
                raise InputError(
                    f"{who}: {what}: an unsteered axle (toe links to the body) has no rack; "
                    "leave it at 0"
                )
    drivers = jax.vmap(lambda w, r: Drivers(w, r))(wt, rt)
    res = continuation(model, drivers, loads, Loads(), max_steps)
    if throw and not _traced(res.C):
        _check(model, res, name, n)
        from ._plausibility import check_results

        check_results(model, name, res)
    return res
