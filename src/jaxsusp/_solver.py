"""Newton's method with a backtracking line search, as an optimistix root finder.

It plugs into ``optx.root_find`` so that the solution is differentiated with
``optx.ImplicitAdjoint`` (the iterations are never differentiated).

The line search tries a fixed ladder of step lengths at once (``vmap``), so the control
flow is identical for every member of a batch. It accepts the longest step that satisfies
Armijo's condition on ``|f|^2`` and otherwise the one with the smallest ``|f|``; the
Newton step itself is capped in length first. Termination is on the residual itself:
``max|f| < atol`` with ``f`` in the solver's scaled units.
"""

from collections.abc import Callable
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import optimistix as optx
from jaxtyping import Array, Float, Int

from ._linalg import newton_solve


class _NewtonState(eqx.Module):
    f: Float[Array, " n"]
    step_size: Float[Array, ""]
    result: optx.RESULTS
    steps: Int[Array, ""]


class DampedNewton(optx.AbstractRootFinder):
    """Newton with backtracking on ``|f|^2``.

    **Arguments:**

    - `atol`: convergence when ``max|f| < atol`` (``f`` is the scaled residual).
    - `rtol`: kept for the optimistix interface; unused (no relative test on ``f = 0``).
    - `ladder`: number of halvings tried by the line search.
    - `max_step`: the largest Newton step (max-norm, scaled units) before the line search.
    - `jacobian`: ``jacobian(f, y)``, the Jacobian of ``f`` at ``y``; default ``jax.jacfwd``
      (the axle passes its sparse, coloured one).
    """

    rtol: float = 0.0
    atol: float = 1e-10
    norm: Any = optx.max_norm
    ladder: int = 10
    max_step: float = 0.1
    jacobian: Callable | None = None

    def init(self, fn, y, args, options, f_struct, aux_struct, tags):
        del options, aux_struct, tags
        return _NewtonState(
            f=jnp.full(f_struct.shape, jnp.inf, f_struct.dtype),
            step_size=jnp.array(1.0, f_struct.dtype),
            result=optx.RESULTS.successful,
            steps=jnp.array(0),
        )

    def step(self, fn, y, args, options, state, tags):
        del options, tags

        def f_only(z):
            return fn(z, args)[0]

        fx, aux = fn(y, args)
        J = jax.jacfwd(f_only)(y) if self.jacobian is None else self.jacobian(f_only, y)
        # LU with partial pivoting (what lineax.LU does), called directly: lineax compares the
        # vector's and the operator's structures including their sharding, which differ inside
        # jax.shard_map (the DOE's sharded batches). A singular J gives a non-finite step.
        diff = newton_solve(J, fx)
        solved = jnp.all(jnp.isfinite(diff))
        diff = jnp.where(solved, diff, 0.0)
        # Cap the step length (scaled units: 0.1 m, 0.1 rad, 10 kN): near a singular
        # configuration the Newton step can be huge; the cap keeps iterates physical.
        size = jnp.max(jnp.abs(diff))
        diff = diff * jnp.where(size > self.max_step, self.max_step / size, 1.0)
        alphas = 0.5 ** jnp.arange(self.ladder + 1, dtype=y.dtype)
        cands = y[None, :] - alphas[:, None] * diff[None, :]
        fc = jax.vmap(f_only)(cands)
        merit = jnp.sum(fc**2, axis=1)
        merit = jnp.where(jnp.isfinite(merit), merit, jnp.inf)
        m0 = jnp.sum(fx**2)
        armijo = merit <= (1.0 - 2e-4 * alphas) * m0
        k = jnp.where(jnp.any(armijo), jnp.argmax(armijo), jnp.argmin(merit))
        new_y = cands[k]
        f_new = fc[k]
        finite = jnp.all(jnp.isfinite(new_y)) & jnp.all(jnp.isfinite(f_new))
        result = optx.RESULTS.where(
            solved,
            optx.RESULTS.where(finite, optx.RESULTS.successful, optx.RESULTS.nonfinite),
            optx.RESULTS.promote(lx.RESULTS.singular),
        )
        new_y = jnp.where(finite, new_y, y)
        new_state = _NewtonState(f=f_new, step_size=alphas[k], result=result, steps=state.steps + 1)
        return new_y, new_state, aux

    def terminate(self, fn, y, args, options, state, tags):
        del fn, y, args, options, tags
        failed = state.result != optx.RESULTS.successful
        converged = self.norm(state.f) < self.atol
        return failed | converged, state.result

    def postprocess(self, fn, y, aux, args, options, state, tags, result):
        return y, aux, {}
