"""The assembled Jacobian (per-element blocks, closed form where a kind has one) against
``jax.jacfwd`` of the whole residual.

The solver's Newton steps and the compliance matrix use the Jacobian in the local
coordinates at the current poses, assembled from closed-form blocks (ball joints, distance
links, inline and orientation joints, springs and stops, bushings, anti-roll bars) and the
forward-mode blocks of the other pieces (the rack, the wheels). The
assembled residual and Jacobian are checked here at states far from equilibrium,
with random multipliers and loads, bodies turned by up to several degrees and moved by
centimetres (bump and rebound stops engaged on some), so that every geometric-stiffness term
is non-zero; on every shipped config and the Chrono files jaxsusp reads (curves, tyres,
bushing axles, the MacPherson's strut).
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxsusp
from helpers import load_named
from jaxsusp import _assembly as A
from jaxsusp import _equilibrium as E
from jaxsusp._equilibrium import design_state
from make_core_reference import SHIPPED

# Compiles sweeps of whole axles: not in the fast subset (pytest -m 'not slow').
pytestmark = pytest.mark.slow

# The Chrono files whose kinds the shipped configs lack: tabulated curves, a bushing axle, a
# MacPherson strut with its own topology (the other files share these structures).
CHRONO = [
    "generic_suspension_DoubleWishboneCurve.json",
    "hmmwv_suspension_HMMWV_DoubleWishboneFront_bushings.json",
    "generic_suspension_MacPhersonStrut.json",
]

LOADS = jaxsusp.Loads(
    contact_force=[[2000.0, 1500.0, -300.0], [-800.0, -1000.0, 200.0]],
    center_moment=[[1e4, 2e4, 3e4], [0.0, -4e3, 5e3]],
    rack_force=300.0,
)


_model = load_named


def _states(model):
    """(poses, y) pairs: random pose increments, multipliers and driver unknowns."""
    st = design_state(model)
    nq = 6 * model.n_bodies
    out = []
    for k, scale in enumerate((0.0, 0.06)):
        key = jax.random.PRNGKey(k)
        lam = jax.random.normal(jax.random.fold_in(key, 1), st.lam.shape) * 1e3
        st_k = eqx.tree_at(lambda s: (s.lam, s.loads), st, (lam, LOADS))
        y0 = E._initial_guess(model, st_k)
        y = y0 + scale * jax.random.normal(key, y0.shape)
        out.append((st_k, y, nq))
    return out


@pytest.mark.parametrize("name", SHIPPED + CHRONO)
def test_closed_form_blocks_equal_jacfwd(name):
    model = _model(name)

    @eqx.filter_jit
    def both(model, st, y):
        # In the local coordinates at the poses that y reaches.
        nq = 6 * model.n_bodies
        args = (model, E.compose(st.poses, y[:nq]), st.drivers, st.loads)
        yl = jnp.concatenate([jnp.zeros(nq), y[nq:]])
        f, J = A.assembled(*args, closed_form=True)(yl)
        return E._residual_solve(yl, args), jax.jacfwd(E._residual_solve)(yl, args), f, J

    for st, y, _ in _states(model):
        fr, Jr, f, J = both(model, st, y)
        np.testing.assert_allclose(f, fr, rtol=0, atol=1e-14 * np.abs(fr).max())
        np.testing.assert_allclose(J, Jr, rtol=0, atol=1e-13 * np.abs(Jr).max())


def test_newton_factors_apply_the_solve_jacobian():
    """The Newton steps factorise the local Jacobian ``J_local`` at the iterate and apply
    ``(T^T J_local T)^-1`` (``T = J_l(theta)`` of every body, ``DampedNewton(local=True)``):
    the solve's Jacobian up to terms proportional to the residual's forces. Checked: that
    identity at rotation increments of a few degrees, and equality with the exact inverse
    of the solve's Jacobian where the increments are zero. In the solver's layout (reduced
    coordinates, the bodies' rotations first, :mod:`jaxsusp._reduced`)."""
    from jaxsusp._reduced import tree_of
    from jaxsusp._rotation import left_jacobian
    from jaxsusp._solver import DampedNewton, local_solve

    model = _model("multilink_front.toml")
    (st, _, _), *_ = _states(model)
    y0 = E._initial_reduced(model, st)
    nb, nz = model.n_bodies, tree_of(model).nz
    args = (model, st.poses, st.drivers, st.loads)
    newton = DampedNewton(
        n_bodies=nb, rotations_first=True, n_motion=nz, jacobian=E._newton_jacobian, local=True
    )
    f = lambda z, a: (E._residual_reduced(z, a), None)  # noqa: E731
    r = jax.random.normal(jax.random.PRNGKey(3), y0.shape)
    # Zero increments: the exact Jacobian.
    factors = jax.jit(lambda y: newton._factors(f, y, args))
    x = local_solve(factors(y0), r)
    J = jax.jit(jax.jacfwd(lambda z: f(z, args)[0]))(y0)
    np.testing.assert_allclose(x, jnp.linalg.solve(J, r), rtol=1e-10, atol=0)
    # Turned bodies: T^T J_local T.
    y = y0.at[:nz].add(0.05 * jax.random.normal(jax.random.PRNGKey(4), (nz,)))
    JL = jax.jit(E.solve_jacobian(*args))(y)
    T = jax.vmap(left_jacobian)(y[: 3 * nb].reshape(nb, 3))
    M = jnp.eye(y.shape[0])
    for b in range(nb):
        M = M.at[3 * b : 3 * b + 3, 3 * b : 3 * b + 3].set(T[b])
    x = local_solve(factors(y), r)
    np.testing.assert_allclose(x, jnp.linalg.solve(M.T @ JL @ M, r), rtol=1e-10, atol=0)
