"""K&C outputs (bump steer, wheel rate, anti-dive, roll centre, compliance steer, ...) read from
the compliance matrix, against finite differences along sweeps solved by the simulation itself.

Each sweep has 21 steps 0.1 mm (or 10 N, 0.1 N*m) apart around design; the reference is the
central difference of the simulated states at the middle step.
"""

import numpy as np
import pytest

import jaxsusp
from conftest import CONFIGS
from helpers import wheel_displacement
from jaxsusp._kc import vehicle
from jaxsusp._units import RAD2DEG

# Compiles sweeps of whole axles: not in the fast subset (pytest -m 'not slow').
pytestmark = pytest.mark.slow

N, MID = 21, 10


@pytest.fixture(scope="module")
def model():
    return jaxsusp.load(CONFIGS / "double_wishbone.toml")


def _state(res, k):
    import jax

    return jax.tree_util.tree_map(lambda x: x[k] if hasattr(x, "shape") else x, res.states)


def _fd(values, group, key, h):
    v = np.asarray(values[group][key])
    return (v[MID + 1] - v[MID - 1]) / (2 * h)


@pytest.fixture(scope="module")
def parallel(model):
    case = jaxsusp.loadcase("p", "parallel_travel", -1.0, 1.0, N)
    return jaxsusp.run(model, case)


def test_travel_tangents(model, parallel):
    res, v = parallel, parallel.values
    h = 0.1  # mm
    left = {k: float(np.asarray(x)[MID]) for k, x in v["left"].items()}
    assert left["bump_steer_deg_per_mm"] == pytest.approx(_fd(v, "left", "toe_deg", h), rel=2e-3)
    assert left["bump_camber_deg_per_mm"] == pytest.approx(
        _fd(v, "left", "camber_deg", h), rel=2e-3
    )
    assert left["wheel_rate_N_per_mm"] == pytest.approx(
        _fd(v, "left", "vertical_force_N", h), rel=1e-4
    )
    assert left["ride_rate_N_per_mm"] == left["wheel_rate_N_per_mm"]  # rigid tyre
    # Anti-lift from the wheel-centre path, anti-dive from the path of the point of the
    # carrier at the contact patch (side view).
    veh = {k: float(v) for k, v in vehicle(model).items()}
    k = veh["wheelbase"] / veh["cg_height"] * 100
    dx = _fd(v, "left", "wheel_center_x_mm", h)
    assert left["anti_lift_pct"] == pytest.approx(-dx * k * veh["drive_front"], rel=2e-3)
    body = model.wheels[0].carrier
    R = left["loaded_radius_mm"] * 1e-3
    cp_vel = []
    for b in (model.wheels[0].carrier, model.wheels[1].carrier):
        a, c = _state(res, MID - 1), _state(res, MID + 1)
        d = np.asarray(wheel_displacement(a, c, b)) / 0.2e-3  # per m of travel
        cp_vel.append(d[:3] + np.cross(d[3:], [0.0, 0.0, -R]))
    vl = cp_vel[0]
    assert body == model.wheels[0].carrier
    assert left["anti_dive_pct"] == pytest.approx(-vl[0] / vl[2] * k * veh["brake_front"], rel=2e-3)
    assert np.isnan(left["anti_squat_pct"])  # a front axle's
    # The same axle as a rear one (static: only the formulas change, not the solve): anti-lift
    # under braking from the contact patch's path, anti-squat from the wheel centre's, each
    # with the rear axle's share and the opposite sign (x is rearward); no anti-dive.
    import equinox as eqx

    from jaxsusp._model import Vehicle

    rear = eqx.tree_at(
        lambda m: m.vehicle,
        model,
        Vehicle(veh["wheelbase"], veh["cg_height"], 0.65, 0.4, axle="rear"),
    )
    back = jaxsusp.characteristics(rear, _state(res, MID))["left"]
    assert np.isnan(float(back["anti_dive_pct"]))
    assert float(back["anti_lift_pct"]) == pytest.approx(vl[0] / vl[2] * k * 0.35, rel=2e-3)
    assert float(back["anti_squat_pct"]) == pytest.approx(dx * k * 0.6, rel=2e-3)
    for key in (set(back) & set(left)) - {"anti_dive_pct", "anti_lift_pct", "anti_squat_pct"}:
        assert float(back[key]) == pytest.approx(left[key], rel=1e-9, abs=1e-9, nan_ok=True), key
    # Track change of the tyre contact point (wheel plane) moves with that point's velocity.
    assert _fd(v, "left", "track_change_mm", h) == pytest.approx(-vl[1], rel=2e-2)
    # Roll centre: the front-view lines through each contact patch, normal to its velocity.
    st = _state(res, MID)
    cps = [np.asarray(st.poses.p[w.carrier]) - [0.0, 0.0, R] for w in model.wheels]
    A = np.array([cp_vel[0][1:], cp_vel[1][1:]])
    b = np.array([cps[0][1:] @ cp_vel[0][1:], cps[1][1:] @ cp_vel[1][1:]])
    y, z = np.linalg.solve(A, b)
    axle = {kk: float(np.asarray(x)[MID]) for kk, x in v["axle"].items()}
    assert axle["roll_center_height_mm"] == pytest.approx((z - cps[0][2]) * 1e3, rel=2e-3)
    assert abs(axle["roll_center_y_mm"]) < 1e-6  # symmetric axle: on the centreline


