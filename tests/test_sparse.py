"""The coloured sparse Jacobian equals ``jax.jacfwd``, and its pattern covers every non-zero.

The pattern is built from the topology; these tests probe the numerical Jacobian at states
where the elements that are often inactive (bump and rebound stops, curves) are engaged, so a
coupling the topology missed would show up as a non-zero outside the pattern.
"""

from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxsusp
from jaxsusp import _equilibrium as E
from jaxsusp._compliance import tangent
from jaxsusp._equilibrium import design_state
from jaxsusp._sparse import colouring, residual_pattern, sparse_jacobian

# Compiles sweeps of whole axles: not in the fast subset (pytest -m 'not slow').
pytestmark = pytest.mark.slow

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
TEMPLATES = ["double_wishbone", "macpherson", "multilink_front"]


@pytest.mark.parametrize("name", TEMPLATES)
def test_pattern_covers_jacobian_and_sparse_equals_dense(name):
    model = jaxsusp.load(CONFIGS / f"{name}.toml")
    P = residual_pattern(model)
    colour = colouring(P)
    # No two columns of one colour share a row.
    for c in range(colour.max() + 1):
        cols = P[:, colour == c]
        assert np.all(cols.sum(axis=1) <= 1)
    assert colour.max() + 1 < P.shape[1] / 2  # the point of it
    # Random points far from equilibrium (bump and rebound stops in contact on some
    # bodies), so every geometric-stiffness term is non-zero.
    # No equilibrium is needed: any state will do, with random multipliers.
    st = design_state(model)
    lam = jax.random.normal(jax.random.PRNGKey(7), st.lam.shape) * 1e3
    st = eqx.tree_at(lambda s: (s.lam, s.loads), st, (lam, jaxsusp.Loads(contact_force=F)))
    args = (model, st.poses, st.drivers, st.loads)

    def f(y):
        return E._residual_solve(y, args)

    y0 = E._initial_guess(model, st)
    dense, sparse = jax.jit(jax.jacfwd(f)), jax.jit(sparse_jacobian(f, P))
    for k, scale in enumerate((0.03, 0.06)):
        y = y0 + scale * jax.random.normal(jax.random.PRNGKey(k), y0.shape)
        J = np.asarray(dense(y))
        outside = (np.abs(J) > 0) & ~P
        assert not outside.any(), f"non-zeros outside the pattern at {np.argwhere(outside)[:5]}"
        Js = np.asarray(sparse(y))
        np.testing.assert_allclose(Js, J, rtol=1e-12, atol=1e-14 * np.abs(J).max())
    # The released residual's Jacobian (the compliance matrix's), in the solver's reduced
    # coordinates (:mod:`jaxsusp._reduced`).
    kept, _ = E._equation_index(model)
    nz = E.reduced.tree_of(model).nz
    yr = jnp.concatenate([jnp.zeros(nz), st.lam[kept] / E.K0])
    A = np.asarray(jax.jit(jax.jacfwd(lambda y: E.residual_released_reduced(model, st, y)))(yr))
    np.testing.assert_allclose(
        np.asarray(eqx.filter_jit(tangent)(model, st)),
        A,
        rtol=1e-12,
        atol=1e-14 * np.abs(A).max(),
    )


F = [[2000.0, 1500.0, 0.0], [0.0, -1000.0, 0.0]]
