"""Plausibility checks: implausible designs refused or warned at load time, implausible
results of a load case warned, failures that say what failed.

The load-time checks and the result checks' logic are tested on variants of the shipped
configs without compiling a sweep (the result checks on hand-made states); the slow tests
compile one structure (the elastic double wishbone, 5 steps) and, for the diagnosis, its
kinematic equivalent."""

import time
import types
import warnings

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxsusp
from conftest import CONFIGS, ROOT
from jaxsusp import PlausibilityWarning
from jaxsusp._model import Poses
from jaxsusp._plausibility import (
    BUSHING_TRAVEL_MM,
    NEAR_SINGULAR_M,
    POINT_REACH_MM,
    SINGULAR_M,
    check_results,
    design_conditioning,
    explain_failure,
)

DW = (CONFIGS / "double_wishbone.toml").read_text()
SHIPPED = sorted(CONFIGS.glob("*.toml"))
CHRONO = sorted((ROOT / "data" / "chrono").glob("*_suspension_*.json"))


def variant(tmp_path, *pairs, text=DW, name="variant.toml"):
    for old, new in pairs:
        assert old in text, old
        text = text.replace(old, new, 1)
    p = tmp_path / name
    p.write_text(text)
    return p


def plausibility(record):
    return [str(w.message) for w in record if issubclass(w.category, PlausibilityWarning)]


def test_warning_class_is_exported():
    assert issubclass(PlausibilityWarning, UserWarning)
    assert "PlausibilityWarning" in jaxsusp.__all__


# --------------------------------------------------------------------------- load time


@pytest.mark.parametrize("mode", [None, "kinematic"])
@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_configs_trigger_nothing(path, mode):
    with warnings.catch_warnings():
        warnings.simplefilter("error", PlausibilityWarning)
        model = jaxsusp.load(path, mode=mode)
    sigma, _ = design_conditioning(model)
    if model.meta("template") == "twist_beam":  # its joints leave the beam's motions free:
        assert sigma is None  # the check does not apply (the beam is elastic in either mode)
        return
    assert sigma > 5 * NEAR_SINGULAR_M  # 0.043 (MacPherson) .. 0.062 m


def test_chrono_files_trigger_nothing():
    n = 0
    for path in CHRONO:
        with warnings.catch_warnings(record=True) as rec:
            warnings.simplefilter("always")
            jaxsusp.load(path)
        assert not plausibility(rec), plausibility(rec)
        n += 1
    assert n == 11  # the semi-trailing arm among them


def test_load_time_checks_are_cheap():
    for path in SHIPPED:
        jaxsusp.load(path)  # (imports and first-call work out of the timing)
    t = time.perf_counter()
    for path in SHIPPED:
        jaxsusp.load(path)
    per_config = (time.perf_counter() - t) / len(SHIPPED)
    assert per_config < 1.0, per_config  # the whole load, checks included


def test_point_far_from_its_wheel_centre_is_refused(tmp_path):
    # 7.5 m instead of 750 mm: a unit or typing error.
    p = variant(tmp_path, ("lca_outer = [0.0, -750.0, 150.0]", "lca_outer = [0.0, -7500.0, 150.0]"))
    with pytest.raises(jaxsusp.ConfigError) as exc:
        jaxsusp.load(p)
    msg = str(exc.value)
    assert str(p) in msg and "[hardpoints] lca_outer" in msg, msg
    assert "6712 mm from the wheel centre" in msg and f"{POINT_REACH_MM:g} mm" in msg, msg
    assert "hardpoints are in mm" in msg, msg