def test_roll_rate(model):
    case = jaxsusp.loadcase("o", "opposite_travel", -1.0, 1.0, N)
    res = jaxsusp.run(model, case)
    # Roll moment of the vertical wheel forces about x per roll angle (wheel-centre track
    # at the middle step; the moment of the static loads' lateral shift is not roll stiffness).
    a, m, c = (_state(res, kk) for kk in (MID - 1, MID, MID + 1))
    y = np.array([float(m.poses.p[w.carrier][1]) for w in model.wheels])
    dz = np.array([float(c.poses.p[w.carrier][2] - a.poses.p[w.carrier][2]) for w in model.wheels])
    dF = np.asarray(c.vertical_force) - np.asarray(a.vertical_force)
    fd = (y @ dF) / ((dz[1] - dz[0]) / (y[1] - y[0])) * 1e3 / RAD2DEG  # N*mm/deg
    got = float(np.asarray(res.values["axle"]["roll_rate_Nmm_per_deg"])[MID])
    assert got == pytest.approx(fd, rel=2e-3)
    # The anti-roll bar adds roll stiffness over the springs' share (t^2 / 2 * wheel rate).
    wr = float(np.asarray(res.values["left"]["wheel_rate_N_per_mm"])[MID]) * 1e3
    t = float(np.asarray(res.values["axle"]["track_mm"])[MID]) * 1e-3
    assert got > 1.05 * 0.5 * t**2 * wr * 1e3 / RAD2DEG
    # Rigid tyres: the total roll rate is the suspension's.
    total = float(np.asarray(res.values["axle"]["total_roll_rate_Nmm_per_deg"])[MID])
    assert total == pytest.approx(got, rel=1e-12)
    # Roll steer, camber and caster of the wheel that moves up (the left one as the sweep
    # rises), per roll angle: toe, camber and the carrier's rotation about y along the sweep.
    track = y[1] - y[0]
    roll = (dz[0] - dz[1]) / track  # rad, from step MID - 1 to MID + 1
    left = {k: float(np.asarray(x)[MID]) for k, x in res.values["left"].items()}
    right = {k: float(np.asarray(x)[MID]) for k, x in res.values["right"].items()}
    for key, value in (
        ("roll_steer_deg_per_deg", "toe_deg"),
        ("roll_camber_deg_per_deg", "camber_deg"),
    ):
        v = np.asarray(res.values["left"][value])
        fd = (v[MID + 1] - v[MID - 1]) / RAD2DEG / roll
        assert left[key] == pytest.approx(fd, rel=2e-3), key
        assert right[key] == pytest.approx(left[key], rel=1e-9), key  # mirror image
    # Roll caster: the slope of the caster over the roll angle (over the design track) along
    # the sweep (steps 0.1 mm apart: central differences), the right wheel's over the roll
    # that lifts it.
    cst = np.asarray(res.values["left"]["caster_deg"])
    t0 = abs(float(model.points["R.wheel_center"][1] - model.points["L.wheel_center"][1]))
    roll_deg = np.degrees((dz[0] - dz[1]) / t0)
    assert left["roll_caster_deg_per_deg"] == pytest.approx(
        (cst[MID + 1] - cst[MID - 1]) / roll_deg, rel=1e-5
    )
    assert right["roll_caster_deg_per_deg"] == pytest.approx(
        left["roll_caster_deg_per_deg"], rel=1e-6
    )
    assert np.all(np.isfinite(np.asarray(res.values["left"]["roll_caster_deg_per_deg"])))
    assert (
        abs(left["roll_steer_deg_per_deg"]) > 1e-3 and abs(left["roll_camber_deg_per_deg"]) > 1e-2
    )


