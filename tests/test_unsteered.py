"""Unsteered axles (toe links to the body, no rack) and the rear templates.

- A rigid (kinematic) double wishbone with toe links equals the steered one with its rack
  held: the same states, C equal to the steered C's Schur complement on the rack travel
  (C - c_:,14 c_14,: / c_14,14), and every output they share, to 1e-12.
- The values that need a rack are absent, never numbers; what steers is refused.
- The gradients of r_e and of roll steer with respect to a hardpoint and a rate of each new
  template against central differences of the solved equilibrium.
- Twist beam: parallel travel turns the axle about the line through its two body bushings
  (the beam does not deform, by symmetry), in closed form.
"""

import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxsusp
from conftest import CONFIGS, ROOT
from jaxsusp._outputs import STEERED_ONLY
from jaxsusp._rotation import log_so3

DW = (CONFIGS / "double_wishbone.toml").read_text()


def unsteered_double_wishbone(tmp_path, text=DW):
    """The shipped double wishbone with its tie rods as toe links to the body."""
    s = text.replace("tierod_inner", "toe_link_inner").replace("tierod_outer", "toe_link_outer")
    i, j = s.index("[steering]"), s.index("[arb]")
    link = (
        "[bushings.toe_link]\nstiffness = [2000.0, 2000.0, 3000.0]\n"
        "torsional = [3000.0, 3000.0, 3000.0]\n\n"
    )
    p = tmp_path / "dw_unsteered.toml"
    p.write_text(s[:i] + link + s[j:])
    return p


def held(C):
    """C with the rack held: the Schur complement of its travel (DOF 14)."""
    C = np.asarray(C)
    return C - np.outer(C[:, 13], C[13, :]) / C[13, 13]


