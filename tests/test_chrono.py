"""Project Chrono::Vehicle JSON files: every shipped file loads and sweeps, or is refused.

- Every suspension file jaxsusp can read completes a +-50 mm parallel-travel sweep; steering,
  vehicle and test-rig files and the templates jaxsusp lacks are refused with a ConfigError
  naming the file and what is unsupported.
- Double wishbones: Adams/Car's steer axis (KPI, caster, scrub radius, caster trail, kingpin
  and caster offsets; spring travel locked) at design equals the ball-joint line of the JSON
  points as loaded, the spring carrying the corner load (about 20 kN on the HMMWV front); the
  paper's C-based axis (kpi_k, caster_k, its offsets, r_k/n_k) equals it with the spring
  unloaded at design (a preload couples steer and travel through the load stiffness; see
  test_kinematic_axis.py) and the stops removed. Both computed here in Chrono's ISO frame
  with jaxsusp's sign conventions.
- Bushing variants: with every bushing rate scaled by 10, 100, 1000, 10^4 the +-50 mm sweep
  converges and at every step the compliance matrix approaches that of the same axle on
  ideal joints, the error falling as 1 / rate; scaled by 10^7 (7e14 N/m, beyond what float64
  resolves next to the other rates) every step is refused at once, and the diagnosis says why.
- ``load(json)`` and ``load(convert(json))`` build the same model; the CLI never overwrites.

Sweeps of the same model structure share one compilation, so the files are grouped by
structure in one module-scoped fixture.
"""

import dataclasses
import json
import math
import subprocess
import sys
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxsusp
from conftest import ROOT
from jaxsusp import ChronoWarning
from jaxsusp._chrono import read_json, strip_json
from jaxsusp._equilibrium import diagnose
from jaxsusp._model import Bushing, CoilSpring, Stop
from jaxsusp.cli import convert
from make_core_reference import CASES

DATA = ROOT / "data" / "chrono"
# The travel case of tests/test_core_reference.py (+-50 mm in 11 steps), which sweeps the same
# files: the same programs, compiled once for both (the run's XLA cache).
CASE = CASES["travel"]
DESIGN = 5  # the step at zero travel

SWEPT = [
    "generic_suspension_DoubleWishbone.json",
    "sedan_suspension_Sedan_DoubleWishbone.json",
    "generic_suspension_DoubleWishboneCurve.json",
    "hmmwv_suspension_HMMWV_DoubleWishboneFront.json",
    "hmmwv_suspension_HMMWV_DoubleWishboneRear.json",
    "hmmwv_suspension_HMMWV_DoubleWishboneFront_bushings.json",
    "hmmwv_suspension_HMMWV_DoubleWishboneRear_bushings.json",
    "generic_suspension_MacPhersonStrut.json",
    "generic_suspension_MultiLink.json",
    "sedan_suspension_Sedan_MultiLink.json",
    "generic_suspension_SemiTrailingArm.json",
]
REFUSED = {
    "generic_steering_RackPinion.json": ["not a suspension file", "Steering", "steering="],
    "hmmwv_steering_HMMWV_RackPinion.json": ["not a suspension file", "steering="],
    "hmmwv_steering_HMMWV_PitmanArm.json": ["not a suspension file", "steering="],
    "sedan_steering_Sedan_RackPinion.json": ["not a suspension file", "steering="],
    "hmmwv_vehicle_HMMWV_Vehicle.json": ["not a suspension file", "Vehicle"],
    "generic_suspensionTest_STR_example.json": ["not a suspension file", "SuspensionTestRig"],
    "hmmwv_suspensionTest_HMMWV_ST_front.json": ["not a suspension file", "SuspensionTestRig"],
}
DOUBLE_WISHBONES = [f for f in SWEPT if "DoubleWishbone" in f and "bushings" not in f]
SCALES = (1e1, 1e2, 1e3, 1e4)
UNRESOLVABLE = 1e7  # bushing rates up to 7e14 N/m: beyond what float64 resolves


def load(name, **kw):
    with pytest.warns(ChronoWarning) as rec:
        model = jaxsusp.load(DATA / name, **kw)
    assert len(rec) == 1  # everything dropped or assumed is named in one warning
    # The file name is not static model data: models of one structure share the compiled sweep.
    assert "file" not in dict(model.info)
    return model