def test_total_roll_rate_with_tyres(tmp_path):
    # With tyres the opposite-travel driver moves the pads under them: the roll moment of the
    # vertical wheel forces per roll of the line through the pads is the total roll rate,
    # the suspension's in series with the tyres' (1 / K = 1 / K_roll + 2 / (k_t t^2), t the
    # wheel-centre track).
    kt = 250.0  # N/mm
    text = (CONFIGS / "double_wishbone.toml").read_text()
    path = tmp_path / "dw_tyre.toml"
    path.write_text(text.replace("[wheel]\n", f"[wheel]\ntyre_vertical_rate = {kt}\n", 1))
    tyred = jaxsusp.load(path)
    case = jaxsusp.loadcase("o", "opposite_travel", -1.0, 1.0, N)
    res = jaxsusp.run(tyred, case)
    a, m, c = (_state(res, kk) for kk in (MID - 1, MID, MID + 1))
    y = np.array([float(m.poses.p[w.carrier][1]) for w in tyred.wheels])
    pads = np.array([0.2e-3, -0.2e-3])  # the pads' travel from step MID - 1 to MID + 1
    dF = np.asarray(c.vertical_force) - np.asarray(a.vertical_force)
    fd = (y @ dF) / ((pads[1] - pads[0]) / (y[1] - y[0])) * 1e3 / RAD2DEG  # N*mm/deg
    axle = {k: float(np.asarray(x)[MID]) for k, x in res.values["axle"].items()}
    assert axle["total_roll_rate_Nmm_per_deg"] == pytest.approx(fd, rel=2e-3)
    t = y[1] - y[0]
    k_roll = axle["roll_rate_Nmm_per_deg"] * RAD2DEG * 1e-3  # N*m/rad
    series = 1.0 / (1.0 / k_roll + 2.0 / (kt * 1e3 * t**2)) * 1e3 / RAD2DEG
    assert axle["total_roll_rate_Nmm_per_deg"] == pytest.approx(series, rel=1e-9)
    assert axle["total_roll_rate_Nmm_per_deg"] < 0.9 * axle["roll_rate_Nmm_per_deg"]


def test_swing_arms(model, parallel):
    # The instant centres of the wheel centre's motion along the simulated parallel sweep:
    # front view from its (y, z) velocity and the carrier's rotation about x, side view from
    # (x, z) and the rotation about y.
    a, c = _state(parallel, MID - 1), _state(parallel, MID + 1)
    d = np.asarray(wheel_displacement(a, c, model.wheels[0].carrier))
    v, w = d[:3], d[3:]
    fv = np.array([-v[2], v[1]]) / w[0]
    sv = np.array([v[2], -v[0]]) / w[1]
    left = {k: float(np.asarray(x)[MID]) for k, x in parallel.values["left"].items()}
    assert left["fvsa_length_mm"] == pytest.approx(np.sign(fv[0]) * np.hypot(*fv) * 1e3, rel=2e-3)
    assert left["fvsa_angle_deg"] == pytest.approx(
        np.degrees(np.arctan2(fv[1], abs(fv[0]))), abs=2e-3
    )
    assert left["svsa_length_mm"] == pytest.approx(np.sign(sv[0]) * np.hypot(*sv) * 1e3, rel=2e-3)
    assert left["svsa_angle_deg"] == pytest.approx(
        np.degrees(np.arctan2(sv[1], abs(sv[0]))), abs=2e-3
    )
    # The shipped double wishbone gains camber top outward in bump, so its front-view
    # instant centre lies outboard (a negative swing arm), a few metres out.
    assert left["bump_camber_deg_per_mm"] > 0
    assert -20000.0 < left["fvsa_length_mm"] < -500.0