def test_right_side_point_is_named_in_its_table(tmp_path):
    right = DW.split("[hardpoints]\n", 1)[1].split("\n\n", 1)[0]
    # The right side's own coordinates (y > 0), the bar's bearing 4.2 m out.
    right = right.replace(", -", ", ").replace("[-250.0, 420.0", "[-250.0, 4200.0")
    table = f"[hardpoints_right]\n{right}\n\n[bushings.lca_front]"
    text = DW.replace("[bushings.lca_front]", table)
    p = variant(tmp_path, text=text)
    with pytest.raises(jaxsusp.ConfigError, match=r"\[hardpoints_right\] arb_pivot: 3\d{3} mm"):
        jaxsusp.load(p)


def test_loaded_radius_far_from_wheel_centre_height_is_refused(tmp_path):
    p = variant(tmp_path, ("loaded_radius = 313.6", "loaded_radius = 10000000.0"))
    with pytest.raises(jaxsusp.ConfigError) as exc:
        jaxsusp.load(p)
    msg = str(exc.value)
    assert str(p) in msg and "[wheel] loaded_radius" in msg, msg
    assert "1e+07 mm" in msg and "313.6 mm above the ground" in msg and "50 mm" in msg, msg


def test_loaded_radius_slightly_off_is_warned(tmp_path):
    p = variant(tmp_path, ("loaded_radius = 313.6", "loaded_radius = 330.0"))
    with pytest.warns(PlausibilityWarning) as rec:
        jaxsusp.load(p)
    (msg,) = plausibility(rec)
    assert "[wheel] loaded_radius: 330 mm" in msg and "313.6 mm above the ground" in msg, msg
    assert "16.4 mm apart" in msg, msg


def _on_pivot_axis(offset_mm):
    """The lower ball joint midway between the lower arm's pivots, `offset_mm` above."""
    a, b = np.array([-200.0, -350.0, 170.0]), np.array([150.0, -370.0, 175.0])
    q = 0.5 * (a + b) + np.array([0.0, 0.0, offset_mm])
    return ("lca_outer = [0.0, -750.0, 150.0]", f"lca_outer = [{q[0]}, {q[1]}, {q[2]}]")


def test_ball_joint_on_its_arms_pivot_axis_is_refused(tmp_path):
    p = variant(tmp_path, _on_pivot_axis(0.0))
    with pytest.raises(jaxsusp.ConfigError) as exc:
        jaxsusp.load(p)
    msg = str(exc.value)
    assert str(p) in msg and "singular at design" in msg and "'L.lca'" in msg, msg
    assert f"below {SINGULAR_M:g} m" in msg and "pivot axis" in msg, msg


def test_ball_joint_near_its_arms_pivot_axis_is_warned(tmp_path):
    p = variant(tmp_path, _on_pivot_axis(10.0))
    with pytest.warns(PlausibilityWarning) as rec:
        jaxsusp.load(p, mode="kinematic")
    (msg,) = plausibility(rec)
    assert "nearly singular at design" in msg and "0.0024 m" in msg, msg
    assert f"below {NEAR_SINGULAR_M:g} m" in msg and "'L.lca'" in msg, msg


# --------------------------------------------------------------------------- results (no sweep)


def _result(model, n=3, move=None, force=3000.0, force_mode=0.0, converged=True):
    """A stand-in for a SweepResult: `n` steps at design, body poses moved by `move`
    (``{body: (dp_mm, R)}`` at the last step), wheel loads `force`."""
    p = np.repeat(np.asarray(model.design_poses().p)[None], n, 0)
    R = np.repeat(np.asarray(model.design_poses().R)[None], n, 0)
    for body, (dp, rot) in (move or {}).items():
        b = model.body(body)
        p[-1, b] += np.asarray(dp) * 1e-3
        R[-1, b] = rot
    fz = np.broadcast_to(np.asarray(force, float), (n, 2)).copy()
    ok = np.broadcast_to(np.asarray(converged), (n,))
    states = types.SimpleNamespace(
        poses=jax.vmap(lambda p, R: Poses(p=p, R=R))(jnp.asarray(p), jnp.asarray(R)),
        vertical_force=fz,
        drivers=types.SimpleNamespace(force_mode=np.full((n, 2), force_mode)),
    )
    return types.SimpleNamespace(converged=ok, states=states)


