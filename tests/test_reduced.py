"""Reduced coordinates (:mod:`jaxsusp._reduced`): bodies hung on ball joints, hinges and
sliders.

Checked against the full formulation (every body free, every ball joint with its
multipliers, :func:`jaxsusp._equilibrium._residual_solve`), which stays in the code as the
independent second method:

- the unknowns counted per template (the five-link axle: 42 instead of 100), and which
  bodies are hinges (the anti-roll bar halves), sliders (the rack) and prismatic bodies (the
  MacPherson's strut rods);
- along any reduced motion, the joints that the hinges and sliders eliminate hold;
- the reduced Jacobian in closed form (the trimmed model's assembled blocks, mapped, plus
  the forces times the positions' second derivatives) equals ``jax.jacfwd`` of the reduced
  residual at states far from equilibrium, with random multipliers and loads;
- at a loaded solution of the reduced system, the full residual with the recovered
  multipliers of the eliminated ball joints and of the hinges' and sliders' joints (their
  joint forces) is zero.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxsusp
from helpers import load_named
from jaxsusp import _equilibrium as E
from jaxsusp import _reduced as R
from jaxsusp._equilibrium import design_state
from make_core_reference import SHIPPED
from test_assembly import CHRONO, LOADS

# Compiles sweeps of whole axles: not in the fast subset (pytest -m 'not slow').
pytestmark = pytest.mark.slow


def test_unknowns_per_template():
    counts = {}
    for name in SHIPPED:
        model = load_named(name)
        full = 6 * model.n_bodies + E.n_joint_eqs(model) + 3
        counts[name] = (full, E.n_unknowns(model))
        tree = R.tree_of(model)
        # the carriers and the rack are roots: the compliance matrix reads their coordinates
        for b in (model.wheels[0].carrier, model.wheels[1].carrier, model.rack):
            assert tree.parent[b] == R.ROOT
    assert counts == {
        "double_wishbone.toml": (88, 34),
        "macpherson.toml": (92, 30),
        "multilink_front.toml": (100, 42),
    }


def test_hinges_and_sliders():
    for name in SHIPPED:
        model = load_named(name)
        tree = R.tree_of(model)
        arb = [b for b, n in enumerate(model.body_names) if n.endswith(".arb")]
        assert tree.mode[model.rack] == "slider"
        assert [b for b, m in enumerate(tree.mode) if m == "hinge"] == arb
        assert all(tree.mode[w.carrier] == "free" for w in model.wheels)
        # the MacPherson's strut rods slide in the wheel carriers' tubes
        rods = [b for b, n in enumerate(model.body_names) if n.endswith(".strut_rod")]
        assert [b for b, m in enumerate(tree.mode) if m == "prismatic"] == rods
        assert [tree.follows[b] for b in rods] == [
            model.wheels[0].carrier,
            model.wheels[1].carrier,
        ][: len(rods)]
        # what they eliminate: an inline + a fixed orientation joint for the rack and for each
        # rod, a revolute for each bar
        kinds = sorted(type(model.joints[k]).__name__ for k in tree.constrained)
        n = 1 + len(rods)
        assert kinds == ["Inline"] * n + ["Orientation"] * (n + len(arb))


@pytest.mark.parametrize("name", SHIPPED + CHRONO)
def test_eliminated_constraints_hold_along_reduced_motions(name):
    model = load_named(name)
    tree = R.tree_of(model)
    ref = model.design_poses()
    joints = [model.joints[k] for k in tree.constrained]
    assert joints  # every shipped and Chrono axle has a rack in a housing

    @jax.jit
    def residuals(z):
        P = R.poses(model, ref, z)
        return jnp.concatenate([j.residual(model, P) for j in joints]), P

    for k in range(3):
        # every unknown at least 0.1 (m or rad) from the reference
        u = jax.random.uniform(jax.random.PRNGKey(10 + k), (tree.nz,), minval=-1.0, maxval=1.0)
        z = 0.2 * jnp.sign(u) * (0.5 + jnp.abs(u))
        g, P = residuals(z)
        assert float(jnp.max(jnp.abs(g))) < 1e-14
        # and the motion is not trivial: the rack and the struts' rods slid
        for b, _ in tree.axial:
            if tree.mode[b] != "hinge":
                assert float(jnp.linalg.norm(P.p[b] - ref.p[b])) > 1e-2


@pytest.mark.parametrize("name", SHIPPED + CHRONO)
def test_reduced_jacobian_equals_jacfwd(name):
    model = load_named(name)
    st = design_state(model)
    lam = jax.random.normal(jax.random.PRNGKey(1), st.lam.shape) * 1e3
    st = eqx.tree_at(lambda s: (s.lam, s.loads), st, (lam, LOADS))
    y0 = E._initial_reduced(model, st)
    nz = R.tree_of(model).nz

    @eqx.filter_jit
    def both(model, st, y):
        # In the local coordinates at the poses that y reaches (ball joints closed).
        poses = R.poses(model, st.poses, y[:nz])
        args = (model, poses, st.drivers, st.loads)
        yl = jnp.concatenate([jnp.zeros(nz), y[nz:]])
        J = E.reduced_local(model, poses, st.drivers, st.loads, y[nz:])
        return jax.jacfwd(E._residual_reduced)(yl, args), J

    for k in range(2):
        y = y0 + 0.06 * k * jax.random.normal(jax.random.PRNGKey(k), y0.shape)
        Jr, J = both(model, st, y)
        np.testing.assert_allclose(J, Jr, rtol=0, atol=1e-13 * np.abs(Jr).max())


@pytest.mark.parametrize("name", SHIPPED)
def test_recovered_multipliers_balance_the_full_residual(name):
    model = load_named(name)
    loads = jaxsusp.Loads(contact_force=[[2500.0, 3000.0, 0.0], [1800.0, -2000.0, 0.0]])
    st = jaxsusp.solve(model, (25.0, -15.0), 4.0, loads=loads)
    y = E._initial_guess(model, st)  # the full layout, State.lam as the multipliers
    # compiled (op by op, the full residual takes about a minute of dispatch)
    f = eqx.filter_jit(E._residual_solve)(y, (model, st.poses, st.drivers, st.loads))
    assert float(jnp.max(jnp.abs(f))) < 1e-11
    # the ball joints carry kN here: the recovered multipliers are not trivially zero
    _, elim = E._equation_index(model)
    assert float(jnp.max(jnp.abs(st.lam[elim]))) > 1e3
    # and the rack's housing and the bars' bearings carry loads (N, N*m) of their own
    assert float(jnp.max(jnp.abs(st.lam[E._constraint_index(model)]))) > 10.0


def _axial_keys(model):
    """The points that place the hinges, sliders and prismatic bodies: their reference
    points, their joints' axis points, the bodies they slide on, their ball joints."""
    tree = R.tree_of(model)
    keys = set()
    for b, ks in tree.axial:
        keys.add(model.body_ref[b])
        if tree.follows[b] is not None:
            keys.add(model.body_ref[tree.follows[b]])
        for k in ks:
            axis = getattr(model.joints[k], "axis", None)
            if isinstance(axis, tuple) and len(axis) == 2 and isinstance(axis[0], str):
                keys.update(axis)
        for k, c, _ in tree.eliminated:
            if c == b:
                keys.add(model.joints[k].key)
    return sorted(keys)