def test_spring_motion_ratio(model, parallel):
    # The spring's compression per wheel travel along the simulated parallel sweep.
    from jaxsusp._compliance import corner_springs

    spring = corner_springs(model)[0]
    L = [float(spring.deflection(model, _state(parallel, k).poses)[0]) for k in (MID - 1, MID + 1)]
    z = [float(_state(parallel, k).poses.p[model.wheels[0].carrier][2]) for k in (MID - 1, MID + 1)]
    fd = -(L[1] - L[0]) / (z[1] - z[0])
    got = float(np.asarray(parallel.values["left"]["spring_motion_ratio_mm_per_mm"])[MID])
    assert got == pytest.approx(fd, rel=1e-4)
    assert 0.3 < got < 1.0


@pytest.mark.parametrize(
    "typ,key,span",
    [
        ("lateral", "lateral_force", 100.0),  # N
        ("braking", "braking_force", 100.0),
        # N*m; small, as the EPS boost curve is strongly nonlinear near zero torque
        ("aligning_torque", "aligning_torque", 1.0),
    ],
)
def test_compliance_steer_and_camber(model, typ, key, span):
    # Both wheels loaded alike, wheel loads and steering wheel held: the Adams/Car static-load
    # setting. Reference: the simulated rotation of the left wheel about z (steer) and x
    # (camber) per unit load.
    case = jaxsusp.loadcase("c", typ, -span, span, N, side="both")
    res = jaxsusp.run(model, case)
    a, c = _state(res, MID - 1), _state(res, MID + 1)
    rot = np.asarray(wheel_displacement(a, c, model.wheels[0].carrier))[3:] * RAD2DEG
    dF = (case.values[MID + 1] - case.values[MID - 1]) * 1e-3  # kN or kN*m
    left = res.values["left"]
    if key == "aligning_torque":
        assert float(np.asarray(left["aligning_torque_steer_deg_per_kNm"])[MID]) == pytest.approx(
            rot[2] / dF, rel=2e-3
        )
        assert float(np.asarray(left["aligning_torque_camber_deg_per_kNm"])[MID]) == pytest.approx(
            rot[0] / dF, rel=5e-3
        )
        return
    assert float(np.asarray(left[f"{key}_steer_deg_per_kN"])[MID]) == pytest.approx(
        rot[2] / dF, rel=2e-3
    )
    assert float(np.asarray(left[f"{key}_camber_deg_per_kN"])[MID]) == pytest.approx(
        rot[0] / dF, rel=5e-3
    )
    # Mirror-symmetric axle: the right wheel's values, in its own frame, are equal.
    for kk in (f"{key}_steer_deg_per_kN", f"{key}_camber_deg_per_kN"):
        assert float(np.asarray(res.values["right"][kk])[MID]) == pytest.approx(
            float(np.asarray(left[kk])[MID]), rel=1e-6, abs=1e-9
        )


