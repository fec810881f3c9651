"""[[loadcase]] tables: parsing, clear errors, and the sweep CLI's files."""

import csv
import json

import numpy as np
import pytest

import jaxsusp
from conftest import CONFIGS, ROOT
from helpers import run_cli

DW = (CONFIGS / "double_wishbone.toml").read_text()

GOOD = """
[[loadcase]]
name = "bump"
type = "parallel_travel"
range = [-40.0, 60.0]
steps = 11

[[loadcase]]
name = "brake_in_roll"
type = "braking"
side = "left"
range = [0.0, 3000.0]
steps = 7
wheel_travel = [30.0, -30.0]
rack_travel = 2.0

[loadcase.loads]
contact_force_left = [0.0, 1500.0, 0.0]
center_moment_right = [0.0, 0.0, 20000.0]
"""


def _write(tmp_path, extra, name="lc.toml"):
    p = tmp_path / name
    p.write_text(DW + extra)
    return p


def test_parse_loadcases_and_arrays(tmp_path):
    cases = jaxsusp.load_loadcases(_write(tmp_path, GOOD))
    assert [c.name for c in cases] == ["bump", "brake_in_roll"]
    bump, brake = cases
    assert bump.n == 11 and bump.values[0] == -40.0 and bump.values[-1] == 60.0
    drivers, loads, base = brake.arrays()
    # Braking at a set roll position with a constant lateral force: drivers hold the wheel
    # travel and the rack; wheels carry their load (force mode); the braking force is swept.
    np.testing.assert_allclose(np.asarray(drivers.wheel_travel), [[30.0, -30.0]] * 7)
    np.testing.assert_allclose(np.asarray(drivers.steer), 2.0)
    assert float(drivers.steer_mode[0]) == 1.0  # rack held
    np.testing.assert_allclose(np.asarray(drivers.force_mode), 1.0)
    np.testing.assert_allclose(np.asarray(loads.contact_force[:, 0, 0]), np.linspace(0, 3000, 7))
    np.testing.assert_allclose(np.asarray(loads.contact_force[:, 0, 1]), 1500.0)
    np.testing.assert_allclose(np.asarray(loads.contact_force[:, 1]), 0.0)
    np.testing.assert_allclose(np.asarray(loads.center_moment[:, 1, 2]), 20000.0)
    np.testing.assert_allclose(np.asarray(base.contact_force), [[0, 1500, 0], [0, 0, 0]])
    # No [[loadcase]]: the standard suite.
    names = [c.name for c in jaxsusp.load_loadcases(CONFIGS / "double_wishbone.toml")]
    assert names[:3] == ["parallel_travel", "opposite_travel", "roll_vertical_force"]


BAD = [
    ('name = "a"\ntype = "bumpy"\nrange = [0.0, 1.0]', ["'a'", "type", "parallel_travel"]),
    ('name = "a"\ntype = "braking"\nrange = [5.0, 5.0]', ["'a'", "range", "equal"]),
    ('name = "a"\ntype = "braking"\nrange = [0.0, 5.0]\nsteps = 1', ["steps", "integer >= 2"]),
    ('name = "a"\ntype = "braking"', ["range", "missing"]),
    ('name = "a"\ntype = "braking"\nrange = [0.0, 1.0]\nforce = 3', ["force", "unknown key"]),
    (
        'name = "a"\ntype = "parallel_travel"\nrange = [0.0, 1.0]\nside = "left"',
        ["side", "both wheels"],
    ),
    (
        'name = "a"\ntype = "steering"\nrange = [0.0, 1.0]\nrack_travel = 1.0',
        ["steering case", "input"],
    ),
    (
        'name = "a"\ntype = "braking"\nrange = [0.0, 1.0]\nrack_travel = 1.0\n'
        "steering_wheel_angle = 2.0",
        ["either rack_travel or steering_wheel_angle"],
    ),
    (
        'name = "a"\ntype = "vertical_force"\nrange = [0.0, 1.0]\nwheels = "height"',
        ["wheels", "frees the wheels"],
    ),
    (
        'name = "a"\ntype = "braking"\nrange = [0.0, 1.0]\n[loadcase.loads]\n'
        "contact_force_middle = [1.0, 0.0, 0.0]",
        ["loads", "contact_force_middle", "unknown key"],
    ),
    ('name = "a b"\ntype = "braking"\nrange = [0.0, 1.0]', ["name", "file name"]),
    (
        'name = "a"\ntype = "braking"\nrange = [0.0, 1.0]\nside = "opposed"',
        ["side", "'opposed' is for lateral and aligning_torque", "not braking"],
    ),
]


