"""Newton's method with a backtracking line search, as an optimistix root finder.

It plugs into ``optx.root_find`` so that the solution is differentiated with
``optx.ImplicitAdjoint`` (the iterations are never differentiated).

Each step factorises the Jacobian at the point it has just accepted, so the factors of the
last step are those of the Jacobian at the solution: the compliance matrix and the next
operating point of a sweep use them (``Factors``), and no second Jacobian or factorisation
is formed per operating point. A solve started from a previous solution with that solution's
factors takes its first step with them: along a continuation that first step is the tangent
predictor (the Jacobian of the last point applied to the change of the drivers and loads).

The axle's unknowns are body increments ``(dp, theta)`` from the poses the solve starts at
(``R = exp(theta) @ R_ref``), then multipliers and driver unknowns. A Jacobian at ``theta``
relates to the one of the same residual in the local coordinates at that point (the next
solve starts there with ``theta = 0``) by the left Jacobian ``T = J_l(theta)`` of every body:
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
import jax
import jax.numpy as jnp
import lineax as lx
import optimistix as optx
from jaxtyping import Array, Float, Int

from ._linalg import factor, factor_solve
from ._rotation import left_jacobian, left_jacobian_inverse


class Factors(eqx.Module):
    """LU factors of the solver's Jacobian at a point and the left Jacobians ``T`` (one
    ``3 x 3`` per body) that turn them into the local coordinates there (module doc)."""

    lu: Float[Array, "n n"]
    piv: Array
    T: Float[Array, "nb 3 3"]


def _rotate(T, x, transpose: bool):
    """Apply ``T`` (or ``T^T``) to the rotational entries of every body in ``x`` ((n,) or
    (n, m)); multipliers and driver unknowns are left as they are."""
    nb = T.shape[0]
    nq = 6 * nb
    q = x[:nq].reshape((nb, 2, 3) + x.shape[1:])
    spec = "bji,bj...->bi..." if transpose else "bij,bj...->bi..."
    rot = jnp.einsum(spec, T, q[:, 1])
    q = jnp.stack([q[:, 0], rot], axis=1).reshape((nq,) + x.shape[1:])
    return jnp.concatenate([q, x[nq:]])


def local_solve(factors: Factors, r):
    """``J_local^-1 r`` from the factors (``T J^-1 T^T r``)."""
    x = factor_solve((factors.lu, factors.piv), _rotate(factors.T, r, transpose=True))
    return _rotate(factors.T, x, transpose=False)


def solution_factors(factors: Factors, y, n_bodies: int) -> Factors:
    """The last step's factors in the local coordinates at the solution ``y``:
    ``T = J_l(theta) T_step`` (``T_step`` is I for factors of ``f``'s Jacobian formed in this
    solve, ``J_l(theta)^-1`` for local ones, and a previous solution's ``T`` when the solve
    took no step, where ``theta = 0``)."""
    theta = jax.lax.stop_gradient(y[: 6 * n_bodies]).reshape(n_bodies, 6)[:, 3:]
    T = jax.vmap(left_jacobian)(theta) @ factors.T
    return Factors(factors.lu, factors.piv, T)


class _NewtonState(eqx.Module):
    f: Float[Array, " n"]
    factors: Factors
    step_size: Float[Array, ""]
    result: optx.RESULTS
    steps: Int[Array, ""]


def _factorise(J):
    lu, piv = factor(J)
    return lu, piv


class DampedNewton(optx.AbstractRootFinder):
    """Newton with backtracking on ``|f|^2``, keeping the factors of its last Jacobian.

    **Arguments:**

    - `n_bodies`: bodies of the axle (the first ``6 n_bodies`` unknowns are their increments).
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

    ``options={"factors": Factors}`` starts from the factors of a previous solution (in its
    local coordinates, which are the ones this solve starts in); otherwise the Jacobian at
    the starting point is formed and factorised first.
    """

    n_bodies: int = eqx.field(static=True)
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

    def _factors(self, fn, y, args):
        lu, piv = _factorise(self._jac(fn, y, args))
        nb = self.n_bodies
        if self.local:
            theta = y[: 6 * nb].reshape(nb, 6)[:, 3:]
            T = jax.vmap(left_jacobian_inverse)(theta)
        else:
            T = jnp.broadcast_to(jnp.eye(3, dtype=y.dtype), (nb, 3, 3))
        return jax.lax.stop_gradient(Factors(lu, piv, T))

    def _merit_norm(self, f):
        return f if self.weights is None else f * self.weights

    def _tol_norm(self, f):
        return f if self.tol_weights is None else f * self.tol_weights

    def _jac(self, fn, y, args):
        f_only = lambda z: fn(z, args)[0]  # noqa: E731
        return jax.jacfwd(f_only)(y) if self.jacobian is None else self.jacobian(y, args)

    def init(self, fn, y, args, options, f_struct, aux_struct, tags):
        del aux_struct, tags
        f0, _ = fn(y, args)
        prev = (options or {}).get("factors")
        prev = self._factors(fn, y, args) if prev is None else jax.lax.stop_gradient(prev)
        return _NewtonState(
            f=f0,
            factors=prev,
            step_size=jnp.array(1.0, f_struct.dtype),
            result=optx.RESULTS.successful,
            steps=jnp.array(0),
        )

    def step(self, fn, y, args, options, state, tags):
        del options, tags

        def f_only(z):
            return fn(z, args)[0]

        fx = state.f
        # The Newton step with the factors at hand: those of the last accepted point (in the
        # coordinates of this solve, T = I) or, on the first step of a solve started from a
        # previous solution, that solution's in its local coordinates (the tangent predictor).
        diff = local_solve(state.factors, fx)
        # A singular J gives a non-finite step.
        solved = jnp.all(jnp.isfinite(diff))
        diff = jnp.where(solved, diff, 0.0)
        # Cap the motion of the bodies (0.1 m, 0.1 rad): near a singular configuration the
        # Newton step can be huge; the cap keeps iterates physical. Multipliers and driver
        # forces are not capped: the residual is linear in them, and capping them in a
        # heavily loaded axle (tens of kN in the joints) only slows Newton down.
        size = jnp.max(jnp.abs(diff[: 6 * self.n_bodies]))
        diff = diff * jnp.where(size > self.max_step, self.max_step / size, 1.0)
        # Halve the step until Armijo's condition holds (at most `ladder` times), evaluating
        # one candidate at a time: near a solution the full step is taken after one residual
        # (under vmap the loop runs until every member has its step). Accept the first that
        # satisfies it, the longest; if none does, the one with the smallest merit.
        m0 = jnp.sum(self._merit_norm(fx) ** 2)

        def trial(alpha):
            yc = y - alpha * diff
            fc = f_only(yc)
            merit = jnp.sum(self._merit_norm(fc) ** 2)
            merit = jnp.where(jnp.isfinite(merit), merit, jnp.inf)
            return yc, fc, merit, merit <= (1.0 - 2e-4 * alpha) * m0

        def searching(c):
            k, ok = c[0], c[1]
            return (~ok) & (k <= self.ladder)

        def halve(c):
            k, _, alpha, best = c
            yc, fc, merit, ok = trial(alpha)
            better = ok | (merit < best[2]) | (k == 0)
            best = jax.tree_util.tree_map(
                lambda new, old: jnp.where(better, new, old), (yc, fc, merit, alpha), best
            )
            return k + 1, ok, 0.5 * alpha, best

        one = jnp.array(1.0, y.dtype)
        init = (jnp.array(0), jnp.array(False), one, (y, fx, jnp.array(jnp.inf, y.dtype), one))
        _, _, _, (new_y, f_new, _, step) = jax.lax.while_loop(searching, halve, init)
        finite = jnp.all(jnp.isfinite(new_y)) & jnp.all(jnp.isfinite(f_new))
        result = optx.RESULTS.where(
            solved,
            optx.RESULTS.where(finite, optx.RESULTS.successful, optx.RESULTS.nonfinite),
            optx.RESULTS.promote(lx.RESULTS.singular),
        )
        new_y = jnp.where(finite, new_y, y)
        f_new = jnp.where(finite, f_new, fx)
        # The Jacobian at the accepted point, factorised: the next step's, or (at the
        # solution) the one the compliance matrix and the next operating point use.
        # Fresh factors are in this solve's coordinates (T = I, or J_l^-1 with `local`); the
        # caller turns them into the local coordinates at the solution
        # (:func:`solution_factors`).
        new_state = _NewtonState(
            f=f_new,
            factors=self._factors(fn, new_y, args),
            step_size=step,
            result=result,
            steps=state.steps + 1,
        )
        # The axle's residual has no auxiliary output (root_find's has_aux=False).
        return new_y, new_state, None

    def terminate(self, fn, y, args, options, state, tags):
        del fn, y, args, options, tags
        failed = state.result != optx.RESULTS.successful
        converged = self.norm(self._tol_norm(state.f)) < self.atol
        if self.refuse is not None:
            failed = failed | self.refuse
        return failed | converged, state.result

    def postprocess(self, fn, y, aux, args, options, state, tags, result):
        return y, aux, {}