def test_ackermann_error_against_turn_centre(model):
    case = jaxsusp.loadcase("s", "steering", -30.0, 30.0, N, steering="rack")
    res = jaxsusp.run(model, case)
    ax = {k: np.asarray(v) for k, v in res.values["axle"].items()}
    L = float(vehicle(model)["wheelbase"]) * 1e3
    toe = {s: np.asarray(res.values[s]["toe_deg"]) for s in ("left", "right")}
    # Steer angles: + turning left (both wheels' heading rotates about +z).
    ref = jaxsusp.characteristics(model, jaxsusp.solve(model))
    np.testing.assert_allclose(
        ax["steer_angle_left_deg"], -(toe["left"] - float(ref["left"]["toe_deg"])), atol=1e-9
    )
    for k in range(N):
        dl, dr = (
            np.radians(ax["steer_angle_left_deg"][k]),
            np.radians(ax["steer_angle_right_deg"][k]),
        )
        if abs(dl) < 1e-3:
            continue
        t = ax["track_mm"][k]
        # Turn centre on the rear-axle line (x = +L), on the outer wheel's axis.
        left_turn = dl + dr > 0
        d_out, d_in = (dr, dl) if left_turn else (-dl, -dr)  # magnitudes for the turn
        yc = t / 2 - L / np.tan(d_out)  # from the outer wheel, toward the inside (mirrored)
        ideal = np.arctan(L / (-t / 2 - yc))
        assert ax["ackermann_error_deg"][k] == pytest.approx(np.degrees(d_in - ideal), abs=1e-9)
        if abs(d_out) > np.radians(0.1):
            pct = 100.0 * (d_in - d_out) / (ideal - d_out)
            assert ax["percent_ackermann_pct"][k] == pytest.approx(pct, rel=1e-9)
            assert np.isfinite(ax["turning_circle_mm"][k])
    assert np.isnan(ax["percent_ackermann_pct"][MID])  # straight ahead: not defined
    # A steering sweep turns both ways: the inner wheel swaps sides.
    assert ax["steer_angle_left_deg"][0] * ax["steer_angle_left_deg"][-1] < 0


def test_percent_ackermann_and_turning_circle_closed_form(model):
    # Known inner and outer angles: parallel wheels 0 %, the ideal inner angle for the outer
    # one 100 %, half-way 50 %; the kerb-to-kerb diameter from the mean steer angle.
    import jax.numpy as jnp

    from jaxsusp._characteristics import ackermann

    L = float(vehicle(model)["wheelbase"])
    t = 1.5  # m between the contact points
    d_out = np.radians(20.0)
    ideal = np.arctan(np.tan(d_out) / (1.0 - t / L * np.tan(d_out)))
    for d_in, pct in ((d_out, 0.0), (ideal, 100.0), (0.5 * (d_out + ideal), 50.0)):
        # Turning left: the left wheel is the inner one; steer + turning left is -toe (left)
        # and +toe (right) from the design toe (here 0).
        cv = {
            "left": {"toe_deg": jnp.asarray(-np.degrees(d_in))},
            "right": {"toe_deg": jnp.asarray(np.degrees(d_out))},
            "axle": {"track_mm": jnp.asarray(t * 1e3)},
        }
        out = ackermann(model, cv, jnp.zeros(2))
        assert float(out["percent_ackermann_pct"]) == pytest.approx(pct, abs=1e-9)
        radius = L / np.tan(0.5 * (d_in + d_out))
        diameter = 2.0 * np.sqrt((radius + t / 2.0) ** 2 + L**2) * 1e3
        assert float(out["turning_circle_mm"]) == pytest.approx(diameter, rel=1e-12)
    # Straight ahead, and both wheels toed in by 1 deg (bump steer, a load): no turn,
    # however large the angles.
    for toe in (0.0, 1.0):
        cv = {
            "left": {"toe_deg": jnp.asarray(toe)},
            "right": {"toe_deg": jnp.asarray(toe)},
            "axle": {"track_mm": jnp.asarray(t * 1e3)},
        }
        out = ackermann(model, cv, jnp.zeros(2))
        assert np.isnan(float(out["percent_ackermann_pct"])), toe
        assert np.isnan(float(out["turning_circle_mm"])), toe


def test_steering_ratio(model):
    # Steering-wheel angle through the rack (rack travel over the pinion's gain) per road
    # wheel steer along a simulated steering-wheel sweep.
    case = jaxsusp.loadcase("s", "steering", -1.0, 1.0, N, steering="steering_wheel")
    res = jaxsusp.run(model, case)
    u = np.asarray(res.values["rack"]["rack_travel_mm"]) * 1e-3
    gain = float(model.steering.gain())
    for side in ("left", "right"):
        d = np.radians(np.asarray(res.values["axle"][f"steer_angle_{side}_deg"]))
        fd = (u[MID + 1] - u[MID - 1]) / gain / (d[MID + 1] - d[MID - 1])
        got = float(np.asarray(res.values[side]["steering_ratio_deg_per_deg"])[MID])
        assert got == pytest.approx(fd, rel=2e-3), side
        assert 10.0 < got < 25.0