def unloaded(model):
    """Springs linear and relaxed at design, stops removed: no preload anywhere."""
    elements = []
    for e in model.elements:
        if isinstance(e, Stop):
            continue
        if isinstance(e, CoilSpring):
            e = dataclasses.replace(
                e, curve=None, rate=jnp.asarray(1e5, float), preload=jnp.asarray(0.0, float)
            )
        elements.append(e)
    return eqx.tree_at(lambda m: m.elements, model, tuple(elements))


def scaled(model, s):
    """Every bushing rate times `s`."""
    elements = tuple(
        dataclasses.replace(e, k=e.k * s, kt=e.kt * s) if isinstance(e, Bushing) else e
        for e in model.elements
    )
    return eqx.tree_at(lambda m: m.elements, model, elements)


@pytest.fixture(scope="module")
def sweeps():
    """Every sweep the module checks, run grouped by model structure."""
    out = {}
    models = {name: load(name) for name in SWEPT}
    for name in SWEPT:
        out[name] = jaxsusp.run(models[name], CASE)
        if name in DOUBLE_WISHBONES:  # same structure as the linear-spring double wishbones
            out["unloaded", name] = jaxsusp.run(unloaded(models[name]), CASE)
        if name == "hmmwv_suspension_HMMWV_DoubleWishboneFront_bushings.json":
            for s in SCALES + (UNRESOLVABLE,):
                out["scaled", s] = jaxsusp.run(scaled(models[name], s), CASE, throw=False)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", SWEPT)
def test_sweep_completes(sweeps, name):
    res = sweeps[name]
    assert bool(np.all(np.asarray(res.converged)))
    left, right = res.values["left"], res.values["right"]
    z = np.asarray(left["wheel_center_z_mm"])
    np.testing.assert_allclose(z - z[DESIGN], CASE.values, atol=1e-6)
    for key in ("toe_deg", "camber_deg", "kpi_deg", "caster_deg", "r_k_mm", "wheel_rate_N_per_mm"):
        if key in left:
            assert np.all(np.isfinite(np.asarray(left[key]))), key
            np.testing.assert_allclose(left[key], right[key], atol=1e-6, err_msg=key)
    # The wheel load rises in bump (Chrono's design position is not always the loaded ride
    # position: the generic MacPherson's spring is in tension there).
    fz = np.asarray(res.states.vertical_force)[:, 0]
    assert np.all(np.diff(fz) > 0)


def ball_joint_line(name, R_mm):
    """Steering-axis values of the line through the JSON ball joints (ISO frame, m)."""
    d = read_json(DATA / name)
    lbj = np.array(d["Lower Control Arm"]["Location Upright"])
    ubj = np.array(d["Upper Control Arm"]["Location Upright"])
    wc = np.array(d["Spindle"]["COM"])
    e = (ubj - lbj) / np.linalg.norm(ubj - lbj)

    def at_height(z):
        return lbj + e * (z - lbj[2]) / e[2]

    ground, centre = at_height(wc[2] - R_mm * 1e-3), at_height(wc[2])
    # Left wheel at +y (ISO): inboard is -y, ahead is +x; KPI + leans inward at the top,
    # caster + leans rearward at the top. The files' toe and camber are 0: the contact point
    # is R straight below the wheel centre.
    return {
        "kpi_deg": math.degrees(math.atan2(-e[1], e[2])),
        "caster_deg": math.degrees(math.atan2(-e[0], e[2])),
        "kingpin_offset_mm": (wc[1] - centre[1]) * 1e3,
        "caster_offset_mm": (centre[0] - wc[0]) * 1e3,
        "scrub_radius_mm": (wc[1] - ground[1]) * 1e3,
        "caster_trail_mm": (ground[0] - wc[0]) * 1e3,
    }


# The paper's C-based axis under the names it has beside Adams/Car's.
C_BASED = {
    "kpi_deg": "kpi_k_deg",
    "caster_deg": "caster_k_deg",
    "kingpin_offset_mm": "kingpin_offset_k_mm",
    "caster_offset_mm": "caster_offset_k_mm",
    "scrub_radius_mm": "r_k_mm",
    "caster_trail_mm": "n_k_mm",
}


@pytest.mark.slow
@pytest.mark.parametrize("name", DOUBLE_WISHBONES)
def test_kinematic_axis_is_json_ball_joint_line(sweeps, name):
    res = sweeps["unloaded", name]
    assert abs(float(np.asarray(res.states.vertical_force)[DESIGN, 0])) < 1e-6
    ref = ball_joint_line(name, 300.0)
    for side in ("left", "right"):
        for key, val in ref.items():
            got = float(res.values[side][C_BASED[key]][DESIGN])
            assert abs(got - val) < 1e-6, (side, key, got, val)


