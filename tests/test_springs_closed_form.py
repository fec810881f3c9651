"""A wheel carrier held only by linear springs: C against the closed form (SPEC section 7).

The carriers hang in six point-to-point springs each, unloaded at design, so the tangent
stiffness is exactly sum k_i a_i a_i^T with a_i = [n_i; r_i x n_i] (r_i from the wheel centre)
and C is its inverse. The rack is held by the steering system alone.
"""

import jax.numpy as jnp
import numpy as np
import pytest

import jaxsusp
from jaxsusp._model import (
    CHASSIS,
    CoilSpring,
    Inline,
    Model,
    Orientation,
    Steering,
    Wheel,
)

WC = {"L": np.array([0.0, -0.79, 0.3136]), "R": np.array([0.0, 0.79, 0.3136])}


def build(springs):
    """springs: list of (point offset from wheel centre (m), unit direction, rate N/m)."""
    points = {"rack_center": jnp.array([0.15, 0.0, 0.25])}
    bodies, refs, elements = [], [], []
    for side in ("L", "R"):
        bodies.append(f"{side}.carrier")
        refs.append(f"{side}.wheel_center")
        points[f"{side}.wheel_center"] = jnp.asarray(WC[side])
        for n, (r, d, k) in enumerate(springs):
            mir = np.array([1.0, 1.0 if side == "L" else -1.0, 1.0])
            r = np.asarray(r) * mir
            d = np.asarray(d) * mir
            a, b = f"{side}.s{n}a", f"{side}.s{n}b"
            points[a] = jnp.asarray(WC[side] + r)
            points[b] = jnp.asarray(WC[side] + r + 0.2 * d)  # chassis end along the spring
            elements.append(
                CoilSpring(
                    name=f"{side}.s{n}",
                    i=len(bodies) - 1,
                    key_i=a,
                    j=CHASSIS,
                    key_j=b,
                    rate=jnp.asarray(k),
                    preload=jnp.asarray(0.0),
                    curve=None,
                    L_design=jnp.asarray(0.2),
                )
            )
    bodies.append("rack")
    refs.append("rack_center")
    rack = len(bodies) - 1
    joints = (
        Inline(name="rack", i=rack, j=CHASSIS, key="rack_center", axis=(0.0, 1.0, 0.0), hint=0),
        Orientation(name="rack:o", i=rack, j=CHASSIS, kind="fixed"),
    )
    steering = Steering(
        rack=rack,
        pinion_ratio=jnp.asarray(0.05),
        hardy_disc_rate=jnp.asarray(1000.0),
        torsion_bar_rate=jnp.asarray(200.0),
        boost=None,
    )
    wheels = tuple(
        Wheel(
            side=s,
            carrier=i,
            center_key=f"{k}.wheel_center",
            loaded_radius=jnp.asarray(0.3136),
            toe=jnp.asarray(0.0),
            camber=jnp.asarray(0.0),
            tyre_rate=None,
        )
        for i, (s, k) in enumerate((("left", "L"), ("right", "R")))
    )
    return Model(
        points=points,
        body_names=tuple(bodies),
        body_ref=tuple(refs),
        joints=joints,
        elements=tuple(elements),
        steering=steering,
        wheels=wheels,
    )


def stiffness(springs):
    K = np.zeros((6, 6))
    for r, d, k in springs:
        d = np.asarray(d) / np.linalg.norm(d)
        a = np.concatenate([d, np.cross(r, d)])
        K += k * np.outer(a, a)
    return K


def _unit(v):
    v = np.asarray(v, float)
    return v / np.linalg.norm(v)


def random_springs(seed):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(6):
        r = rng.uniform(-0.15, 0.15, 3)
        d = _unit(rng.normal(size=3))
        k = rng.uniform(5e4, 5e5)
        out.append((r, d, k))
    return out


@pytest.mark.parametrize("seed", [0, 1])
def test_compliance_is_inverse_of_spring_stiffness(seed):
    springs = [(r, _unit(d), k) for r, d, k in random_springs(seed)]
    model = build(springs)
    state = jaxsusp.solve(model)
    C = np.asarray(jaxsusp.compliance_matrix(model, state))
    expected = np.linalg.inv(stiffness(springs))
    left = C[:6, :6]
    assert np.max(np.abs(left - expected)) <= 1e-8 * np.max(np.abs(expected))
    # The right corner is the mirror image: its block is the mirrored inverse.
    M = np.diag([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    right = C[6:12, 6:12]
    assert np.max(np.abs(right - M @ expected @ M)) <= 1e-8 * np.max(np.abs(expected))
    # Corners and rack are not coupled.
    assert np.max(np.abs(C[:6, 6:])) <= 1e-12 * np.max(np.abs(expected))
    # The rack moves only along y, through the steering compliance.
    steer = model.steering
    k_rack = float(steer.column_rate) / float(steer.gain()) ** 2
    assert abs(C[13, 13] - 1.0 / k_rack) <= 1e-10 / k_rack
    fixed = [12, 14, 15, 16, 17]
    assert np.max(np.abs(C[fixed, :])) <= 1e-14 * np.max(np.abs(C))


def test_toe_neutral_point_of_lateral_springs():
    # Three lateral springs with sum k z = 0 and sum k x z = 0 (about the wheel centre), so
    # a lateral force through x = sum k x / sum k causes no toe at any height; three more
    # springs in x and z at y = 0 carry the remaining DOFs without touching y, rx, rz.
    k0 = 2e5
    a, b, h = -0.04, 0.11, 0.09
    lateral = [
        ([a, 0.0, h], [0, 1, 0], k0),
        ([a, 0.0, -h], [0, 1, 0], k0),
        ([b, 0.0, 0.0], [0, 1, 0], 2 * k0),
    ]
    others = [
        ([0.0, 0.0, 0.1], [1, 0, 0], k0),
        ([0.0, 0.0, -0.1], [1, 0, 0], k0),
        ([0.05, 0.0, 0.0], [0, 0, 1], k0),
    ]
    springs = [(np.asarray(r), _unit(d), k) for r, d, k in lateral + others]
    model = build(springs)
    state = jaxsusp.solve(model)
    cv = jaxsusp.characteristics(model, state)
    ks = np.array([s[2] for s in lateral])
    xs = np.array([s[0][0] for s in lateral])
    x_bar = float(np.sum(ks * xs) / np.sum(ks))  # from the wheel centre, + rearward
    # n_e is + ahead of the contact patch (which lies below the wheel centre).
    for side in ("left", "right"):
        assert float(cv[side]["n_e_mm"]) == pytest.approx(-x_bar * 1e3, rel=1e-9, abs=1e-9)