def test_the_output_registry_is_what_is_computed(model, parallel):
    """Every value a sweep reports is in the output registry (jaxsusp._outputs), in its
    group, and every registered output is reported: none is silently dropped from the CSV
    columns (in registry order), the plots or the target names. One solve reports all but
    the sweep-only values. (Results are dicts in JAX's key order; the registry's order is
    the CSV's.)"""
    from jaxsusp import _outputs

    for group, name in (("side", "left"), ("side", "right"), ("rack", "rack"), ("axle", "axle")):
        assert sorted(parallel.values[name]) == sorted(_outputs.keys(group)), name
    cols = list(_outputs.table_columns(parallel.values))
    want = [f"left_{k}" for k in _outputs.SIDE_KEYS] + [f"right_{k}" for k in _outputs.SIDE_KEYS]
    want += list(_outputs.RACK_KEYS) + [f"axle_{k}" for k in _outputs.AXLE_KEYS]
    assert cols == want
    one = jaxsusp.characteristics(model, jaxsusp.solve(model))
    sweep_only = {o.key for o in _outputs.OUTPUTS if o.sweep_only}
    assert sorted(one["axle"]) == sorted(set(_outputs.AXLE_KEYS) - sweep_only)
    assert sorted(one["left"]) == sorted(set(_outputs.SIDE_KEYS) - sweep_only)
    for kind in _outputs.PANEL_KINDS:
        for group, key, label in _outputs.panels(kind):
            assert key in parallel.values["left" if group == "side" else group], key
            assert label.endswith("]") and _outputs.BY_KEY[key].group == group
    for o in _outputs.OUTPUTS:
        assert o.doc and o.label and o.unit, o.key


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    """The double wishbone with its damper line apart from the spring's, through five cases
    solved together: parallel travel 0.1 mm and 5 mm apart, a steering sweep, a lateral force
    on both wheels with the wheel heights held (the rig's jacking test) and an opposed
    lateral force."""
    text = (CONFIGS / "double_wishbone.toml").read_text()
    extra = "damper_lower = [20.0, -600.0, 175.0]\ndamper_upper = [25.0, -545.0, 565.0]\n"
    path = tmp_path_factory.mktemp("rig") / "dw_damper.toml"
    path.write_text(text.replace("[hardpoints]\n", "[hardpoints]\n" + extra, 1))
    model = jaxsusp.load(path)
    cases = (
        jaxsusp.loadcase("fine", "parallel_travel", -1.0, 1.0, N),
        jaxsusp.loadcase("coarse", "parallel_travel", -50.0, 50.0, N),
        jaxsusp.loadcase("steer", "steering", -10.0, 10.0, N, steering="rack"),
        jaxsusp.loadcase("jack", "lateral", -100.0, 100.0, N, side="both", wheels="height"),
        jaxsusp.loadcase("opposed", "lateral", 0.0, 2000.0, N, side="opposed"),
    )
    d, lo, base = jaxsusp.stacked(cases)
    return model, jaxsusp.continuation(model, d, lo, base)


def _case_state(res, c, k):
    import jax

    return jax.tree_util.tree_map(lambda x: x[c, k] if hasattr(x, "shape") else x, res.states)