@pytest.mark.slow
def test_rigid_unsteered_equals_steered_with_rack_held(tmp_path):
    us = jaxsusp.load(unsteered_double_wishbone(tmp_path), mode="kinematic")
    st = jaxsusp.load(CONFIGS / "double_wishbone.toml", mode="kinematic")
    assert not us.steered and st.steered
    brake = jaxsusp.Loads(contact_force=np.array([[2000.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))
    for wt, loads in (((20.0, -10.0), None), ((0.0, 0.0), brake)):
        kw = {} if loads is None else {"loads": loads}
        a = jaxsusp.solve(us, wt, **kw)
        b = jaxsusp.solve(st, wt, rack_travel=0.0, **kw)
        assert bool(a.converged) and bool(b.converged)
        for side in ("L", "R"):
            ia, ib = us.body(f"{side}.knuckle"), st.body(f"{side}.knuckle")
            assert np.max(np.abs(np.asarray(a.poses.p[ia] - b.poses.p[ib]))) < 1e-12
            dR = log_so3(a.poses.R[ia] @ b.poses.R[ib].T)
            assert float(jnp.max(jnp.abs(dR))) < 1e-12
        Ca = np.asarray(jaxsusp.compliance_matrix(us, a, spring_locks=True))
        Cb = held(jaxsusp.compliance_matrix(st, b, spring_locks=True))
        assert np.max(np.abs(Ca[12:18])) == 0.0 and np.max(np.abs(Ca[:, 12:18])) == 0.0
        assert np.max(np.abs(Ca - Cb)) <= 1e-12 * np.max(np.abs(Cb))
        cva = jaxsusp.characteristics(us, a, jnp.asarray(Ca))
        cvb = jaxsusp.characteristics(st, b, jnp.asarray(Cb))
        shared = 0
        for g in ("left", "right", "axle"):
            assert set(cva[g]) == {k for k in cvb[g] if k not in STEERED_ONLY}, g
            for k, v in cva[g].items():
                x, y = float(v), float(cvb[g][k])
                if np.isnan(y):  # not this axle's value (no bar link, front-axle anti-squat)
                    assert np.isnan(x), (g, k)
                    continue
                assert abs(x - y) <= 1e-12 * max(abs(y), 1.0), (g, k, x, y)
                shared += 1
        assert shared > 60
        assert cva["rack"] == {}


def test_unsteered_results_have_no_steering_values(tmp_path):
    model = jaxsusp.load(unsteered_double_wishbone(tmp_path))
    assert not model.steered
    cases = jaxsusp.load_loadcases(unsteered_double_wishbone(tmp_path))
    assert "steering" not in [c.type for c in cases] and len(cases) == 12
    with pytest.raises(jaxsusp.InputError, match="steering sweep needs a rack"):
        jaxsusp.run(model, jaxsusp.loadcase("s", "steering", -10.0, 10.0, 3))
    with pytest.raises(jaxsusp.InputError, match="no rack to steer"):
        jaxsusp.run(model, jaxsusp.loadcase("b", "braking", 0.0, 10.0, 3, steer=5.0))


def test_steering_table_with_toe_links_is_refused(tmp_path):
    p = unsteered_double_wishbone(tmp_path)
    s = p.read_text()
    p.write_text(
        s + "\n[steering]\npinion_ratio = 50.0\nhardy_disc_rate = 1.0\ntorsion_bar_rate = 1.0\n"
    )
    with pytest.raises(jaxsusp.ConfigError, match="no steering system"):
        jaxsusp.load(p)
    p.write_text(DW[: DW.index("[steering]")] + DW[DW.index("[arb]") :])
    with pytest.raises(jaxsusp.ConfigError, match="steering: missing"):
        jaxsusp.load(p)
    both = DW.replace("[hardpoints]\n", "[hardpoints]\ntoe_link_inner = [0.0, -400.0, 200.0]\n")
    p.write_text(both)
    with pytest.raises(jaxsusp.ConfigError, match="not both"):
        jaxsusp.load(p)
    p = unsteered_double_wishbone(tmp_path)
    text = (
        p.read_text()
        + '\n[[loadcase]]\nname = "s"\ntype = "steering"\nrange = [-5.0, 5.0]\nsteps = 3\n'
    )
    p.write_text(text)
    with pytest.raises(jaxsusp.ConfigError, match="loadcase.*steering sweep needs a rack"):
        jaxsusp.load(p)


def test_targets_on_steering_values_are_refused(tmp_path):
    text = (CONFIGS / "rear_multilink.toml").read_text()
    i = text.find("[optimize]")
    base = text if i < 0 else text[:i]
    p = tmp_path / "rear.toml"
    p.write_text(
        base
        + '\n[optimize]\niterations = 1\n[[optimize.variable]]\nrate = "spring.rate"\n'
        + 'range = [0.5, 2.0]\n[[optimize.target]]\nvalue = "r_k_mm"\n'
        + 'loadcase = "parallel_travel"\nwindow = [0.0, 1.0]\n'
    )
    from jaxsusp._objective import load_problem

    with pytest.raises(jaxsusp.ConfigError, match="not defined for an unsteered axle"):
        load_problem(p)


def _left(model, state):
    return jaxsusp.characteristics(model, state)["left"]


GRADIENT_CASES = [
    # (config, hardpoint moved (left only, z), rate: (element name, field, index))
    ("rear_multilink.toml", "toe_link_inner", ("L.toe_link", "k", 2)),
    ("twist_beam.toml", "beam_shear_center", ("beam", "kt", 1)),
    ("generic_suspension_SemiTrailingArm.json", "arm_inner", ("L.spring", "rate", None)),
]


@pytest.mark.slow
@pytest.mark.parametrize("config,point,rate", GRADIENT_CASES, ids=lambda c: str(c)[:12])
def test_gradients_of_r_e_and_roll_steer(config, point, rate):
    if config.endswith(".json"):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            model = jaxsusp.load(ROOT / "data" / "chrono" / config)
    else:
        model = jaxsusp.load(CONFIGS / config)
    import equinox as eqx

    from jaxsusp._parameters import replace_element

    name, field, idx = rate
    e0 = model.element(name)
    v0 = getattr(e0, field)

    def moved(dz, s):
        pts = dict(model.points)
        key = f"L.{point}"
        pts[key] = pts[key].at[2].add(dz)
        m = eqx.tree_at(lambda m: m.points, model, pts)
        v = v0 * s if idx is None else v0.at[idx].multiply(s)
        return replace_element(m, name, **{field: v})

    def values(dz, s):
        m = moved(dz, s)
        cv = _left(m, jaxsusp.solve(m, (5.0, 5.0)))
        return jnp.stack([cv["r_e_mm"], cv["roll_steer_deg_per_deg"]])

    jac = jax.jacfwd(values, argnums=(0, 1))(0.0, 1.0)
    h, hs = 1e-4, 1e-4  # m, relative
    fd_z = (values(h, 1.0) - values(-h, 1.0)) / (2 * h)
    fd_s = (values(0.0, 1.0 + hs) - values(0.0, 1.0 - hs)) / (2 * hs)
    for got, fd in ((jac[0], fd_z), (jac[1], fd_s)):
        got, fd = np.asarray(got), np.asarray(fd)
        assert np.all(np.isfinite(got))
        np.testing.assert_allclose(got, fd, rtol=2e-4, atol=1e-6 * np.max(np.abs(fd)) + 1e-9)
    assert np.max(np.abs(np.asarray(jac[0]))) > 0 and np.max(np.abs(np.asarray(jac[1]))) > 0


def toe_camber_deg(s):
    """Toe (+ toe-in) and camber (+ top outward) of a left wheel from its outboard spin axis
    (Adams frame: x rearward, y right): toe-in turns the axis from -y toward -x, camber with
    the top outward tilts it down."""
    return np.degrees(np.arctan2(-s[0], -s[1])), -np.degrees(np.arcsin(s[2]))


@pytest.mark.slow
def test_twist_beam_parallel_travel_turns_about_the_bushing_line():
    # Kinematic mode: ball joints at the body bushings. In parallel travel the two arms turn
    # alike (mirror images), so the beam between them does not deform and the axle is a rigid
    # body turning about the line through the bushings: each wheel centre stays on its circle
    # about that line and the spin axis turns with the axle (toe and camber from rotating
    # the design spin axis about the line by the angle that reaches the height).
    model = jaxsusp.load(CONFIGS / "twist_beam.toml", mode="kinematic")
    P = np.asarray(model.points["L.arm_pivot"])
    Q = np.asarray(model.points["R.arm_pivot"])
    u = (Q - P) / np.linalg.norm(Q - P)
    wc0 = np.asarray(model.points["L.wheel_center"])
    r0 = wc0 - P - ((wc0 - P) @ u) * u
    case = jaxsusp.loadcase("p", "parallel_travel", -40.0, 40.0, 9)  # clear of the stops
    res = jaxsusp.run(model, case)
    s0 = np.asarray(model.wheels[0].spin_axis_design())
    # The reference formulas give the config's static alignment at design.
    assert toe_camber_deg(s0) == pytest.approx((0.2, -1.3), abs=1e-12)
    arm = model.body("L.arm")
    for k, dz in enumerate(case.values):
        # The angle about u that lifts the wheel centre by dz (u is along y here: a turn in
        # the x-z plane about the bushing line).
        R = np.asarray(res.states.poses.R[k, arm])
        w = np.asarray(log_so3(jnp.asarray(R)))
        angle = float(w @ u)
        assert np.linalg.norm(w - angle * u) < 1e-10  # a turn about the bushing line only
        c, s = np.cos(angle), np.sin(angle)
        rot = c * np.eye(3) + s * np.cross(np.eye(3), u) + (1 - c) * np.outer(u, u)
        wc = np.asarray(res.states.poses.p[k, arm])
        np.testing.assert_allclose(wc, P + rot @ (wc0 - P), atol=1e-10)
        assert wc[2] - wc0[2] == pytest.approx(dz * 1e-3, abs=1e-10)
        toe, camber = toe_camber_deg(rot @ s0)
        assert float(res.values["left"]["toe_deg"][k]) == pytest.approx(toe, abs=1e-9)
        assert float(res.values["left"]["camber_deg"][k]) == pytest.approx(camber, abs=1e-9)
    assert np.linalg.norm(r0) > 0.4
