"""Newton's method with a backtracking line search, as an optimistix root finder.

It plugs into ``optx.root_find``. The axle's solves are differentiated implicitly with the
solver's own factors (``jaxsusp._equilibrium._implicit``); for other root finds with
``optx.ImplicitAdjoint``, :class:`SolverJacobianSolve` does the adjoint's linear solves with
the solver's own Jacobian (the iterations are never differentiated either way).

A step is a Newton step with the factors at hand (with a line search), then chord steps
with the same factors (one residual each, kept while each cuts the merit norm by at least
``chord_rate``), then the Jacobian at the point reached, factorised. The solve ends when the
residual is below the tolerance: the factors of the last step are then those of the
Jacobian at the solution, and the compliance matrix and the next operating point of a sweep
use them (``Factors``), so no second Jacobian or factorisation is formed per operating
point. With them a last Newton correction (no residual) takes the error from the order of
the tolerance to the order of its square. A solve started from a previous solution with
that solution's factors takes its first step with them: along a continuation that first
step is the tangent predictor (the Jacobian of the last point applied to the change of the
drivers and loads).

The axle's unknowns are body increments from the poses the solve starts at (rotations
``theta``, ``R = exp(theta) @ R_ref``, and translations: each body's ``(dp, theta)`` in the
full layout, or every body's ``theta`` first and then the free bodies' ``dp`` in the reduced
coordinates the axle is solved in, ``rotations_first``), then multipliers and driver
unknowns. A Jacobian at ``theta`` relates to the one of the same residual in the local
coordinates at that point (the next solve starts there with ``theta = 0``) by the left
Jacobian ``T = J_l(theta)`` of every body:
columns ``d(local) = T d(theta)``, rows of the rotational forces ``Q = T^T Q_local``, so
``J_local^-1 = T J^-1 T^T`` (up to terms proportional to the residual, zero at the solution).
``Factors.T`` holds the ``T`` of each body; :func:`local_solve` applies ``J_local^-1``.

The line search halves the step until Armijo's condition on ``|f|^2`` holds, one residual
per trial (near a solution, one residual per step), at most ``ladder`` times; it accepts the
first step that satisfies it (the longest) and otherwise the one with the smallest ``|f|``;
the Newton step itself is capped in length first. The merit weighs the rows (the axle weighs
its force rows by its stiffness level, so that a force residual counts as the motion it
causes). Termination is on the residual itself: ``max|w f| < atol`` with ``f`` in the
solver's scaled units and weights ``w`` of their own (the axle's loosen the force rows only
where float64 cannot resolve the absolute tolerance).
"""

from collections.abc import Callable
from typing import Any

import equinox as eqx
import equinox.internal as eqxi
import jax
import jax.numpy as jnp
import lineax as lx
import optimistix as optx
from jaxtyping import Array, Bool, Float, Int

from ._linalg import factor, factor_solve
from ._rotation import left_jacobian, left_jacobian_inverse


class Factors(eqx.Module):
    """LU factors of the solver's Jacobian at a point and the left Jacobians ``T`` (one
    ``3 x 3`` per body) that turn them into the local coordinates there (module doc)."""

    lu: Float[Array, "n n"]
    piv: Array
    T: Float[Array, "nb 3 3"]
    plain: bool = eqx.field(static=True, default=False)  # made in plain JAX (`_linalg`)
    rotations_first: bool = eqx.field(static=True, default=False)  # the unknowns' layout


def rotations(y, n_bodies: int, rotations_first: bool):
    """The bodies' rotation increments ``(nb, 3, ...)`` in ``y``: the first ``3 nb`` entries
    (reduced layout, :mod:`jaxsusp._reduced`) or entries 3-5 of each body's six."""
    if rotations_first:
        return y[: 3 * n_bodies].reshape((n_bodies, 3) + y.shape[1:])
    return y[: 6 * n_bodies].reshape((n_bodies, 6) + y.shape[1:])[:, 3:]