@pytest.mark.slow
@pytest.mark.parametrize("name", DOUBLE_WISHBONES)
def test_adams_steer_axis_is_json_ball_joint_line(sweeps, name):
    res = sweeps[name]  # as shipped: the spring loaded at design (HMMWV front 20 kN per
    # wheel; the Sedan's spring is in tension there, -380 N)
    assert abs(float(np.asarray(res.states.vertical_force)[DESIGN, 0])) > 300.0
    R = float(res.values["left"]["loaded_radius_mm"][DESIGN])
    ref = ball_joint_line(name, R)
    for side in ("left", "right"):
        for key, val in ref.items():
            got = float(res.values[side][key][DESIGN])
            assert abs(got - val) < 1e-6, (side, key, got, val)


@pytest.mark.slow
def test_bushing_rigid_limit(sweeps):
    """With every bushing rate x10 ... x1e4 the +-50 mm sweep converges at every step (the
    solver's force rows are weighed by the axle's stiffness level), and at every step C
    approaches that of the same axle on ideal joints as 1 / rate."""
    kin = sweeps["hmmwv_suspension_HMMWV_DoubleWishboneFront.json"]
    C_kin = np.asarray(kin.C)
    norm = np.linalg.norm(C_kin, axis=(1, 2))
    bushed = sweeps["hmmwv_suspension_HMMWV_DoubleWishboneFront_bushings.json"]
    errs = [np.linalg.norm(np.asarray(bushed.C) - C_kin, axis=(1, 2)) / norm]
    for s in SCALES:
        res = sweeps["scaled", s]
        assert bool(np.all(np.asarray(res.converged))), s
        assert float(np.max(np.asarray(res.states.residual))) < 1e-11
        np.testing.assert_allclose(
            res.values["left"]["wheel_center_z_mm"],
            kin.values["left"]["wheel_center_z_mm"],
            atol=1e-6,
        )
        errs.append(np.linalg.norm(np.asarray(res.C) - C_kin, axis=(1, 2)) / norm)
    errs = np.array(errs)  # (scales, steps)
    assert np.all(errs[0] > 1.0)  # Chrono's HMMWV bushings are soft: far from the rigid axle
    # C(bushings) - C(ideal joints) is the bushings' own compliance: it falls as 1 / rate.
    scale = np.array((1.0,) + SCALES)[:, None]
    np.testing.assert_allclose(errs * scale, np.broadcast_to(errs[0], errs.shape), rtol=0.2)
    assert np.all(errs[-1] < 1e-3)


@pytest.mark.slow
def test_unresolvable_rates_are_refused_and_named(sweeps):
    """Rates above 2e13 N/m: the softer elements' stiffness would be lost in the stiff ones'
    rounding. Every step fails at once (no Newton step) and the diagnosis names the rate."""
    res = sweeps["scaled", UNRESOLVABLE]
    assert not np.any(np.asarray(res.converged))
    assert np.all(np.asarray(res.states.steps) == 0)
    name = "hmmwv_suspension_HMMWV_DoubleWishboneFront_bushings.json"
    model = scaled(load(name), UNRESOLVABLE)
    state = jax.tree.map(lambda x: x[DESIGN], res.states)
    msg = diagnose(model, state)
    assert "7e+14 N/m, is more than float64 resolves" in msg and "2e+13 N/m" in msg, msg


def test_json_and_converted_toml_build_the_same_model(tmp_path, capsys):
    name = "hmmwv_suspension_HMMWV_DoubleWishboneFront_bushings.json"
    steering = DATA / "hmmwv_steering_HMMWV_RackPinion.json"
    out = tmp_path / "hmmwv.toml"
    cmd = [sys.executable, "-m", "jaxsusp.convert", "chrono", str(DATA / name)]
    cmd += ["--steering", str(steering), "--loaded-radius", "450", "-o", str(out)]
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    assert "dropped" in p.stderr and "Damping" in p.stderr and str(out) in p.stdout
    text = out.read_text()
    assert "BSD-3-Clause" in text and 'frame = "iso"' in text
    a = load(name, steering=steering, loaded_radius=450.0)
    b = jaxsusp.load(out)
    la, ta = jax.tree.flatten(a)
    lb, tb = jax.tree.flatten(b)
    assert len(la) == len(lb)
    for x, y in zip(la, lb):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
    assert dict(a.info)["template"] == dict(b.info)["template"] == "double_wishbone"
    # Rack gain from the pinion radius: 2*pi*0.1 m per revolution.
    np.testing.assert_allclose(float(a.steering.pinion_ratio), 2 * math.pi * 0.1, rtol=1e-12)
    np.testing.assert_allclose(float(a.wheels[0].loaded_radius), 0.45, rtol=1e-12)

    # Never overwrites without --force, never the input (in-process: no second start).
    assert convert.main(cmd[3:]) == 2 and "--force" in capsys.readouterr().err
    assert out.read_text() == text
    assert convert.main(cmd[3:] + ["--force"]) == 0
    src = tmp_path / "copy.json"
    src.write_text((DATA / name).read_text())
    assert convert.main(["chrono", str(src), "-o", str(src), "--force"]) == 2
    assert "input" in capsys.readouterr().err
    assert src.read_text() == (DATA / name).read_text()


