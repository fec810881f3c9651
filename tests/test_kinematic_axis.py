"""Rigid double wishbone: the kinematic steering axis is the line through the ball joints.

In kinematic mode the wheel carrier of a double wishbone can only steer about the line
through its ball joints (at fixed arm angles) and travel with the arms. The compliance
matrix's steering-axis values must then equal the geometric values of that line, at design,
at +-50 mm wheel travel and at +-20 mm rack travel.

The reference holds exactly when nothing is preloaded: a dead vertical load at the wheel
centre adds a load stiffness that couples steer and travel, which tilts the compliance-based
axis slightly away from the ball-joint line (a real effect, not an error). So at each
operating point the spring's preload is set so that it is unloaded there, the stops and the
anti-roll bar are removed, and the steering wheel is held where the rack is free of torque.
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import jaxsusp
from conftest import CONFIGS
from jaxsusp._model import CoilSpring, world_point

# Compiles sweeps of whole axles: not in the fast subset (pytest -m 'not slow').
pytestmark = pytest.mark.slow

CASES = [
    (0.0, 0.0),
    (50.0, 0.0),
    (-50.0, 0.0),
    (0.0, 20.0),
    (0.0, -20.0),
    (50.0, 20.0),
    (-50.0, -20.0),
]


@pytest.fixture(scope="module")
def model():
    m = jaxsusp.load(CONFIGS / "double_wishbone.toml", mode="kinematic")
    springs = tuple(e for e in m.elements if isinstance(e, CoilSpring))
    return eqx.tree_at(lambda mm: mm.elements, m, springs)


def unload_springs(model, state):
    new = []
    for e in model.elements:
        L = e.deflection(model, state.poses)[0]
        new.append(eqx.tree_at(lambda s: s.preload, e, -e.rate * (e.L_design - L)))
    return eqx.tree_at(lambda mm: mm.elements, model, tuple(new))


def geometric(model, state, side):
    """Steering-axis values of the ball-joint line, computed from the joint positions."""
    s = "L" if side == "left" else "R"
    knuckle = model.body(f"{s}.knuckle")
    mirror = np.array([1.0, -1.0, 1.0]) if side == "right" else np.ones(3)
    lbj = np.asarray(world_point(model, state.poses, knuckle, f"{s}.lca_outer")) * mirror
    ubj = np.asarray(world_point(model, state.poses, knuckle, f"{s}.uca_outer")) * mirror
    wc = np.asarray(state.poses.p[knuckle]) * mirror
    R = float(model.wheels[0].loaded_radius)
    e = (ubj - lbj) / np.linalg.norm(ubj - lbj)

    def at_height(z):
        return lbj + e * (z - lbj[2]) / e[2]

    ground = at_height(wc[2] - R)
    centre = at_height(wc[2])
    return {
        "r_k_mm": (ground[1] - wc[1]) * 1e3,
        "n_k_mm": (wc[0] - ground[0]) * 1e3,
        "kingpin_offset_mm": (centre[1] - wc[1]) * 1e3,
        "caster_offset_mm": (wc[0] - centre[0]) * 1e3,
        "kpi_deg": np.degrees(np.arctan2(e[1], e[2])),
        "caster_deg": np.degrees(np.arctan2(e[0], e[2])),
    }


@pytest.mark.parametrize("travel,rack", CASES)
def test_kinematic_axis_is_ball_joint_line(model, travel, rack):
    st = jaxsusp.solve(model, (travel, travel), rack)
    unloaded = unload_springs(model, st)
    st = jaxsusp.solve(unloaded, (travel, travel), rack, init=st)
    assert np.max(np.abs(np.asarray(st.vertical_force))) < 1e-6
    assert abs(float(st.drivers.steer) - rack) < 1e-12
    cv = jaxsusp.characteristics(unloaded, st)
    for side in ("left", "right"):
        ref = geometric(unloaded, st, side)
        for key, val in ref.items():
            tol = 1e-6  # mm or deg
            assert abs(float(cv[side][key]) - val) < tol, (side, key, float(cv[side][key]), val)


def test_preload_moves_axis_only_slightly(model):
    # With the spring carrying the corner load the axis departs from the ball-joint line by
    # the load-stiffness coupling: small, but measurable (guards against a vacuous test).
    st = jaxsusp.solve(model, (50.0, 50.0), 0.0)
    assert float(st.vertical_force[0]) > 1000.0
    cv = jaxsusp.characteristics(model, st)
    ref = geometric(model, st, "left")
    d = abs(float(cv["left"]["r_k_mm"]) - ref["r_k_mm"])
    assert 1e-6 < d < 2.0
    assert jnp.isfinite(d)