def test_damper_and_arb_link_motion_ratios(rig):
    # The damper line's compression and the bar link's arm end's travel along the link, per
    # wheel travel, along the simulated parallel sweep.
    from jaxsusp._compliance import arb_links, corner_springs, damper_lines
    from jaxsusp._model import world_point

    model, res = rig
    a, m, c = (_case_state(res, 0, k) for k in (MID - 1, MID, MID + 1))
    body = model.wheels[0].carrier
    dz = float(c.poses.p[body][2] - a.poses.p[body][2])

    def length(st, line):
        bi, ki, bj, kj = line
        return float(
            np.linalg.norm(
                world_point(model, st.poses, bi, ki) - world_point(model, st.poses, bj, kj)
            )
        )

    left = {k: float(np.asarray(x)[0, MID]) for k, x in res.values["left"].items()}
    right = {k: float(np.asarray(x)[0, MID]) for k, x in res.values["right"].items()}
    line = damper_lines(model)[0]
    assert line[1] == "L.damper_lower" and line[3] == "L.damper_upper"
    fd = -(length(c, line) - length(a, line)) / dz
    assert left["damper_motion_ratio_mm_per_mm"] == pytest.approx(fd, rel=1e-6)
    for key in ("damper_motion_ratio_mm_per_mm", "arb_link_motion_ratio_mm_per_mm"):
        assert right[key] == pytest.approx(left[key], rel=1e-9)  # mirror image
    spring = corner_springs(model)[0]
    sline = (spring.i, spring.key_i, spring.j, spring.key_j)
    assert left["spring_motion_ratio_mm_per_mm"] == pytest.approx(
        -(length(c, sline) - length(a, sline)) / dz, rel=1e-6
    )
    assert abs(left["damper_motion_ratio_mm_per_mm"] - left["spring_motion_ratio_mm_per_mm"]) > 0.01
    b_arm, k_arm, b_bar, k_bar = arb_links(model)[0]
    u = np.asarray(
        world_point(model, m.poses, b_bar, k_bar) - world_point(model, m.poses, b_arm, k_arm)
    )
    u = u / np.linalg.norm(u)
    x = [np.asarray(world_point(model, st.poses, b_arm, k_arm)) for st in (a, c)]
    assert left["arb_link_motion_ratio_mm_per_mm"] == pytest.approx(
        (x[1] - x[0]) @ u / dz, rel=1e-6
    )
    assert 0.3 < left["arb_link_motion_ratio_mm_per_mm"] < 1.0


def test_damper_and_link_ratios_absent(tmp_path):
    # A model without a bar reports no bar link ratio (NaN), not a number.
    from jaxsusp._compliance import arb_links

    text = (CONFIGS / "double_wishbone.toml").read_text()
    path = tmp_path / "no_arb.toml"
    path.write_text(text[: text.index("[arb]")])
    model = jaxsusp.load(path, mode="kinematic")
    assert arb_links(model) == (None, None)
    vals = jaxsusp.characteristics(model, jaxsusp.solve(model))
    assert np.isnan(float(vals["left"]["arb_link_motion_ratio_mm_per_mm"]))
    assert np.isfinite(float(vals["left"]["damper_motion_ratio_mm_per_mm"]))


def test_bump_caster(rig):
    # The slope of Adams/Car's caster over the wheel travel: on the coarse sweep (5 mm steps,
    # second-order differences) against the central difference of the fine one (0.1 mm);
    # NaN where the steps are not a parallel travel.
    _, res = rig
    fine = np.asarray(res.values["left"]["caster_deg"])[0]
    travel = np.asarray(res.values["left"]["wheel_travel_mm"])[0]
    fd = (fine[MID + 1] - fine[MID - 1]) / (travel[MID + 1] - travel[MID - 1])
    bc = np.asarray(res.values["left"]["bump_caster_deg_per_mm"])
    assert bc[0, MID] == pytest.approx(fd, rel=1e-6)
    assert bc[1, MID] == pytest.approx(fd, rel=2e-3)
    assert abs(fd) > 1e-4
    # Every step of both travel sweeps has it (one-sided at the ends), the others none; nor
    # have the parallel sweeps a roll caster.
    assert np.all(np.isfinite(bc[:2])) and np.all(np.isnan(bc[2:]))
    assert np.all(np.isnan(np.asarray(res.values["left"]["roll_caster_deg_per_deg"])))
    # The ends against the slope of a parabola through the coarse sweep's last steps.
    c = np.asarray(res.values["left"]["caster_deg"])[1]
    t = np.asarray(res.values["left"]["wheel_travel_mm"])[1]
    p = np.polyfit(t[-3:], c[-3:], 2)
    assert bc[1, -1] == pytest.approx(np.polyval(np.polyder(p), t[-1]), rel=1e-9)


