"""A load-case sweep is vmap-able over designs and differentiable end to end.

A vmapped sweep over two designs against the two sweeps run one by one, and against the same
batch split over two CPU devices (``jaxsusp.batched``); a sweep solved in pieces against one
piece. (Gradients through a whole sweep: ``test_gradients.py``.)
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxsusp
from conftest import CONFIGS

# Compiles sweeps of whole axles: not in the fast subset (pytest -m 'not slow').
pytestmark = pytest.mark.slow

CASE = jaxsusp.loadcase("braking", "braking", 0.0, 4000.0, 3)


@pytest.fixture(scope="module")
def model():
    return jaxsusp.load(CONFIGS / "double_wishbone.toml")


def with_design(model, theta):
    """theta = (lower ball joint z in m, scale of the front lower bushing's radial rate)."""
    pts = dict(model.points)
    pts["L.lca_outer"] = pts["L.lca_outer"].at[2].set(theta[0])
    m = eqx.tree_at(lambda m: m.points, model, pts)
    e = m.element("L.lca_front")
    return eqx.tree_at(lambda m: m.element("L.lca_front").k, m, e.k * theta[1])


def test_vmap_over_designs_equals_one_by_one(model):
    thetas = jnp.array(
        [
            [float(model.points["L.lca_outer"][2]), 1.0],
            [float(model.points["L.lca_outer"][2]) + 0.005, 0.7],
        ]
    )
    batched = jax.vmap(lambda th: jaxsusp.run(with_design(model, th), CASE, throw=False))(thetas)
    assert bool(jnp.all(batched.converged))
    for k in range(2):
        one = jaxsusp.run(with_design(model, thetas[k]), CASE)
        for key in ("r_k_mm", "r_e_mm", "toe_deg", "wheel_rate_N_per_mm"):
            np.testing.assert_allclose(
                np.asarray(batched.values["left"][key][k]),
                np.asarray(one.values["left"][key]),
                rtol=1e-9,
                atol=1e-9,
            )
    # The two designs differ, so the comparison is not vacuous.
    assert (
        abs(float(batched.values["left"]["r_k_mm"][0, 0] - batched.values["left"]["r_k_mm"][1, 0]))
        > 0.1
    )
    # The same batch (and a third design, so that it is padded) split over two CPU devices,
    # one design per chunk: the solver's LAPACK LU and plain-JAX solves do not hang there,
    # and every design gets its own result.
    split = jaxsusp.batched(
        lambda th: jaxsusp.run(with_design(model, th), CASE, throw=False),
        chunk=1,
        devices=jax.devices()[:2],
    )
    assert len(jax.devices()) >= 2 and split.padded_size(3) == 4
    out = split(jnp.concatenate([thetas, thetas[:1] + jnp.array([[0.002, 0.0]])]))
    assert out.values["left"]["r_k_mm"].shape[0] == 3 and bool(jnp.all(out.converged))
    for key in ("r_k_mm", "r_e_mm", "toe_deg", "wheel_rate_N_per_mm"):
        np.testing.assert_allclose(
            np.asarray(out.values["left"][key][:2]),
            np.asarray(batched.values["left"][key]),
            rtol=1e-12,
            atol=1e-12,
        )
    r_k = out.values["left"]["r_k_mm"]
    assert abs(float(r_k[2, 0] - r_k[0, 0])) > 1e-3


def test_chunked_sweep_equals_one_piece(model):
    # The CLI solves long cases in fixed-size pieces (one compilation for every case); each
    # piece is reached from design again, and the elastic equilibrium does not depend on the
    # path, so the pieces agree with one continuous sweep.
    case = jaxsusp.loadcase("bump", "parallel_travel", -50.0, 50.0, 21)
    whole = jaxsusp.run(model, case)
    seen = []
    pieces = jaxsusp.run(model, case, chunk=3, progress=lambda k, n: seen.append((k, n)))
    assert seen[-1] == (21, 21) and len(seen) == 7
    for group in ("left", "right", "axle"):
        for key, v in whole.values[group].items():
            np.testing.assert_allclose(
                np.asarray(pieces.values[group][key]), np.asarray(v), rtol=1e-8, atol=1e-8
            )
    np.testing.assert_allclose(np.asarray(pieces.C), np.asarray(whole.C), rtol=1e-8, atol=1e-14)


def test_multipliers_off_leaves_out_only_the_eliminated_joint_forces(model):
    """``continuation(..., multipliers=False)`` (what the optimiser, the DOE and the
    sensitivities run) gives the same values, C and poses; only the multipliers of the
    joints the reduced coordinates eliminate are left at zero."""
    from jaxsusp._continuation import continuation
    from jaxsusp._equilibrium import _equation_index

    d, lo, base = CASE.arrays()
    full = continuation(model, d, lo, base)
    part = continuation(model, d, lo, base, multipliers=False)
    assert bool(jnp.all(full.converged)) and bool(jnp.all(part.converged))
    for a, b in zip(
        jax.tree_util.tree_leaves((full.values, full.C, full.states.poses)),
        jax.tree_util.tree_leaves((part.values, part.C, part.states.poses)),
    ):
        np.testing.assert_allclose(np.asarray(b), np.asarray(a), rtol=1e-12, atol=1e-12)
    kept, elim = _equation_index(model)
    lam_f, lam_p = np.asarray(full.states.lam), np.asarray(part.states.lam)
    np.testing.assert_allclose(lam_p[:, kept], lam_f[:, kept], rtol=1e-12, atol=1e-9)
    assert np.all(lam_p[:, np.asarray(elim).ravel()] == 0.0)
    assert np.abs(lam_f[:, np.asarray(elim).ravel()]).max() > 100.0  # braking: kN in the balls