def _rot_x(deg):
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


@pytest.fixture(scope="module")
def dw():
    return jaxsusp.load(CONFIGS / "double_wishbone.toml")


def _warnings(model, res):
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        check_results(model, "load case 'bump'", res)
    return plausibility(rec)


def test_results_at_design_trigger_nothing(dw):
    assert _warnings(dw, _result(dw)) == []


def test_negative_wheel_load_is_warned(dw):
    msgs = _warnings(dw, _result(dw, force=[[3000.0, 3000.0], [-26000.0, 3000.0], [0.0, 1.0]]))
    assert msgs == [
        "load case 'bump', step 2 of 3: the left wheel load is -26000 N, below zero (the wheel "
        "is held at its travel: the tyre would lift off there, the rig pulls it down)"
    ], msgs
    msgs = _warnings(dw, _result(dw, force=-5.0, force_mode=1.0))
    assert len(msgs) == 2 and "the load case prescribes it" in msgs[1], msgs
    # A step that did not converge is not checked.
    res = _result(dw, force=[[3000.0, 3000.0], [-26000.0, 3000.0], [3000.0, 3000.0]])
    res.converged = np.array([True, False, True])
    assert _warnings(dw, res) == []


def test_no_lift_off_warning_without_spring_preload(tmp_path):
    model = jaxsusp.load(variant(tmp_path, ("preload = 7200.0", "preload = 0.0")))
    assert _warnings(model, _result(model, force=-100.0)) == []


def test_stop_past_its_table_and_bushing_travel_are_warned(dw):
    # The lower arm 60 mm up at the last step (its bushings stretched with it): the bump stop
    # (clearance 28 mm along the spring line, table to 20 mm) is driven past its table.
    msgs = _warnings(dw, _result(dw, move={"L.lca": ((0.0, 0.0, 60.0), np.eye(3))}))
    stop = [m for m in msgs if "stop" in m]
    assert len(stop) == 1 and stop[0].startswith("load case 'bump', step 3 of 3: bump stop"), msgs
    assert "'L.bump_stop'" in stop[0] and "past its table's last point (20 mm" in stop[0], stop
    travel = [m for m in msgs if "translation" in m]
    assert {m.split("'")[3] for m in travel} == {"L.lca_front", "L.lca_rear"}, msgs
    assert all(f"more than {BUSHING_TRAVEL_MM:g} mm" in m and "60 mm" in m for m in travel)


def test_bushing_rotations_are_not_limited(dw):
    # The upper arm turned 40 deg about its pivot axis (x) at its pivots: no warning (arms
    # turn in their bushings; only tables limit a rotation).
    c = 0.5 * (np.array([-120.0, -420.0, 545.0]) + np.array([130.0, -430.0, 550.0]))
    outer = np.array([25.0, -685.0, 520.0])
    R = _rot_x(40.0)
    move = {"L.uca": (R @ (outer - c) + c - outer, R)}
    msgs = _warnings(dw, _result(dw, move=move))
    assert all("'L.uca_" not in m for m in msgs), msgs


def test_bushing_past_its_table_is_warned(tmp_path):
    table = "\ncurve_x = [[-1.0, -3000.0], [0.0, 0.0], [1.0, 3000.0]]"
    torsional = "torsional = [40000.0, 40000.0, 1500.0]"
    text = DW.replace(torsional, torsional + table, 1)
    model = jaxsusp.load(variant(tmp_path, text=text))
    # The lower arm 2 mm up: its front bushing (local x up) deflects 2 mm in x, its table
    # ends at 1 mm.
    msgs = _warnings(model, _result(model, move={"L.lca": ((0.0, 0.0, 2.0), np.eye(3))}))
    assert msgs == [
        "load case 'bump', step 3 of 3: bushing 'L.lca_front' deflects 2 mm in x, beyond its "
        "table (-1 .. 1 mm; extrapolated linearly)"
    ], msgs