def _rotate(T, x, transpose: bool, rotations_first: bool):
    """Apply ``T`` (or ``T^T``) to the rotational entries of every body in ``x`` ((n,) or
    (n, m)); translations, multipliers and driver unknowns are left as they are."""
    nb = T.shape[0]
    spec = "bji,bj...->bi..." if transpose else "bij,bj...->bi..."
    rot = jnp.einsum(spec, T, rotations(x, nb, rotations_first))
    if rotations_first:
        return jnp.concatenate([rot.reshape((3 * nb,) + x.shape[1:]), x[3 * nb :]])
    nq = 6 * nb
    q = x[:nq].reshape((nb, 2, 3) + x.shape[1:])
    q = jnp.stack([q[:, 0], rot], axis=1).reshape((nq,) + x.shape[1:])
    return jnp.concatenate([q, x[nq:]])


def local_solve(factors: Factors, r, transpose: bool = False):
    """``J_local^-1 r`` from the factors (``T J^-1 T^T r``), or with ``transpose`` the
    transposed solve ``J_local^-T r`` (``T J^-T T^T r``)."""
    lu = (factors.lu, factors.piv)
    first = factors.rotations_first
    x = factor_solve(lu, _rotate(factors.T, r, True, first), transpose, plain=factors.plain)
    return _rotate(factors.T, x, False, first)


def solution_factors(factors: Factors, y, n_bodies: int) -> Factors:
    """The last step's factors in the local coordinates at the solution ``y``:
    ``T = J_l(theta) T_step`` (``T_step`` is I for factors of ``f``'s Jacobian formed in this
    solve, ``J_l(theta)^-1`` for local ones, and a previous solution's ``T`` when the solve
    took no step, where ``theta = 0``)."""
    theta = rotations(jax.lax.stop_gradient(y), n_bodies, factors.rotations_first)
    T = jax.vmap(left_jacobian)(theta) @ factors.T
    return Factors(factors.lu, factors.piv, T, factors.plain, factors.rotations_first)


def blank_factors(
    n: int, n_bodies: int, dtype, rotations_first: bool, plain: bool = False
) -> Factors:
    """Placeholder factors (the identity) with the structure of :func:`factor`'s: what a
    solve that forms its own first Jacobian is given (``options={"fresh": True}``), e.g. the
    first row of a scan whose carry holds the factors."""
    # The identity permutation: int32 from LAPACK's pivots, the default int in plain JAX.
    # (Not `jax.eval_shape(factor, ...)`: its trace cache ignores the linear-algebra mode.)
    piv = jnp.arange(n) if plain else jnp.arange(n, dtype=jnp.int32)
    lu = jnp.eye(n, dtype=dtype)
    T = jnp.broadcast_to(jnp.eye(3, dtype=dtype), (n_bodies, 3, 3))
    return Factors(lu, piv, T, plain, rotations_first)


class _NewtonState(eqx.Module):
    f: Float[Array, " n"]  # the residual at y (not yet evaluated before the first step: inf)
    factors: Factors
    seeded: Bool[Array, ""]  # `factors` are a Jacobian's (else the first step forms them)
    step_size: Float[Array, ""]
    result: optx.RESULTS
    steps: Int[Array, ""]  # calls of `step`
    newton: Int[Array, ""]  # Newton steps (the calls less a first one that only set up)
    chords: Int[Array, ""]


def tied(tree, like):
    """`tree` with every array leaf made to depend on the scalar `like` without changing its
    value (floats minus an exact +0 from it, which keeps even a zero's sign; integers plus
    ``zero != 0``, booleans or it).

    Under ``vmap`` a loop's carry that starts unbatched and becomes batched in the body
    costs JAX's batching rule one more pass over the body (``while_loop`` and ``scan``
    batch their body until the carry's batched set is a fixed point, and then once more
    with everything batched where the loop's predicate is), nested loops multiplying it.
    Tied to a batched input, the carry is batched from the start: one pass."""
    like = jnp.asarray(like)
    zero = jnp.where(jnp.isfinite(like), jnp.abs(0.0 * like), 0.0)
    nz = zero != 0

    def one(x):
        if not eqx.is_array(x):
            return x
        if jnp.issubdtype(x.dtype, jnp.inexact):
            return x - zero.astype(x.dtype)
        return x | nz if x.dtype == jnp.bool_ else x + nz.astype(x.dtype)

    return jax.tree_util.tree_map(one, tree)