def test_opposed_loads(tmp_path):
    # The rig's opposed tests: the right wheel gets the opposite of the left one's load.
    body = (
        '\n[[loadcase]]\nname = "lat"\ntype = "lateral"\nside = "opposed"\nrange = [0.0, 2000.0]'
        '\nsteps = 3\n[[loadcase]]\nname = "mz"\ntype = "aligning_torque"\nside = "opposed"'
        "\nrange = [-50.0, 50.0]\nsteps = 3\n"
    )
    lat, mz = jaxsusp.load_loadcases(_write(tmp_path, body))
    _, loads, _ = lat.arrays()
    np.testing.assert_allclose(
        np.asarray(loads.contact_force[:, :, 1]), [[0, 0], [1e3, -1e3], [2e3, -2e3]]
    )
    _, loads, _ = mz.arrays()
    np.testing.assert_allclose(
        np.asarray(loads.center_moment[:, :, 2]), [[-5e4, 5e4], [0, 0], [5e4, -5e4]]
    )
    assert lat.input_label == "opposed lateral force, left +y [N]"
    with pytest.raises(ValueError, match="'opposed' is for lateral and aligning_torque"):
        jaxsusp.loadcase("b", "braking", 0.0, 1.0, 3, side="opposed")
    names = [c.name for c in jaxsusp.default_loadcases()]
    assert {"lateral_opposed", "aligning_torque_opposed", "lateral_parallel", "braking"} <= set(
        names
    )


@pytest.mark.parametrize("body,words", BAD)
def test_bad_loadcase_is_named(tmp_path, body, words):
    path = _write(tmp_path, "\n[[loadcase]]\n" + body + "\n")
    for loader in (jaxsusp.load_loadcases, jaxsusp.load):
        with pytest.raises(jaxsusp.ConfigError) as info:
            loader(path)
        msg = str(info.value)
        assert str(path) in msg and "[[loadcase]]" in msg
        for w in words:
            assert w in msg, (w, msg)


def test_duplicate_names(tmp_path):
    one = '\n[[loadcase]]\nname = "a"\ntype = "braking"\nrange = [0.0, 1.0]\n'
    with pytest.raises(jaxsusp.ConfigError, match="duplicate load case name 'a'"):
        jaxsusp.load_loadcases(_write(tmp_path, one + one))


def _cli(*args, cwd=ROOT):
    return run_cli("sweep", *args, cwd=cwd)


def test_cli_unknown_loadcase(tmp_path):
    r = _cli(CONFIGS / "double_wishbone.toml", "--loadcase", "braking_right", "--out", tmp_path)
    assert r.returncode == 2
    err = r.stderr.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "no load case named 'braking_right'" in err and "braking_left" in err


@pytest.mark.slow
def test_cli_writes_csv_compliance_plots_and_resumes(tmp_path):
    out = tmp_path / "out"
    r = _cli(CONFIGS / "double_wishbone.toml", "--loadcase", "braking_left", "--out", out)
    assert r.returncode == 0, r.stderr
    assert "eq. 10 rack force within" in r.stdout
    for f in ("braking_left.csv", "braking_left.png", "braking_left_eq10_15.png"):
        assert (out / f).stat().st_size > 0, f
    C = np.load(out / "braking_left_compliance.npy")
    assert C.shape == (21, 18, 18)
    with open(out / "braking_left.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 21
    cols = rows[0].keys()
    for c in (
        "braking_force_N_input",
        "left_r_k_mm",
        "right_r_e_mm",
        "left_c66_deg_per_kNm",
        "left_bump_steer_deg_per_mm",
        "rack_force_N",
        "axle_roll_center_height_mm",
        "eq10_rack_force_change_N",
        "held_rack_force_change_N",
        "sim_rz_change_deg",
    ):
        assert c in cols, c
    # Every column except the step names its unit.
    units = ("_mm", "_deg", "_N", "_pct", "_Nm", "_kN", "_kNm", "_input")
    assert all(any(u in c for u in units) for c in cols if c != "step"), cols
    # One sign for every rack force in the file: the held rack's force change (eq. 10 and
    # simulated) goes the way of the case's own rack force, held by the steering's torsion
    # bar (softer, so somewhat less).
    col = lambda k: np.array([float(r[k]) for r in rows])  # noqa: E731
    held, own = col("held_rack_force_change_N"), col("rack_force_N") - col("rack_force_N")[0]
    assert abs(own[-1]) > 50 and 0.5 < own[-1] / held[-1] < 1.2, (own[-1], held[-1])
    assert np.max(np.abs(col("eq10_rack_force_change_N") - held)) < 0.01 * np.ptp(held)
    # The compliance matrix in the file is the one of the sweep's step (SI): c6,6.
    c66 = np.array([float(r["left_c66_deg_per_kNm"]) for r in rows])
    np.testing.assert_allclose(np.degrees(C[:, 5, 5]) * 1e3, c66, rtol=1e-8)
    manifest = json.loads((out / "braking_left.json").read_text())
    assert manifest["type"] == "braking" and len(manifest["values"]) == 21
    # --resume skips what is done; the files are not rewritten.
    mtime = (out / "braking_left.csv").stat().st_mtime_ns
    r = _cli(
        CONFIGS / "double_wishbone.toml", "--loadcase", "braking_left", "--out", out, "--resume"
    )
    assert r.returncode == 0 and "skipped (--resume)" in r.stdout
    assert (out / "braking_left.csv").stat().st_mtime_ns == mtime