# --------------------------------------------------------------------------- slow: sweeps

STEPS = 5


@pytest.mark.slow
def test_travel_past_the_stops_warns_lift_off_and_tables(dw):
    case = jaxsusp.loadcase("far_travel", "parallel_travel", -120.0, 120.0, STEPS)
    with pytest.warns(PlausibilityWarning) as rec:
        res = jaxsusp.run(dw, case)
    assert bool(np.all(np.asarray(res.converged)))
    msgs = plausibility(rec)
    lift = [m for m in msgs if "wheel load" in m]
    assert len(lift) == 2 and all(m.startswith("load case 'far_travel', step 1 of 5") for m in lift)
    fz = np.asarray(res.states.vertical_force)[0]
    assert fz[0] < 0 and f"left wheel load is {fz[0]:.5g} N" in lift[0], (fz, lift)
    stop = [m for m in msgs if "bump stop" in m]
    assert len(stop) == 2 and all("step 5 of 5" in m and "past its table" in m for m in stop)
    # jaxsusp.sweep checks its results the same way.
    with pytest.warns(PlausibilityWarning) as rec:
        jaxsusp.sweep(dw, np.linspace(-120.0, 120.0, STEPS), name="far sweep")
    msgs = plausibility(rec)
    assert any(m.startswith("far sweep, step 5 of 5") and "bump stop" in m for m in msgs), msgs


@pytest.mark.slow
def test_stiff_bushings_failure_says_the_geometry_assembles(tmp_path):
    # Bushings of 3e13 N/m: the elastic solve is refused (more than float64 resolves), the
    # kinematic axle assembles at the same step: the message must not blame the geometry.
    text = DW
    for old in ("[3000.0, 3000.0, 800.0]", "[1200.0, 1200.0, 400.0]", "[2500.0, 2500.0, 600.0]"):
        text = text.replace(old, "[3e10, 3e10, 3e10]")
    stiff = jaxsusp.load(variant(tmp_path, text=text))
    case = jaxsusp.loadcase("travel", "parallel_travel", -50.0, 50.0, STEPS)
    with pytest.raises(jaxsusp.EquilibriumError) as exc:
        jaxsusp.run(stiff, case)
    msg = str(exc.value)
    assert "load case 'travel', step 1 of 5" in msg, msg
    assert "the kinematic axle (every bushing a joint) assembles at this step" in msg, msg
    assert "geometry is reachable" in msg and "stiff bushings" in msg, msg
    assert "'L.lca_front' (3e+13 N/m)" in msg and "rigid = true" in msg, msg
    assert "may not assemble" not in msg and "does not assemble" not in msg, msg


@pytest.mark.slow
def test_failure_where_the_geometry_does_not_assemble_says_so(tmp_path):
    # An upper arm 15 mm long cannot follow 50 mm of rebound: the kinematic axle does not
    # assemble there (the elastic one converges with centimetres of bushing deflection).
    short = variant(
        tmp_path,
        ("uca_front = [-120.0, -420.0, 545.0]", "uca_front = [-120.0, -670.0, 520.0]"),
        ("uca_rear = [130.0, -430.0, 550.0]", "uca_rear = [130.0, -670.0, 520.0]"),
    )
    model = jaxsusp.load(short)
    case = jaxsusp.loadcase("travel", "parallel_travel", -50.0, 50.0, STEPS)
    drivers, loads, base = case.arrays()
    first = jax.tree_util.tree_map(lambda x: x[0], (drivers, loads))
    msg = explain_failure(model, *first, base)
    assert msg is not None and "does not assemble at this step either" in msg, msg
    assert "largest joint violation" in msg and "hardpoints" in msg, msg
    assert explain_failure(jaxsusp.load(short, mode="kinematic"), *first, base) is None