def test_warning_names_dropped_keys_and_defaults():
    with pytest.warns(ChronoWarning) as rec:
        jaxsusp.load(DATA / "hmmwv_suspension_HMMWV_DoubleWishboneFront_bushings.json")
    msg = str(rec[0].message)
    for word in ("Spindle (Mass", "Shock", "Damping Linear", "Axle", "Upright", "300 mm"):
        assert word in msg, word
    # Damping is dropped, the stiffnesses are read (the DOF linear one has no free
    # translation to act on in a revolute joint).
    assert "Bushing Data (Damping Linear, Damping Rotational)" in msg
    assert "Location" not in msg and "Bushing Data (Stiffness" not in msg


def test_unsteered_imports():
    # The semi-trailing arm has no tie rod: unsteered, its arm on the two chassis pivots.
    model = load("generic_suspension_SemiTrailingArm.json")
    assert not model.steered and model.meta("template") == "semi_trailing_arm"
    d = read_json(DATA / "generic_suspension_SemiTrailingArm.json")["Trailing Arm"]
    for key, name in (
        ("L.arm_inner", "Location Chassis Inner"),
        ("L.arm_outer", "Location Chassis Outer"),
    ):
        x, y, z = d[name]  # ISO (x forward, y left), m -> Adams (x rearward, y right)
        got = np.asarray(model.points[key])
        assert got[:2] == pytest.approx([-x, -y], abs=1e-12)
    # A rear double wishbone with unsteered=True: its tie rods are toe links to the body.
    rear = load("hmmwv_suspension_HMMWV_DoubleWishboneRear.json", unsteered=True)
    assert not rear.steered and "L.toe_link" in rear.body_names
    steered = load("hmmwv_suspension_HMMWV_DoubleWishboneRear.json")
    np.testing.assert_array_equal(
        np.asarray(rear.points["L.toe_link_inner"]), np.asarray(steered.points["L.tierod_inner"])
    )
    with pytest.raises(jaxsusp.ConfigError, match="steering= was given for an unsteered"):
        jaxsusp.load(
            DATA / "generic_suspension_SemiTrailingArm.json",
            steering=DATA / "generic_steering_RackPinion.json",
        )


