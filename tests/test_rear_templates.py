"""The rear templates (rear five-link, twist beam, semi-trailing arm): gradients against
central differences and the twist beam's closed forms.

- The gradients of r_e and of roll steer with respect to a hardpoint and a rate of each new
  template against central differences of the solved equilibrium.
- Twist beam: with a rigid beam, parallel travel turns the axle about the line through its
  two body bushings, in closed form; with a beam free in torsion and
  stiff in bending, roll steer and roll camber are those of each arm turning about the line
  from its bushing through the shear centre (first order); roll steer against a sweep.
"""

import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxsusp
from conftest import CONFIGS, ROOT
from jaxsusp._rotation import log_so3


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
def test_twist_beam_parallel_travel_turns_about_the_bushing_line(tmp_path):
    # Kinematic mode: ball joints at the body bushings. With an (almost) infinitely stiff beam
    # the two arms are one rigid axle on two ball joints: it turns about the line through
    # them, each wheel centre on its circle about that line and the spin axis turning with
    # the axle (toe and camber from rotating the design spin axis about the line by the angle
    # that reaches the height). A real beam bends under the symmetric loads of parallel
    # travel (it does not twist); the closed form is the rigid-beam case.
    text = (CONFIGS / "twist_beam.toml").read_text()
    i, j = text.index("[beam]"), text.index("[spring]")
    beam = "[beam]\nstiffness = [1.0e9, 1.0e9, 1.0e9]\ntorsional = [1.0e12, 1.0e12, 1.0e12]\n\n"
    path = tmp_path / "rigid_beam.toml"
    path.write_text(text[:i] + beam + text[j:])
    model = jaxsusp.load(path, mode="kinematic")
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
        assert np.linalg.norm(w - angle * u) < 1e-8  # a turn about the bushing line only
        c, s = np.cos(angle), np.sin(angle)
        rot = c * np.eye(3) + s * np.cross(np.eye(3), u) + (1 - c) * np.outer(u, u)
        wc = np.asarray(res.states.poses.p[k, arm])
        np.testing.assert_allclose(wc, P + rot @ (wc0 - P), atol=1e-8)
        assert wc[2] - wc0[2] == pytest.approx(dz * 1e-3, abs=1e-10)
        toe, camber = toe_camber_deg(rot @ s0)
        assert float(res.values["left"]["toe_deg"][k]) == pytest.approx(toe, abs=1e-6)
        assert float(res.values["left"]["camber_deg"][k]) == pytest.approx(camber, abs=1e-6)
    assert np.linalg.norm(r0) > 0.4


def _rotation(u, angle):
    c, s = np.cos(angle), np.sin(angle)
    K = np.cross(np.eye(3), u)
    return c * np.eye(3) + s * K + (1 - c) * np.outer(u, u)


def _roll_about_the_shear_centre_line(path):
    """(jaxsusp's roll steer and roll camber at design, the closed form's): the closed form
    turns the wheel centre and the spin axis about the line from the left body bushing
    through the shear centre (both where the solved state has them), per roll of the line
    through the wheel centres (the right wheel falls as the left rises: mirror image)."""
    model = jaxsusp.load(path, mode="kinematic")
    state = jaxsusp.solve(model, (0.0, 0.0))
    cv = jaxsusp.characteristics(model, state)["left"]
    arm = model.body("L.arm")
    R, wc = np.asarray(state.poses.R[arm]), np.asarray(state.poses.p[arm])
    ref = np.asarray(model.points["L.wheel_center"])
    P, S = (
        wc + R @ (np.asarray(model.points[k]) - ref) for k in ("L.arm_pivot", "L.beam_shear_center")
    )
    u = (S - P) / np.linalg.norm(S - P)
    s = R @ np.asarray(model.wheels[0].spin_axis_design())
    h = 1e-6
    Qp, Qm = _rotation(u, h), _rotation(u, -h)
    lift = ((Qp @ (wc - P))[2] - (Qm @ (wc - P))[2]) / (2 * h)  # rise per rad about the line
    roll = 2.0 * lift / (2.0 * abs(wc[1]))
    dang = np.radians(np.array(toe_camber_deg(Qp @ s)) - np.array(toe_camber_deg(Qm @ s))) / (2 * h)
    got = (float(cv["roll_steer_deg_per_deg"]), float(cv["roll_camber_deg_per_deg"]))
    return got, tuple(dang / roll)


@pytest.mark.slow
def test_twist_beam_roll_steer_from_the_shear_centre(tmp_path):
    # A beam free in torsion and (nearly) rigid in bending and shear, on ball joints at the
    # body (kinematic mode): in opposite travel each arm turns about the line from its body
    # bushing through the beam's shear centre (the shear centre stays where it is, the arms
    # twist the beam about y). Roll steer and roll camber are those of that turn, in closed
    # form (to first order: the tangent at design). Moving the shear centre changes them.
    text = (CONFIGS / "twist_beam.toml").read_text()
    i, j = text.index("[beam]"), text.index("[spring]")
    beam = "[beam]\nstiffness = [1.0e7, 1.0e7, 1.0e7]\ntorsional = [1.0e10, 0.0, 1.0e10]\n\n"
    steer = []
    for dz in (0.0, -60.0):
        t = (text[:i] + beam + text[j:]).replace(
            "beam_shear_center = [-350.0, 0.0, 300.0]",
            f"beam_shear_center = [-350.0, 0.0, {300.0 + dz}]",
        )
        p = tmp_path / f"tb{int(-dz)}.toml"
        p.write_text(t)
        got, closed = _roll_about_the_shear_centre_line(p)
        assert got == pytest.approx(closed, rel=1e-4), dz
        steer.append(got[0])
    assert abs(steer[1] - steer[0]) > 1e-3  # the shear centre's height sets roll steer


@pytest.mark.slow
def test_twist_beam_roll_steer_against_a_sweep():
    # The tangent (from C, opposing vertical forces) against the toe along an opposite-travel
    # sweep solved by the simulation, 0.1 mm steps around design (central differences).
    model = jaxsusp.load(CONFIGS / "twist_beam.toml")
    case = jaxsusp.loadcase("o", "opposite_travel", -1.0, 1.0, 21)
    res = jaxsusp.run(model, case)
    mid = 10
    wheels = [w.carrier for w in model.wheels]
    z = np.asarray(res.states.poses.p)[:, wheels, 2]
    y = np.asarray(res.states.poses.p)[mid, wheels, 1]
    roll = ((z[mid + 1, 0] - z[mid + 1, 1]) - (z[mid - 1, 0] - z[mid - 1, 1])) / (y[1] - y[0])
    for key, value in (
        ("roll_steer_deg_per_deg", "toe_deg"),
        ("roll_camber_deg_per_deg", "camber_deg"),
    ):
        v = np.asarray(res.values["left"][value])
        fd = np.radians(v[mid + 1] - v[mid - 1]) / roll
        got = float(np.asarray(res.values["left"][key])[mid])
        assert got == pytest.approx(fd, rel=2e-3), key
        assert float(np.asarray(res.values["right"][key])[mid]) == pytest.approx(got, rel=1e-8)
    assert abs(float(np.asarray(res.values["left"]["roll_steer_deg_per_deg"])[mid])) > 1e-3