def _where(pred, new, old):
    return jax.tree_util.tree_map(lambda a, b: jnp.where(pred, a, b), new, old)


class DampedNewton(optx.AbstractRootFinder):
    """Newton with backtracking on ``|f|^2`` and chord steps, keeping the factors of its
    last Jacobian.

    **Arguments:**

    - `n_bodies`: bodies of the axle (the first ``6 n_bodies`` unknowns are their increments).
    - `rotations_first`: the layout of the reduced coordinates instead: the first
      ``3 n_bodies`` unknowns are the bodies' rotations, then come translations
      (:mod:`jaxsusp._reduced`).
    - `n_motion`: the number of motion unknowns (rotations and translations; the step cap
      applies to them), ``6 n_bodies`` by default.
    - `atol`: convergence when ``max|f| < atol`` (``f`` is the scaled residual).
    - `rtol`: kept for the optimistix interface; unused (no relative test on ``f = 0``).
    - `ladder`: number of halvings tried by the line search.
    - `max_step`: the largest Newton step (max-norm, scaled units) before the line search.
    - `jacobian`: ``jacobian(y, args)``, the Jacobian of ``fn(., args)`` at ``y``; default
      ``jax.jacfwd``. A plain function of its arguments: it must not close over traced
      values (the solver is static data of the implicit adjoint); the axle passes its
      assembled one.
    - `weights`: per-row weights of ``f`` in the line search's merit ``|w f|^2``.
    - `tol_weights`: per-row weights of ``f`` in the convergence test ``max|w f| < atol``.
      Neither changes the Newton step.
    - `local`: `jacobian` gives the Jacobian in the local coordinates at ``y`` (rotation
      increments from the poses there), ``J_local``, not that of ``f``: the factors then
      carry ``T = J_l(theta)^-1`` of every body, so that :func:`local_solve` applies
      ``T J_local^-1 T^T``, the inverse of ``f``'s Jacobian up to terms proportional to
      ``f`` (exact at a solution; Newton keeps its convergence).
    - `refuse`: a boolean; where true the solver stops before its first step (the problem
      is known to be beyond what it resolves, e.g. rates float64 cannot hold together), so
      that the failure is immediate and identical for every member of a batch.
    - `chords`: at most this many chord steps per step (residuals with the factors at hand,
      after the Newton step); 0 gives plain damped Newton.
    - `chord_rate`: a chord step is kept only if it cuts the merit norm ``|w f|`` by at
      least this factor (0.25: a chord costs one residual, about a third of a Newton step
      with its Jacobian and factorisation).

    ``options={"factors": Factors}`` starts from the factors of a previous solution (in its
    local coordinates, which are the ones this solve starts in); otherwise (or with
    ``options["fresh"]`` true, a traced flag: the factors given are placeholders,
    :func:`blank_factors`) the first step only evaluates the residual and forms and
    factorises the Jacobian at the starting point. The residual and the Jacobian each have
    one call site in the traced solver (the step's loop, and the end of the step).
    """

    n_bodies: int = eqx.field(static=True)  # type: ignore[misc]  # (optimistix's fields)
    rotations_first: bool = eqx.field(static=True, default=False)
    n_motion: int | None = eqx.field(static=True, default=None)
    rtol: float = 0.0
    atol: float = 1e-10
    norm: Any = optx.max_norm
    ladder: int = 10
    max_step: float = 0.1
    jacobian: Callable | None = None
    weights: Array | None = None
    tol_weights: Array | None = None
    refuse: Array | None = None
    local: bool = eqx.field(static=True, default=False)
    chords: int = eqx.field(static=True, default=8)
    chord_rate: float = eqx.field(static=True, default=0.25)
    plain: bool = eqx.field(static=True, default=False)  # factorise in plain JAX (_linalg)

    def _factors(self, fn, y, args):
        lu, piv = factor(self._jac(fn, y, args), self.plain)
        nb = self.n_bodies
        if self.local:
            theta = rotations(y, nb, self.rotations_first)
            T = jax.vmap(left_jacobian_inverse)(theta)
        else:
            T = jnp.broadcast_to(jnp.eye(3, dtype=y.dtype), (nb, 3, 3))
        factors = Factors(lu, piv, T, self.plain, self.rotations_first)
        return jax.lax.stop_gradient(factors)

    def _merit_norm(self, f):
        return f if self.weights is None else f * self.weights

    def _merit(self, f):
        return jnp.sum(self._merit_norm(f) ** 2)

    def _converged(self, f):
        return self.norm(self._tol_norm(f)) < self.atol

    def _capped(self, diff):
        # Cap the motion of the bodies (0.1 m, 0.1 rad): near a singular configuration the
        # Newton step can be huge; the cap keeps iterates physical. Multipliers and driver
        # forces are not capped: the residual is linear in them, and capping them in a
        # heavily loaded axle (tens of kN in the joints) only slows Newton down.
        n = 6 * self.n_bodies if self.n_motion is None else self.n_motion
        size = jnp.max(jnp.abs(diff[:n]))
        return diff * jnp.where(size > self.max_step, self.max_step / size, 1.0)

    def _tol_norm(self, f):
        return f if self.tol_weights is None else f * self.tol_weights

    def _jac(self, fn, y, args):
        f_only = lambda z: fn(z, args)[0]  # noqa: E731
        return jax.jacfwd(f_only)(y) if self.jacobian is None else self.jacobian(y, args)

    def init(self, fn, y, args, options, f_struct, aux_struct, tags):
        # The residual at y is not evaluated here but in the first step's loop, and the
        # Jacobian (without given factors) only at the end of a step: one call site of
        # each in the traced solver.
        del fn, args, aux_struct, tags
        options = options or {}
        prev = options.get("factors")
        fresh = options.get("fresh")
        if prev is None:
            prev = blank_factors(
                y.shape[0], self.n_bodies, y.dtype, self.rotations_first, self.plain
            )
            seeded = jnp.array(False)
        else:
            seeded = jnp.array(True) if fresh is None else ~jnp.asarray(fresh, bool)
        state = _NewtonState(
            f=jnp.full(f_struct.shape, jnp.inf, f_struct.dtype),
            factors=jax.lax.stop_gradient(prev),
            seeded=seeded,
            step_size=jnp.array(1.0, f_struct.dtype),
            result=optx.RESULTS.successful,  # type: ignore[arg-type]
            steps=jnp.array(0),
            newton=jnp.array(0),
            chords=jnp.array(0),
        )
        return tied(state, jax.lax.stop_gradient(y[0]))

    def step(self, fn, y, args, options, state, tags):
        del options, tags

        def f_only(z):
            return fn(z, args)[0]

        # The first step starts by evaluating the residual at y (the loop's first iteration,
        # `ev`); without factors (`seeded` false) it ends there and only forms them (a set-up
        # step: no Newton step is taken, none is counted).
        first = state.steps == 0
        setup = first & ~state.seeded
        fx = jnp.where(first, 0.0, state.f)
        # The Newton step with the factors at hand: those of the last accepted point (in the
        # coordinates of this solve, T = I) or, on the first step of a solve started from a
        # previous solution, that solution's in its local coordinates (the tangent predictor).
        diff = self._capped(local_solve(state.factors, fx))
        # A singular J gives a non-finite step.
        solved = jnp.all(jnp.isfinite(diff))
        diff = jnp.where(solved, diff, 0.0)
        m0 = self._merit(fx)

        # One loop, one residual per iteration, in up to three phases:
        # 0. (first step only) the residual at y, and from it the Newton step;
        # 1. line search: halve the step until Armijo's condition holds (at most `ladder`
        #    times); accept the first step that satisfies it (the longest), or if none does the
        #    one with the smallest merit. Near a solution the full step is taken after one
        #    residual (under vmap the loop runs until every member is done).
        # 2. chord steps: more steps with the same factors from the accepted point, as long as
        #    each cuts the merit norm by at least `chord_rate` and the residual has not
        #    converged (at most `chords`). Along a continuation the solve usually converges
        #    here, and forms the Jacobian only where it stops (below). A chord step that does
        #    not contract enough is not taken.
        # `s` is the chord step from the accepted point (after phase 0: the Newton step).
        def body(c):
            k, ev, chording, alpha, acc, best, n_chords, _, diff, solved, m0, s = c
            y_acc, f_acc, m_acc = acc
            yc = jnp.where(ev, y, jnp.where(chording, y_acc - s, y - alpha * diff))
            fc = f_only(yc)
            mc = self._merit(fc)
            finite = jnp.isfinite(mc) & jnp.all(jnp.isfinite(yc))
            mc = jnp.where(finite, mc, jnp.inf)
            m0 = jnp.where(ev, mc, m0)
            # the line search
            search = ~ev & ~chording
            armijo = mc <= (1.0 - 2e-4 * alpha) * m0
            better = search & (armijo | (mc < best[2]) | (k == 0))
            best = _where(better, (yc, fc, mc, alpha), best)
            searched = search & (armijo | (k >= self.ladder))
            # the chords
            contracted = chording & finite & (mc <= self.chord_rate**2 * m_acc)
            acc = _where(ev | contracted, (yc, fc, mc), _where(searched, best[:3], acc))
            n_chords = n_chords + chording.astype(n_chords.dtype)
            s = self._capped(local_solve(state.factors, acc[1]))
            solved = jnp.where(ev, jnp.all(jnp.isfinite(s)), solved)
            diff = jnp.where(ev, jnp.where(solved, s, 0.0), diff)
            go = jnp.where(
                chording,
                contracted,
                ~searched | (solved & jnp.all(jnp.isfinite(acc[0])) & jnp.isfinite(acc[2])),
            )
            go = jnp.where(ev, ~setup & finite & solved, go)
            go = go & (n_chords < self.chords) & ~self._converged(acc[1])
            k = jnp.where(ev, k, k + 1)
            alpha = jnp.where(ev, alpha, 0.5 * alpha)
            out = (k, jnp.array(False), chording | searched, alpha, acc, best, n_chords, go)
            return out + (diff, solved, m0, s)

        one = jnp.array(1.0, y.dtype)
        inf = jnp.array(jnp.inf, y.dtype)
        zero = jnp.array(0)
        init: tuple = (zero, first, jnp.array(False), one, (y, fx, m0), (y, fx, inf, one), zero)
        init += (jnp.array(True), diff, solved, m0, diff)
        init = tied(init, jax.lax.stop_gradient(y[0]))
        final = jax.lax.while_loop(lambda c: c[7], body, init)
        (new_y, f_new, _), step, n_chords, solved = final[4], final[5][3], final[6], final[9]
        finite = jnp.all(jnp.isfinite(new_y)) & jnp.all(jnp.isfinite(f_new))
        result = optx.RESULTS.where(
            solved | setup,
            optx.RESULTS.where(finite, optx.RESULTS.successful, optx.RESULTS.nonfinite),
            optx.RESULTS.promote(lx.RESULTS.singular),
        )
        new_y = jnp.where(finite, new_y, y)
        # A failed step keeps the last residual; the first step has none but its own (which
        # is then reported, e.g. NaN from NaN parameters).
        f_new = jnp.where(finite | first, f_new, fx)
        # The Jacobian at the accepted point, factorised: the next step's, or (at the
        # solution) the one the compliance matrix and the next operating point use.
        # Fresh factors are in this solve's coordinates (T = I, or J_l^-1 with `local`); the
        # caller turns them into the local coordinates at the solution
        # (:func:`solution_factors`).
        factors = self._factors(fn, new_y, args)
        # Converged: one last Newton correction with these factors, without a residual. The
        # chords stop as soon as the residual is below the tolerance, where the error is of
        # the order of the tolerance over the stiffness (1e-7 N at 30 N/mm: 3e-12 m); the
        # correction takes it to the order of its square, as a last Newton step would. The
        # residual kept (`f`, reported) is the one before it, an upper bound. The factors
        # are those of the point before it: their Jacobian differs by the correction's
        # relative size.
        correction = local_solve(factors, f_new)
        correct = finite & self._converged(f_new) & jnp.all(jnp.isfinite(correction))
        new_y = jnp.where(correct, new_y - correction, new_y)
        new_state = _NewtonState(
            f=f_new,
            factors=factors,
            seeded=jnp.array(True),
            step_size=step,
            result=result,
            steps=state.steps + 1,
            newton=state.newton + (~setup).astype(state.newton.dtype),
            chords=state.chords + n_chords,
        )
        # The axle's residual has no auxiliary output (root_find's has_aux=False).
        return new_y, new_state, None

    def terminate(self, fn, y, args, options, state, tags):
        del fn, y, args, options, tags
        failed = state.result != optx.RESULTS.successful
        converged = self._converged(state.f) & (state.steps > 0)
        result = state.result
        if self.refuse is not None:
            failed = failed | self.refuse
            result = optx.RESULTS.where(self.refuse, optx.RESULTS.nonlinear_divergence, result)
        return failed | converged, result

    def postprocess(self, fn, y, aux, args, options, state, tags, result):
        return y, aux, {}


