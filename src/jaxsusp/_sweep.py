"""Sweeps of operating points solved by continuation (``lax.scan``, warm starts).

Each step starts from the last converged state, so a sweep costs a few Newton steps per
operating point. A failed step does not poison the rest: the carry keeps the last converged
state and the step's ``result`` says what happened.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import optimistix as optx

from ._characteristics import characteristics
from ._compliance import compliance_matrix
from ._equilibrium import Drivers, EquilibriumError, Loads, _solve, diagnose, failure_message
from ._model import Model

RAMP_STEPS = 5  # continuation steps from design to the first point of a sweep


class SweepResult(eqx.Module):
    """Per-step results of a sweep (leading axis: step).

    - `values`: ``characteristics`` output, each leaf shaped ``(n,)``.
    - `C`: ``(n, 18, 18)`` compliance matrices (SI).
    - `states`: the :class:`State` of every step (batched).
    """

    values: dict
    C: jax.Array
    states: object

    @property
    def converged(self):
        return self.states.result == optx.RESULTS.successful


@eqx.filter_jit
def _sweep(model: Model, drivers: Drivers, loads: Loads, max_steps: int):
    # Walk from design to the first operating point in a few continuation steps: drivers and
    # loads go linearly from their design values (a vertical force from the design jack force).
    d1, l1 = jax.tree_util.tree_map(lambda x: x[0], (drivers, loads))
    s0 = _solve(model, Drivers(), Loads(), None, max_steps)

    def ramp(prev, frac):
        d = eqx.tree_at(
            lambda d: (d.wheel_travel, d.steer, d.wheel_force),
            d1,
            (
                frac * d1.wheel_travel,
                frac * d1.steer,
                s0.vertical_force + frac * (d1.wheel_force - s0.vertical_force),
            ),
        )
        lo = jax.tree_util.tree_map(lambda x: frac * x, l1)
        return _solve(model, d, lo, prev, max_steps), None

    s0, _ = jax.lax.scan(ramp, s0, jnp.linspace(0.2, 1.0, RAMP_STEPS))

    def step(prev, xs):
        d, lo = xs
        st = _solve(model, d, lo, prev, max_steps)
        C = compliance_matrix(model, st)
        cv = characteristics(model, st, C)
        ok = st.result == optx.RESULTS.successful
        carry = jax.tree_util.tree_map(
            lambda a, b: jnp.where(ok, a, b) if eqx.is_array(a) else a, st, prev
        )
        return carry, (st, C, cv)

    _, (states, C, cv) = jax.lax.scan(step, s0, (drivers, loads))
    return SweepResult(values=cv, C=C, states=states)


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
    """Solve a sequence of operating points by continuation.

    **Arguments:**

    - `wheel_travel`: ``(n, 2)`` left/right wheel travel per step (mm), or ``(n,)`` for
      parallel travel.
    - `rack_travel`: ``(n,)`` rack travel per step (mm); default 0.
    - `loads`: a :class:`Loads` whose leaves have a leading step axis, or ``None``.
    - `throw`: raise :class:`EquilibriumError` naming the first failed step.

    **Returns:** a :class:`SweepResult`.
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
    res = _sweep(model, drivers, loads, max_steps)
    if throw and not isinstance(res.C, jax.core.Tracer):
        ok = jnp.asarray(res.converged)
        if not bool(jnp.all(ok)):
            k = int(jnp.argmin(ok))
            st = jax.tree_util.tree_map(lambda x: x[k] if eqx.is_array(x) else x, res.states)
            raise EquilibriumError(
                f"{name}, step {k + 1} of {n}: " + failure_message(st) + "; " + diagnose(model, st)
            )
    return res