def test_derivative_along_a_continuation_moves_the_one_unknown_bodies():
    """A solve from a previous solution holds its poses as the reference (the derivative is
    taken with them held), so the one-unknown bodies must be placed from the model's data:
    moving the rack's reference point, a strut's axis or its carrier's reference point then
    moves them as the joints do. The derivative of a second solve from a first one (as in a
    sweep) equals central differences of the same two solves. The MacPherson axle has all
    three kinds (anti-roll bar hinges, the rack's slider, the struts' prismatic rods)."""
    model = load_named("macpherson.toml")
    assert {"hinge", "slider", "prismatic"} <= set(R.tree_of(model).mode)
    keys = _axial_keys(model)
    loads = jaxsusp.Loads(contact_force=[[2000.0, 1500.0, 0.0], [0.0, -1000.0, 0.0]])

    def f(d):
        pts = {k: v + d[k] if k in d else v for k, v in model.points.items()}
        m = eqx.tree_at(lambda m: m.points, model, pts)
        st1 = jaxsusp.solve(m, (10.0, -5.0), 2.0, loads=loads)
        st2 = jaxsusp.solve(m, (30.0, 5.0), 4.0, loads=loads, init=st1)
        return st2.poses.p, st2.poses.R, jaxsusp.compliance_matrix(m, st2) * 1e6

    rng = np.random.default_rng(3)
    t = {k: jnp.asarray(rng.uniform(-1.0, 1.0, 3)) for k in keys}
    zero = {k: jnp.zeros(3) for k in keys}
    # one compiled function for the derivative and the differences (its primal output)
    jf = jax.jit(lambda d, t: jax.jvp(f, (d,), (t,)))
    val, ad = jf(zero, t)
    h = 1e-6
    plus = jf({k: h * v for k, v in t.items()}, t)[0]
    minus = jf({k: -h * v for k, v in t.items()}, t)[0]
    for v, a, p, m in zip(val, ad, plus, minus, strict=True):
        fd = (p - m) / (2 * h)
        # central differences resolve about 1e-6 of each output's own size here (the
        # solves' tolerance over h); a body left behind by the joints is off by O(1)
        np.testing.assert_allclose(a, fd, rtol=0, atol=1e-5 * max(1.0, float(jnp.abs(v).max())))
