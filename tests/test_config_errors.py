"""Invalid configs give one clear message naming the file and the key; the CLI exits 2."""

import subprocess
import sys

import pytest

import jaxsusp
from conftest import CONFIGS, ROOT
from helpers import run_cli

DW = (CONFIGS / "double_wishbone.toml").read_text()


def variant(tmp_path, old, new, name="bad.toml"):
    assert old in DW, old
    p = tmp_path / name
    p.write_text(DW.replace(old, new, 1))
    return p


CASES = [
    # (old text, new text, words the message must contain)
    ("[wheel]\n", "[wheel]\ntoe_angle = 0.1\n", ["[wheel]", "toe_angle", "unknown key"]),
    ('frame = "adams"', 'frame = "adams"\nmodel = "x"', ["model", "unknown key"]),
    (
        "stiffness = [3000.0, 3000.0, 800.0]",
        "stiffnes = [3000.0, 3000.0, 800.0]",
        ["[bushings.lca_front]", "stiffnes", "did you mean 'stiffness'"],
    ),
    ("uca_outer = [25.0, -685.0, 520.0]\n", "", ["[hardpoints]", "uca_outer", "missing"]),
    ("rate = 95.0", "rate = -95.0", ["[spring]", "rate", "positive"]),
    ("rate = 95.0", "rate = nan", ["[spring]", "rate", "finite"]),
    (
        "stiffness = [1200.0, 1200.0, 400.0]",
        "stiffness = [1200.0, -1.0, 400.0]",
        ["[bushings.lca_rear]", "stiffness", "positive"],
    ),
    ("torsion_bar_rate = 2000.0", "torsion_bar_rate = inf", ["[steering]", "torsion_bar_rate"]),
    (
        "uca_outer = [25.0, -685.0, 520.0]",
        "uca_outer = [0.0, -750.0, 150.0]",
        ["[hardpoints]", "lca_outer", "uca_outer", "coincide"],
    ),
    (
        "wheel_center = [0.0, -790.0, 313.6]",
        "wheel_center = [0.0, 790.0, 313.6]",
        ["[hardpoints]", "wheel_center", "y < 0"],
    ),
    (
        'template = "double_wishbone"',
        'template = "double_whishbone"',
        ["template", "expected one of"],
    ),
    (
        "lca_front = [-200.0, -350.0, 170.0]",
        "lca_front = [-200.0, -350.0]",
        ["[hardpoints]", "lca_front", "3 numbers"],
    ),
    (
        "[spring]\nrate = 95.0",
        "[spring]\nrate = 95.0\nfree_length = 400.0",
        ["[spring]", "exactly one of preload"],
    ),
    ("boost = [[0.0, 0.0],", "boost = [[0.5, 0.0],", ["[steering]", "boost", "first row"]),
    (
        "curve = [[0.0, 0.0], [5.0, 400.0]",
        "curve = [[0.0, 0.0], [0.0, 400.0]",
        ["[bump_stop]", "curve", "strictly increasing"],
    ),
    ("[arb]\nrate = 15000.0", "[arb]\nrate = 15000.0\nlength = 3", ["[arb]", "length"]),
    # Bushing frames: x_axis / x_point (one of them, off the axis, a hardpoint of the corner).
    (
        "[bushings.lca_rear]\n",
        '[bushings.lca_rear]\nx_axis = [0.0, 0.0, 1.0]\nx_point = "lca_outer"\n',
        ["[bushings.lca_rear]", "x_point", "not both"],
    ),
    (
        "[bushings.lca_rear]\n",
        '[bushings.lca_rear]\nx_point = "lca_outr"\n',
        ["[bushings.lca_rear]", "x_point", "unknown hardpoint 'lca_outr'", "lca_outer"],
    ),
    (
        "[bushings.lca_rear]\n",
        '[bushings.lca_rear]\nx_point = "lca_front"\n',
        ["[bushings.lca_rear]", "x_point", "deg from the bushing's axis", "at least 10 deg"],
    ),
    (
        "[bushings.lca_rear]\n",
        "[bushings.lca_rear]\nx_axis = [0.0, 0.0, 0.0]\n",
        ["[bushings.lca_rear]", "x_axis", "zero vector"],
    ),
    (
        "stiffness = [1200.0, 1200.0, 400.0]",
        "axis = [1.0, 0.0, 1.0]\nstiffness = [1200.0, 900.0, 400.0]",
        ["[bushings.lca_rear]", "radial rates differ", "45.0 deg from vertical", "x_axis"],
    ),
]


@pytest.mark.parametrize("old,new,words", CASES)
def test_load_reports_file_and_key(tmp_path, old, new, words):
    path = variant(tmp_path, old, new)
    with pytest.raises(jaxsusp.ConfigError) as info:
        jaxsusp.load(path)
    msg = str(info.value)
    assert str(path) in msg
    for w in words:
        assert w in msg, (w, msg)
    assert "\n" not in msg


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(jaxsusp.ConfigError, match="no such file"):
        jaxsusp.load(tmp_path / "nope.toml")
    p = tmp_path / "broken.toml"
    p.write_text("template = \n")
    with pytest.raises(jaxsusp.ConfigError, match="not valid TOML"):
        jaxsusp.load(p)


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "jaxsusp.sweep", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=900,
    )


def test_cli_config_error_exit_code_2(tmp_path):
    # The sweep command's subprocess smoke test: the real entry point, a bad config.
    path = variant(tmp_path, "rate = 95.0", "rate = -95.0")
    r = _cli(path)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert str(path) in r.stderr and "[spring] rate" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_cli_axle_that_cannot_assemble(tmp_path):
    # An upper arm only 15 mm long (in the front view) cannot follow 50 mm of bump. In
    # kinematic mode (rigid joints) the axle cannot assemble there; in elastokinematic mode
    # the bushings would absorb it with centimetres of deflection and huge forces.
    text = DW.replace("uca_front = [-120.0, -420.0, 545.0]", "uca_front = [-120.0, -670.0, 520.0]")
    text = text.replace("uca_rear = [130.0, -430.0, 550.0]", "uca_rear = [130.0, -670.0, 520.0]")
    path = tmp_path / "short_arm.toml"
    path.write_text(text)
    out = tmp_path / "out"
    r = run_cli("sweep", path, "--steps", "6", "--mode", "kinematic", "--out", out)
    assert r.returncode == 2, r.stdout + r.stderr
    # The failed case left nothing that looks like a result, and the bar did not count it.
    assert not any(out.iterdir()), sorted(out.iterdir())
    assert "] 0/" in r.stdout and "] 6/" not in r.stdout and "  failed" in r.stdout, r.stdout
    assert "Traceback" not in r.stderr
    err = r.stderr.strip()
    assert len(err.splitlines()) == 1, err
    assert str(path) in err and "did not converge" in err
    assert "step 1 of 6" in err and "(-50, -50) mm" in err, err
    assert "largest joint violation" in err and "hardpoints" in err, err