@pytest.mark.parametrize("name", sorted(REFUSED))
def test_refused(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(jaxsusp.ConfigError) as exc:
            jaxsusp.load(DATA / name)
    msg = str(exc.value)
    assert str(DATA / name) in msg
    for word in REFUSED[name]:
        assert word in msg, (word, msg)


def test_steering_files():
    dw = DATA / "generic_suspension_DoubleWishbone.json"
    m = load(dw.name, steering=DATA / "sedan_steering_Sedan_RackPinion.json")
    r = read_json(DATA / "sedan_steering_Sedan_RackPinion.json")["Pinion"]["Radius"]
    np.testing.assert_allclose(float(m.steering.pinion_ratio), 2 * math.pi * r, rtol=1e-12)
    with pytest.raises(jaxsusp.ConfigError, match="PitmanArm.*cannot be mapped onto"):
        jaxsusp.load(dw, steering=DATA / "hmmwv_steering_HMMWV_PitmanArm.json")
    with pytest.raises(jaxsusp.ConfigError, match="not a steering file"):
        jaxsusp.load(dw, steering=dw)
    with pytest.raises(jaxsusp.ConfigError, match="Chrono JSON files only"):
        jaxsusp.load(ROOT / "configs" / "double_wishbone.toml", steering=dw)


def test_tolerant_json(tmp_path):
    text = '{\n "a": "x // not a comment", /* block */\n "b": [1, 2,], // end\n}\n'
    assert read_json_text(tmp_path, text) == {"a": "x // not a comment", "b": [1, 2]}
    assert strip_json('{"s": "/* kept */"}') == '{"s": "/* kept */"}'
    p = tmp_path / "bad.json"
    p.write_text('{"Type": "Suspension",, }')
    with pytest.raises(jaxsusp.ConfigError, match="bad.json: not valid JSON"):
        jaxsusp.load(p)


def test_bad_values_name_file_and_key(tmp_path):
    src = (DATA / "generic_suspension_DoubleWishbone.json").read_text()
    p = tmp_path / "dw.json"
    p.write_text(src.replace('"Location Upright":         [-0.088, 0.808, 0.243]', '"x": 1'))
    with pytest.raises(jaxsusp.ConfigError) as exc:
        jaxsusp.load(p)
    assert str(p) in str(exc.value) and '"Upper Control Arm" / "Location Upright"' in str(exc.value)
    p.write_text(src.replace("369149.000", '"stiff"'))
    with pytest.raises(jaxsusp.ConfigError, match='"Spring" / "Spring Coefficient"'):
        jaxsusp.load(p)


def read_json_text(tmp_path, text):
    p = tmp_path / "t.json"
    p.write_text(text)
    return read_json(p)


def test_spring_and_stop_semantics():
    # Chrono's NonlinearSpringForce: tension = map(length - free length). At the length where
    # Chrono's table has (-0.1 m, -52791.592 N) the spring pushes with 52791.592 N.
    name = "hmmwv_suspension_HMMWV_DoubleWishboneFront.json"
    model = load(name)
    spring = next(e for e in model.elements if isinstance(e, CoilSpring))
    free = read_json(DATA / name)["Spring"]["Free Length"]
    np.testing.assert_allclose(float(spring.compressive_force(free - 0.1)), 52791.592, rtol=1e-9)
    assert float(spring.compressive_force(spring.L_design)) > 0  # compressed at design
    # Minimum / Maximum Length -> stops whose clearances end at those lengths, with a
    # monotone force (the spline through Chrono's table must not dip).
    for stop in (e for e in model.elements if isinstance(e, Stop) and e.name.startswith("L.")):
        edge = 0.15 if stop.kind == "bump" else 0.3
        np.testing.assert_allclose(
            float(stop.clearance), abs(float(stop.L_design) - edge), rtol=1e-9
        )
        f = np.asarray(jax.vmap(stop.curve)(jnp.linspace(0.0, 0.08, 161)))
        assert np.all(np.diff(f) > 0)


def test_pivot_bushing_config_errors(tmp_path):
    data = read_json_text(tmp_path, (DATA / "generic_suspension_MacPhersonStrut.json").read_text())
    data["Control Arm"]["Bushing Data"] = {"Stiffness Linear": 1e7, "Stiffness Rotational": 1e4}
    p = tmp_path / "mcp.json"
    p.write_text(json.dumps(data))
    with pytest.raises(jaxsusp.ConfigError, match='"Control Arm" / "Bushing Data"'):
        jaxsusp.load(p)
    toml = ROOT / "configs" / "double_wishbone.toml"
    text = toml.read_text()
    bad = tmp_path / "dw.toml"
    bad.write_text(text.replace("[bushings.lca_rear]", "[bushings.lca]"))
    with pytest.raises(jaxsusp.ConfigError, match=r"\[bushings.lca\].*lca_pivot"):
        jaxsusp.load(bad)
    pivot = "lca_pivot = [-25.0, -360.0, 172.5]\n"
    bad.write_text(text.replace("[hardpoints]\n", "[hardpoints]\n" + pivot))
    with pytest.raises(jaxsusp.ConfigError, match=r"\[bushings.lca_front\].*one bushing"):
        jaxsusp.load(bad)


@pytest.mark.slow
@pytest.mark.parametrize("name", SWEPT)
def test_views_render(sweeps, name):
    """The 3D views of every swept Chrono axle at its design step and at full bump, from the
    sweep's own poses and values; the drawn wheel centres are the sweep's."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from jaxsusp._view import step_poses, step_values

    model = load(name)
    res = sweeps[name]
    for k in (DESIGN, CASE.n - 1):
        v = step_values(res.values, k)
        g = jaxsusp.axle_geometry(model, values=v, poses=step_poses(res.states.poses, k))
        for side in ("left", "right"):
            want = [float(v[side][f"wheel_center_{a}_mm"]) for a in "xyz"]
            np.testing.assert_allclose(g["wheels"][side]["center"], want, atol=1e-9)
        assert ("adams" in g["axes"]["left"]) == model.steered
        fig = jaxsusp.view_figure(model, g=g)
        assert len(fig.axes) == 4
        plt.close(fig)