def test_jacking_force_and_force_roll_centre(rig):
    # A lateral force at both contact patches with the wheel heights held: the simulated
    # change of each wheel's vertical force per lateral force, and the front-view lines of
    # the ground-force increments through the contact points.
    model, res = rig
    fz = np.asarray(res.states.vertical_force)[3]  # (steps, 2)
    dF = (fz[MID + 1] - fz[MID - 1]) / 20.0  # N per N, the steps 10 N apart
    left = float(np.asarray(res.values["left"]["jacking_force_N_per_kN"])[3, MID])
    right = float(np.asarray(res.values["right"]["jacking_force_N_per_kN"])[3, MID])
    assert left == pytest.approx(dF[0] * 1e3, rel=1e-4)
    assert right == pytest.approx(-dF[1] * 1e3, rel=1e-4)  # in the mirrored frame
    assert left > 10.0  # the lateral force lifts the body at its inboard side
    st = _case_state(res, 3, MID)
    R = float(np.asarray(res.values["left"]["loaded_radius_mm"])[3, MID]) * 1e-3
    cp = [np.asarray(st.poses.p[w.carrier])[1:] - [0.0, R] for w in model.wheels]
    s = np.linalg.solve([[1.0, -1.0], [dF[0], -dF[1]]], cp[1] - cp[0])
    y, z = cp[0] + s[0] * np.array([1.0, dF[0]])
    axle = {k: float(np.asarray(v)[3, MID]) for k, v in res.values["axle"].items()}
    assert axle["force_roll_center_height_mm"] == pytest.approx((z - cp[0][1]) * 1e3, rel=1e-4)
    assert axle["force_roll_center_y_mm"] == pytest.approx(y * 1e3, abs=1e-3)
    # Elastic: near the kinematic roll centre, not on it.
    assert abs(axle["force_roll_center_height_mm"] - axle["roll_center_height_mm"]) < 5.0


def test_opposed_lateral_force(rig):
    # Equal and opposite lateral forces: a mirror-symmetric load on a symmetric axle, so both
    # wheels toe alike in their own frames and the rack does not move.
    _, res = rig
    left = np.asarray(res.values["left"]["toe_deg"])[4]
    right = np.asarray(res.values["right"]["toe_deg"])[4]
    np.testing.assert_allclose(right, left, atol=1e-9)
    assert abs(left[-1] - left[0]) > 1e-3
    np.testing.assert_allclose(np.asarray(res.values["rack"]["rack_travel_mm"])[4], 0.0, atol=1e-9)


def test_force_roll_centre_of_a_rigid_axle_is_the_kinematic_one(tmp_path):
    # Virtual work: with the linkage and the steering rigid and the wheel heights held, the
    # ground force on each wheel does no work along its travel, so it acts along the line
    # through the contact point normal to the contact point's velocity: the force-based roll
    # centre is the kinematic one (here at design and in 30 mm bump).
    import re

    text = (CONFIGS / "double_wishbone.toml").read_text()
    text = re.sub(r"hardy_disc_rate = [0-9.]+", "hardy_disc_rate = 1e12", text)
    text = re.sub(r"torsion_bar_rate = [0-9.]+", "torsion_bar_rate = 1e12", text)
    text = re.sub(r"\nboost = .*\n", "\n", text)
    path = tmp_path / "rigid_steering.toml"
    path.write_text(text)
    model = jaxsusp.load(path, mode="kinematic")
    for wt in ((0.0, 0.0), (30.0, 30.0)):
        axle = jaxsusp.characteristics(model, jaxsusp.solve(model, wt))["axle"]
        assert float(axle["force_roll_center_height_mm"]) == pytest.approx(
            float(axle["roll_center_height_mm"]), abs=1e-6
        )
        assert abs(float(axle["force_roll_center_y_mm"])) < 1e-6