class SolverJacobianSolve(lx.AbstractLinearSolver):
    """The implicit adjoint's linear solves with :class:`DampedNewton`'s own Jacobian.

    ``optx.ImplicitAdjoint`` differentiates a root ``f(y*, args) = 0`` by solving with the
    Jacobian ``df/dy`` at ``y*``, given as a ``lineax.JacobianLinearOperator``; lineax's
    default LU would form that matrix by forward mode over every unknown (one JVP of the whole
    residual per column). This solver forms it as the Newton steps do (the solver's
    ``jacobian``, assembled from per-element blocks, in the local coordinates at ``y*``) and
    factorises it once; the forward and the transposed (reverse-mode) solves use those
    factors. At a solution the result is the exact ``(df/dy)^-1`` (:func:`local_solve`).

    The operator must be the one ``optx.root_find`` builds with a :class:`DampedNewton` that
    has a ``jacobian``; any other operator is solved with ``lineax.LU``.
    """

    def init(self, operator, options):
        newton = _root_find_newton(operator)
        if newton is None:
            return None, lx.LU().init(operator, options), eqxi.Static(False)
        fn, solver, args = newton
        return solver._factors(fn, operator.x, args), None, eqxi.Static(False)

    def compute(self, state, vector, options):
        factors, lu_state, transpose = state
        if factors is None:
            return lx.LU().compute(lu_state, vector, options)
        x = local_solve(factors, vector, transpose.value)
        return x, lx.RESULTS.successful, {}

    def transpose(self, state, options):
        factors, lu_state, transpose = state
        if factors is None:
            lu_state, options = lx.LU().transpose(lu_state, options)
        return (factors, lu_state, eqxi.Static(not transpose.value)), {}

    def conj(self, state, options):
        return state, {}  # real

    def assume_full_rank(self):
        return True


def _root_find_newton(operator):
    """``(fn, solver, args)`` of the root find behind an implicit-adjoint operator, if it is
    one of :class:`DampedNewton` with its own ``jacobian`` (optimistix passes the root find's
    inputs ``(fn, solver, y0, args, ...)`` as the operator's arguments)."""
    if not isinstance(operator, lx.JacobianLinearOperator):
        return None
    try:
        _, _, inputs = operator.args
        fn, solver, _, args = inputs[:4]
    except (TypeError, ValueError):
        return None
    if not isinstance(solver, DampedNewton) or solver.jacobian is None:
        return None
    return fn, solver, args
