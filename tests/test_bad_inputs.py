"""A new user's first hour: every bad input gives one clear line, never a traceback.

The corpus: the shipped configs mutated (wrong types, missing tables and keys, bad units,
NaN/inf, negative rates, wrong array lengths, unknown templates, duplicated keys, bad
``[[loadcase]]`` and ``[optimize]`` tables), files of the wrong encoding or kind, every
command's arguments and output folders, and the arguments of the Python API. Each case checks
the one message (the file or argument named, and what was wrong), the exception type or the
exit code 2, and that no traceback is printed. Nothing here compiles a sweep: every input is
refused before any solve.
"""

import importlib
import os
import pickle

import numpy as np
import pytest

import jaxsusp
from conftest import CONFIGS, ROOT

TEXT = {n: (CONFIGS / f"{n}.toml").read_text() for n in ("double_wishbone", "macpherson")}
TEXT["multilink_front"] = (CONFIGS / "multilink_front.toml").read_text()
DW, ML = TEXT["double_wishbone"], TEXT["multilink_front"]
CHRONO = ROOT / "data" / "chrono" / "generic_suspension_DoubleWishbone.json"
ROOT_USER = hasattr(os, "geteuid") and os.geteuid() == 0


def mutated(tmp_path, config, old, new, name="bad.toml"):
    text = TEXT[config]
    assert old in text, old
    p = tmp_path / name
    p.write_text(text.replace(old, new, 1))
    return p


def check_message(msg: str, words):
    assert "Traceback" not in msg, msg
    assert len(msg.strip().splitlines()) == 1, msg
    for w in words:
        assert w in msg, (w, msg)


def run_cli(capsys, command, *args):
    """A command's ``main(argv)`` in this process: (exit code, stdout, stderr)."""
    from jaxsusp import cli

    try:
        code = cli.command(command)([str(a) for a in args])
    except SystemExit as exc:  # argparse
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def check_cli(code, out, err, words, argparse=False):
    """Exit code 2, no traceback, and the message: one ``error: ...`` line (argparse prints
    its usage first, then one ``prog: error: ...`` line)."""
    assert code == 2, (code, out, err)
    assert "Traceback" not in out + err, err
    lines = err.strip().splitlines()
    if argparse:
        assert lines and "error:" in lines[-1], err
        msg = lines[-1]
    else:
        assert len(lines) == 1 and lines[0].startswith("error: "), err
        msg = lines[0]
    for w in words:
        assert w in msg, (w, msg)


# --------------------------------------------------------------------------- configs

CONFIG_CASES = [
    # (config, old text, new text, words of the message)
    ("double_wishbone", 'template = "double_wishbone"', "template = 3", ["template", "string"]),
    ("double_wishbone", 'template = "double_wishbone"\n', "", ["template", "missing"]),
    (
        "double_wishbone",
        'template = "double_wishbone"',
        'template = "wishbone"',
        ["template", "expected one of", "'wishbone'"],
    ),
    ("double_wishbone", 'frame = "adams"', 'frame = "sae"', ["frame", "'adams', 'iso'"]),
    ("double_wishbone", 'mode = "elastokinematic"', 'mode = "elastic"', ["mode", "'kinematic'"]),
    ("double_wishbone", 'mode = "elastokinematic"', "mode = true", ["mode", "string"]),
    ("double_wishbone", 'name = "Mid-size car double wishbone front axle"', "name = 5", ["name"]),
    (
        "double_wishbone",
        "loaded_radius = 313.6",
        "loaded_radius = -313.6",
        ["[wheel] loaded_radius", "positive"],
    ),
    (
        "double_wishbone",
        "loaded_radius = 313.6",
        'loaded_radius = "313.6 mm"',
        ["[wheel] loaded_radius", "expected a number", "313.6 mm"],
    ),
    ("double_wishbone", "loaded_radius = 313.6", "loaded_radius = 0.0", ["positive"]),
    (
        "double_wishbone",
        "[wheel]",
        '[vehicle]\naxle = "middle"\n\n[wheel]',
        ["[vehicle] axle", "'front', 'rear'", "'middle'"],
    ),
    (
        "double_wishbone",
        "[wheel]",
        "[vehicle]\naxel = 'rear'\n\n[wheel]",
        ["[vehicle] axel", "did you mean 'axle'"],
    ),
    (
        "double_wishbone",
        "[wheel]",
        "[vehicle]\nbrake_front = 1.5\n\n[wheel]",
        ["[vehicle] brake_front", "between 0 and 1", "1.5"],
    ),
    (
        "double_wishbone",
        "[wheel]",
        "[vehicle]\nwheelbase = -2700.0\n\n[wheel]",
        ["[vehicle] wheelbase", "positive"],
    ),
    ("double_wishbone", "loaded_radius = 313.6\n", "", ["[wheel] loaded_radius", "missing"]),
    ("double_wishbone", "toe = 0.1", "toe = nan", ["[wheel] toe", "finite"]),
    ("double_wishbone", "toe = 0.1", "toe = 1e400", ["[wheel] toe", "finite"]),
    ("double_wishbone", "camber = -0.8", "camber = inf", ["[wheel] camber", "finite"]),
    ("double_wishbone", "camber = -0.8", "camber = [-0.8]", ["[wheel] camber", "a number"]),
    ("double_wishbone", "camber = -0.8", "camber = true", ["[wheel] camber", "a number"]),
    ("double_wishbone", "[wheel]\n", "[wheels]\n", ["wheels", "did you mean 'wheel'"]),
    (
        "double_wishbone",
        "[spring]\nrate = 95.0",
        "[springs]\nrate = 95.0",
        ["springs", "did you mean 'spring'"],
    ),
    ("double_wishbone", "[steering]\n", "[steer]\n", ["steer", "did you mean 'steering'"]),
    ("double_wishbone", "[hardpoints]", "hardpoints = 5\n[hardpointz]", ["hardpointz"]),
    (
        "double_wishbone",
        "lca_front = [-200.0, -350.0, 170.0]",
        "lca_front = [-200.0, -350.0, 170.0, 1.0]",
        ["[hardpoints] lca_front", "3 numbers"],
    ),
    (
        "double_wishbone",
        "lca_front = [-200.0, -350.0, 170.0]",
        'lca_front = "-200, -350, 170"',
        ["[hardpoints] lca_front", "3 numbers"],
    ),
    (
        "double_wishbone",
        "lca_front = [-200.0, -350.0, 170.0]",
        'lca_front = [-200.0, "a", 170.0]',
        ["[hardpoints] lca_front", "expected a number"],
    ),
    (
        "double_wishbone",
        "lca_front = [-200.0, -350.0, 170.0]",
        "lca_front = [-200.0, nan, 170.0]",
        ["[hardpoints] lca_front", "finite"],
    ),
    (
        "double_wishbone",
        "lca_front = [-200.0, -350.0, 170.0]",
        "lca_front = [-200.0, -inf, 170.0]",
        ["[hardpoints] lca_front", "finite"],
    ),
    (
        "double_wishbone",
        "lca_front = [-200.0, -350.0, 170.0]",
        "lca_front = []",
        ["[hardpoints] lca_front", "3 numbers"],
    ),
    (
        "double_wishbone",
        "lca_front = [-200.0, -350.0, 170.0]",
        "lca_front = [[-200.0, -350.0, 170.0]]",
        ["[hardpoints] lca_front", "3 numbers"],
    ),
    (
        "double_wishbone",
        "lca_front = [-200.0, -350.0, 170.0]",
        "lca_frontt = [-200.0, -350.0, 170.0]",
        ["lca_frontt", "did you mean 'lca_front'"],
    ),
    (
        "double_wishbone",
        "lca_front = [-200.0, -350.0, 170.0]",
        "lca_front = [-200.0, -350.0, 170.0]\nlca_front = [-200.0, -350.0, 171.0]",
        ["not valid TOML", "line 27"],
    ),
    (
        "double_wishbone",
        "lca_rear = [150.0, -370.0, 175.0]",
        "lca_rear = [-200.0, -350.0, 170.0]",
        ["lca_front and lca_rear coincide"],
    ),
    (
        "double_wishbone",
        "spring_upper = [10.0, -535.0, 560.0]",
        "spring_upper = [0.0, -570.0, 180.0]",
        ["spring_lower and spring_upper coincide"],
    ),
    (
        "double_wishbone",
        'frame = "adams"',
        'frame = "iso"',
        ["wheel_center", "y < 0", "frame"],
    ),
    (
        "double_wishbone",
        "stiffness = [3000.0, 3000.0, 800.0]",
        "stiffness = [3000.0, 3000.0]",
        ["[bushings.lca_front] stiffness", "3 numbers"],
    ),
    (
        "double_wishbone",
        "stiffness = [3000.0, 3000.0, 800.0]",
        "stiffness = [3000.0, 3000.0, 0.0]",
        ["[bushings.lca_front] stiffness", "positive"],
    ),
    (
        "double_wishbone",
        "stiffness = [3000.0, 3000.0, 800.0]",
        "stiffness = 3000.0",
        ["[bushings.lca_front] stiffness", "3 numbers"],
    ),
    (
        "double_wishbone",
        "stiffness = [3000.0, 3000.0, 800.0]",
        "stiffness = [3000.0, 3000.0, nan]",
        ["[bushings.lca_front] stiffness", "finite"],
    ),
    (
        "double_wishbone",
        "torsional = [40000.0, 40000.0, 1500.0]",
        "torsional = [40000.0, -40000.0, 1500.0]",
        ["[bushings.lca_front] torsional", ">= 0"],
    ),
    (
        "double_wishbone",
        "torsional = [40000.0, 40000.0, 1500.0]",
        "torsion = [40000.0, 40000.0, 1500.0]",
        ["torsion", "did you mean 'torsional'"],
    ),
    ("double_wishbone", "[bushings.lca_front]", "[bushings.lca_middle]", ["lca_middle", "unknown"]),
    ("double_wishbone", "[bushings.lca_front]", "bushings = [1, 2]\n[bushings_lca]", ["bushings"]),
    ("double_wishbone", "rate = 95.0", "rate = 0.0", ["[spring] rate", "positive"]),
    ("double_wishbone", "rate = 95.0", 'rate = "95 N/mm"', ["[spring] rate", "a number"]),
    ("double_wishbone", "rate = 95.0          # N/mm at the spring\n", "", ["[spring] rate"]),
    ("double_wishbone", "preload = 7200.0", "preload = -inf", ["[spring] preload", "finite"]),
    ("double_wishbone", "preload = 7200.0", "preload = [7200.0]", ["[spring] preload"]),
    ("double_wishbone", "clearance = 28.0", "clearance = -28.0", ["[bump_stop] clearance"]),
    ("double_wishbone", "clearance = 28.0", "clearance = nan", ["[bump_stop] clearance"]),
    (
        "double_wishbone",
        "curve = [[0.0, 0.0], [5.0, 400.0]",
        "curve = [[0.0, 0.0, 1.0], [5.0, 400.0]",
        ["[bump_stop] curve", ">= 2 rows"],
    ),
    (
        "double_wishbone",
        "curve = [[0.0, 0.0], [5.0, 400.0], [10.0, 1500.0], [15.0, 4500.0], [20.0, 11000.0]]",
        "curve = [[0.0, 0.0]]",
        ["[bump_stop] curve", ">= 2 rows"],
    ),
    (
        "double_wishbone",
        "curve = [[0.0, 0.0], [5.0, 400.0], [10.0, 1500.0], [15.0, 4500.0], [20.0, 11000.0]]",
        "curve = 5.0",
        ["[bump_stop] curve"],
    ),
    (
        "double_wishbone",
        "smoothing = 2.0\n\n[rebound",
        "smoothing = -2.0\n\n[rebound",
        ["[bump_stop] smoothing", ">= 0"],
    ),
    ("double_wishbone", "rate = 1500.0", "rate = -1500.0", ["[rebound_stop] rate", "positive"]),
    ("double_wishbone", "pinion_ratio = 50.0", "pinion_ratio = 0.0", ["[steering] pinion_ratio"]),
    ("double_wishbone", "pinion_ratio = 50.0", 'pinion_ratio = "50"', ["pinion_ratio", "number"]),
    (
        "double_wishbone",
        "hardy_disc_rate = 25000.0",
        "hardy_disc_rate = -1.0",
        ["[steering] hardy_disc_rate", "positive"],
    ),
    (
        "double_wishbone",
        "boost = [[0.0, 0.0], [1.0, 0.3]",
        "boost = [[0.0, 0.0], [0.0, 0.3]",
        ["[steering] boost", "strictly increasing"],
    ),
    (
        "double_wishbone",
        "boost = [[0.0, 0.0], [1.0, 0.3], [2.0, 1.5], [3.0, 4.5], [4.0, 9.0], [6.0, 22.0]]",
        'boost = "highway"',
        ["[steering] boost"],
    ),
    ("double_wishbone", "rate = 15000.0", "rate = -15000.0", ["[arb] rate", "positive"]),
    (
        "double_wishbone",
        "rate = 15000.0",
        "rate = 15000.0\nrate = 16000.0",
        ["not valid TOML", "Cannot overwrite"],
    ),
    ("double_wishbone", "[arb]\n", "[arb]\n[arb]\n", ["not valid TOML", "twice"]),
    ("double_wishbone", "[wheel]\n", "[hardpoints]\n[wheel]\n", ["not valid TOML", "twice"]),
    ("double_wishbone", "toe = 0.1", "toe = 0.1\ntoe = 0.2", ["not valid TOML", "line 23"]),
    ("double_wishbone", "toe = 0.1", "toe = 0.1,", ["not valid TOML", "line 22"]),
    ("double_wishbone", "toe = 0.1", "toe 0.1", ["not valid TOML", "'='"]),
    ("double_wishbone", "[arb]\n", "[arb\n", ["not valid TOML", "']'"]),
    ("macpherson", 'template = "macpherson"', 'template = "mcpherson"', ["did you mean"]),
    ("macpherson", "strut_upper = [40.0, -610.0, 780.0]\n", "", ["strut_upper", "missing"]),
    (
        "macpherson",
        "strut_lower = [12.0, -690.0, 420.0]",
        "strut_lower = [12.0, -690.0]",
        ["[hardpoints] strut_lower", "3 numbers"],
    ),
    (
        "macpherson",
        'x_point = "lca_outer"',
        'x_point = "lca_outr"',
        ["[bushings.lca_rear] x_point", "unknown hardpoint 'lca_outr'"],
    ),
    ("macpherson", 'x_point = "lca_outer"', "x_point = 3", ["x_point", "string"]),
    (
        "macpherson",
        "torsional = [15000.0, 15000.0, 20.0]",
        "torsional = [15000.0, 15000.0, -20.0]",
        ["[bushings.top_mount] torsional"],
    ),
    ("macpherson", "[bushings.top_mount]", "[bushings.top_mnt]", ["did you mean 'top_mount'"]),
    ("macpherson", "rate = 30.0", "rate = -30.0", ["[spring] rate", "positive"]),
    ("macpherson", "clearance = 55.0", 'clearance = "55"', ["[rebound_stop] clearance"]),
    (
        "macpherson",
        "wheel_center = [0.0, -790.0, 313.6]",
        "wheel_center = [0.0, 790.0, 313.6]",
        ["[hardpoints] wheel_center", "y < 0"],
    ),
    ("multilink_front", 'template = "multilink_5"', 'template = "multilink"', ["template"]),
    (
        "multilink_front",
        "curve_z = [[-8.0, -27054.9], [-6.0, -12944.4]",
        "curve_z = [[-8.0, -27054.9], [-9.0, -12944.4]",
        ["[bushings.strut] curve_z", "strictly increasing"],
    ),
    (
        "multilink_front",
        "curve_z = [[-8.0, -27054.9]",
        "curve_z = [[-8.0, nan]",
        ["[bushings.strut] curve_z", "finite"],
    ),
    (
        "multilink_front",
        "upper_front_outer = [25.7, -705.9, 545.7]",
        "upper_front_outer = [25.7, -705.9, 545.7, 0.0]",
        ["[hardpoints] upper_front_outer", "3 numbers"],
    ),
    ("multilink_front", "strut_inner = [-409.1, -439.1, 222.6]\n", "", ["strut_inner", "missing"]),
    ("multilink_front", "[bushings.lower]", "[bushings.lowr]", ["did you mean 'lower'"]),
    (
        "multilink_front",
        "lower_inner = [34.5, -352.2, 165.3]",
        "lower_inner = [-1.4, -741.6, 156.0]",
        ["lower_inner and lower_outer coincide"],
    ),
    ("multilink_front", "preload = 6400.0", 'preload = "6.4 kN"', ["[spring] preload"]),
    (
        "multilink_front",
        "stiffness = [1500.0, 1500.0, 600.0]",
        "stiffness = [1500.0, 1500.0, -600.0]",
        ["[bushings.strut] stiffness", "positive"],
    ),
]


@pytest.mark.parametrize("config,old,new,words", CONFIG_CASES)
def test_mutated_config(tmp_path, config, old, new, words):
    path = mutated(tmp_path, config, old, new)
    with pytest.raises(jaxsusp.ConfigError) as info:
        jaxsusp.load(path)
    msg = str(info.value)
    check_message(msg, [str(path), *words])


# --------------------------------------------------------------------------- [[loadcase]]

LOADCASE_CASES = [
    # (table body, words)
    ("steps = 20000", ["steps", "<= 10000", "20000"]),
    ("steps = 2.5", ["steps", "integer"]),
    ('steps = "21"', ["steps", "integer"]),
    ("steps = true", ["steps", "integer"]),
    ("steps = 0", ["steps", "integer >= 2"]),
    ("range = [0.0, nan]", ["range", "finite"]),
    ("range = [0.0, inf]", ["range", "finite"]),
    ("range = [0.0]", ["range", "2 numbers"]),
    ('range = "0..5000"', ["range", "2 numbers"]),
    ("values = [1.0]", ["values", "at least 2"]),
    ('values = [1.0, "x"]', ["values", "a number"]),
    ("values = [1.0, 2.0]\nrange = [0.0, 1.0]", ["values", "not both"]),
    ('side = "middle"', ["side", "'left'"]),
    ("wheel_travel = [1.0, 2.0, 3.0]", ["wheel_travel", "2 numbers"]),
    ('wheel_travel = "up"', ["wheel_travel", "a number"]),
    ('input = "rack_travel"', ["input", "only a steering case"]),
    ('wheels = "free"', ["wheels", "'height', 'load'"]),
    ("loads = 5", ["loads", "table"]),
    ("rack_travel = inf", ["rack_travel", "finite"]),
    ("[loadcase.loads]\ncontact_force_left = [1.0, 2.0]", ["contact_force_left", "3 numbers"]),
    ('[loadcase.loads]\nrack_force = "big"', ["[loads] rack_force", "a number"]),
    ("[loadcase.loads]\ncenter_moment_right = [0.0, 0.0, nan]", ["center_moment_right", "finite"]),
]
LOADCASE_WHOLE = [
    ('[[loadcase]]\ntype = "braking"\nrange = [0.0, 1.0]\n', ["#1 name", "missing"]),
    ('[[loadcase]]\nname = "a"\nrange = [0.0, 1.0]\n', ["#1 type", "missing"]),
    ('[[loadcase]]\nname = 3\ntype = "braking"\nrange = [0.0, 1.0]\n', ["name", "string"]),
    (
        '[[loadcase]]\nname = "a"\ntype = "brake"\nrange = [0.0, 1.0]\n',
        ["type", "did you mean 'braking'"],
    ),
    (
        '[[loadcase]]\nname = "a"\ntype = "single_travel"\nrange = [0.0, 1.0]\nside = "both"\n',
        ["side", "single_travel needs"],
    ),
    (
        '[[loadcase]]\nname = "a"\ntype = "roll_vertical_force"\nrange = [-40.0, 40.0]\n',
        ["range", "+-30"],
    ),
    (
        '[[loadcase]]\nname = "a"\ntype = "steering"\nrange = [0.0, 1.0]\ninput = "wheel"\n',
        ["input", "'rack_travel'"],
    ),
    (
        '[[loadcase]]\nname = "a"\ntype = "parallel_travel"\nrange = [0.0, 1.0]\nwheels = "load"\n',
        ["wheels", "holds the wheel heights"],
    ),
    ('[[loadcase]]\nname = "a/b"\ntype = "braking"\nrange = [0.0, 1.0]\n', ["name", "file name"]),
    ("[loadcase]\nname = 'a'\n", ["loadcase", "[[loadcase]] tables"]),
]


@pytest.mark.parametrize("body,words", LOADCASE_CASES)
def test_bad_loadcase_table(tmp_path, body, words):
    path = tmp_path / "lc.toml"
    head = 'name = "a"\ntype = "braking"\nrange = [0.0, 1.0]\n'
    if body.startswith(("range", "values")):
        head = 'name = "a"\ntype = "braking"\n'
    path.write_text(DW + "\n[[loadcase]]\n" + head + body + "\n")
    with pytest.raises(jaxsusp.ConfigError) as info:
        jaxsusp.load_loadcases(path)
    check_message(str(info.value), [str(path), "[[loadcase]] 'a'", *words])


@pytest.mark.parametrize("text,words", LOADCASE_WHOLE)
def test_bad_loadcase_tables(tmp_path, text, words):
    path = tmp_path / "lc.toml"
    path.write_text(DW + "\n" + text)
    with pytest.raises(jaxsusp.ConfigError) as info:
        jaxsusp.load(path)
    check_message(str(info.value), [str(path), *words])


# --------------------------------------------------------------------------- [optimize], [doe]

OPTIMIZE_CASES = [
    ('method = "lbfgs"', 'method = "newton"', ["[optimize] method", "'lbfgs', 'adam'"]),
    ("iterations = 60", "iterations = -5", ["[optimize] iterations", ">= 0"]),
    ("iterations = 60", "iterations = 2.5", ["[optimize] iterations", "integer"]),
    ("iterations = 60", 'iterations = "many"', ["[optimize] iterations", "integer"]),
    ("checkpoint_every = 5", "checkpoint_every = 0", ["checkpoint_every", ">= 1"]),
    ("[optimize]\n", "[optimize]\nlearning_rate = -1.0\n", ["learning_rate", "positive"]),
    ("[optimize]\n", "[optimize]\nlearning_rate = nan\n", ["learning_rate", "finite"]),
    ("[optimize]\n", "[optimize]\nmargin = -0.5\n", ["[optimize] margin", ">= 0"]),
    ("[optimize]\n", '[optimize]\nstop_when_met = "yes"\n', ["stop_when_met", "true or false"]),
    ("[optimize]\n", "[optimize]\nconstraint_weight = inf\n", ["constraint_weight", "finite"]),
    ("[optimize]\nmethod", "[optimize]\noptimize = 1\nmethod", ["[optimize] optimize", "unknown"]),
    (
        'hardpoint = "lower_outer"\naxis = ["x", "y"]',
        'hardpoint = "lower_outer"\naxis = ["x", "q"]',
        ["[[optimize.variable]] #1 axis"],
    ),
    (
        "range = [-12.0, 12.0]       # from the initial value",
        "range = [-12.0, nan]",
        ["[[optimize.variable]] #1 range", "finite"],
    ),
    (
        "range = [-12.0, 12.0]       # from the initial value",
        "range = [-12.0]",
        ["[[optimize.variable]] #1 range", "2 numbers"],
    ),
    (
        'rate = "bushings.lower.stiffness.z"',
        'rate = "bushings.lower.stiffness.w"',
        ["[[optimize.variable]] #6 rate", "stiffness.x|y|z"],
    ),
    (
        'rate = "spring.rate"\nbounds = [50.0, 90.0]',
        'rate = "spring.rate"\nbounds = [50.0, 90.0]\nrange = [0.5, 2.0]',
        ["[[optimize.variable]] #9", "exactly one of 'bounds'"],
    ),
    (
        'curve = "bushings.strut.curve_z"',
        'curve = "bushings.strut.curve_q"',
        ["[[optimize.variable]] #8 curve", "bushings.strut.curve_q"],
    ),
    (
        'value = "r_k_mm"            # scrub',
        "value = 5            # scrub",
        ["[[optimize.target]] #1 value", "string"],
    ),
    (
        'value = "r_k_mm"            # scrub',
        'value = "r_k_mm + "            # scrub',
        ["[[optimize.target]] #1 value", "'r_k_mm + '"],
    ),
    ("window = [0.0, 5.0]", "window = [0.0, inf]", ["[[optimize.target]] #1 window", "finite"]),
    ("window = [0.0, 5.0]", "window = [0.0]", ["[[optimize.target]] #1 window", "2 numbers"]),
    ("tolerance = 1.5", "tolerance = -1.5", ["[[optimize.target]] #10 tolerance", "positive"]),
    ("weight = 0.5", "weight = -0.5", ["[[optimize.target]] #10 weight", ">= 0"]),
    (
        "range = [0.0, 0.0]          # at design height",
        "range = [100.0, 200.0]",
        ["[[optimize.target]] #10 range", "no step of load case 'opt_travel'"],
    ),
    (
        'loadcase = "opt_travel"\nwindow = [0.0, 5.0]',
        'loadcase = "opt_trave"\nwindow = [0.0, 5.0]',
        ["[[optimize.target]] #1 loadcase", "no load case 'opt_trave'", "opt_travel"],
    ),
    ("max_change = 5.0", "max_change = -5.0", ["[[optimize.link]] #1 max_change", "positive"]),
    (
        'points = ["tierod_inner", "tierod_outer"]',
        'points = ["tierod_inner"]',
        ["[[optimize.link]] #1 points", "two hardpoint names"],
    ),
    ("max_deflection = 8.0", "max_deflection = 0.0", ["[[optimize.bushing]] #1 max_deflection"]),
    (
        "min = [-15.0, -748.0, 140.0]",
        "min = [-15.0, -748.0]",
        ["[[optimize.box]] #1 min", "3 numbers"],
    ),
    (
        'name = "opt_travel"\ntype = "parallel_travel"',
        'name = "opt_travel"\ntype = "parallel"',
        ["[[optimize.loadcase]] 'opt_travel' type", "did you mean 'parallel_travel'"],
    ),
    (
        "range = [0.0, 5000.0]\nsteps = 11",
        "range = [0.0, 5000.0]\nsteps = 100000",
        ["[[optimize.loadcase]] 'opt_braking' steps", "<= 10000"],
    ),
    (
        'value = "r_k_mm"            # scrub radius of the kinematic steering axis',
        'value = "anti_squat_pct"',
        ["[[optimize.target]] #", "'anti_squat_pct' is not a front axle's value", "anti_lift_pct"],
    ),
    (
        'name = "opt_braking"',
        'name = "opt_travel"',
        ["[[optimize.loadcase]] #2 name", "duplicate load case name 'opt_travel'", "#1"],
    ),
]


@pytest.mark.parametrize("old,new,words", OPTIMIZE_CASES)
def test_bad_optimize_section(tmp_path, old, new, words):
    from jaxsusp._objective import load_problem

    path = mutated(tmp_path, "multilink_front", old, new)
    with pytest.raises(jaxsusp.ConfigError) as info:
        load_problem(path)
    check_message(str(info.value), [str(path), *words])


DOE_CASES = [
    ("samples = 256 ", "samples = -1 ", ["[doe] samples", ">= 1"]),
    ('method = "sobol" ', 'method = "grid" ', ["[doe] method", "'sobol'"]),
    ("batch = 8 ", "batch = 0 ", ["[doe] batch", ">= 1"]),
    ('format = "csv" ', 'format = "xlsx" ', ["[doe] format", "'csv', 'parquet'"]),
    ("seed = 0", "seed = -1", ["[doe] seed", ">= 0"]),
    ("curves = false", "curves = 1", ["[doe] curves", "true or false"]),
    ("[doe]\n", "[doe]\nsample = 5\n", ["[doe] sample", "did you mean 'samples'"]),
]


@pytest.mark.parametrize("old,new,words", DOE_CASES)
def test_bad_doe_section(tmp_path, old, new, words):
    from jaxsusp._config import read_toml
    from jaxsusp._doe import parse_doe

    path = mutated(tmp_path, "multilink_front", old, new)
    with pytest.raises(jaxsusp.ConfigError) as info:
        parse_doe(read_toml(path))
    check_message(str(info.value), [str(path), *words])


# --------------------------------------------------------------------------- files

UTF16 = "not UTF-8 text (looks like UTF-16: save it as UTF-8)"


def _big(p):
    with open(p, "wb") as fh:
        fh.truncate(17 * 2**20)  # sparse: nothing is written


def _make(kind: str, p):
    """Make the bad file `p` of `kind`; returns the path to give (or None: skip)."""
    text = DW
    if kind == "empty":
        p.write_bytes(b"")
    elif kind == "blank":
        p.write_text("\n  \n\t\n")
    elif kind == "bom only":
        p.write_bytes(b"\xef\xbb\xbf")
    elif kind == "utf-16 bom":
        p.write_bytes(text.encode("utf-16"))
    elif kind == "utf-16-le":
        p.write_bytes(text.encode("utf-16-le"))
    elif kind == "utf-16-be":
        p.write_bytes(text.encode("utf-16-be"))
    elif kind == "utf-32":
        p.write_bytes(text.encode("utf-32"))
    elif kind == "latin-1":
        p.write_bytes(text.replace("Mid-size", "Mid-size café").encode("latin-1"))
    elif kind == "binary":
        p.write_bytes(bytes(range(256)) * 8)
    elif kind == "png":
        p.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + b"\x00" * 64)
    elif kind == "npy":
        np.save(p.with_suffix(".npy"), np.zeros(64))
        p.write_bytes(p.with_suffix(".npy").read_bytes())
    elif kind == "gzip":
        import gzip

        p.write_bytes(gzip.compress(text.encode()))
    elif kind == "nul in text":
        p.write_bytes(text.encode().replace(b"[wheel]", b"[wheel]\x00", 1))
    elif kind == "folder":
        p.mkdir()
    elif kind == "missing":
        pass
    elif kind == "under a file":
        p.write_text(text)
        return p / "config.toml"
    elif kind == "fifo":
        if not hasattr(os, "mkfifo"):
            return None
        os.mkfifo(p)
    elif kind == "too large":
        _big(p)
    elif kind == "deep":
        p.write_text("a = " + "[" * 20000 + "]" * 20000 + "\n")
    elif kind == "unreadable":
        if ROOT_USER:
            return None  # root reads it anyway
        p.write_text(text)
        p.chmod(0)
    elif kind == "not toml":
        p.write_text("<html><body>config</body></html>\n")
    return p


KINDS = {
    # kind: words of the message
    "empty": ["the file is empty"],
    "blank": ["the file is empty"],
    "bom only": ["the file is empty"],
    "utf-16 bom": [UTF16],
    "utf-16-le": [UTF16],
    "utf-16-be": [UTF16],
    "utf-32": ["looks like UTF-32"],
    "latin-1": ["not UTF-8 text", "byte 0xe9 at line 18", "save it as UTF-8"],
    "binary": ["a binary file"],
    "png": ["a binary file"],
    "npy": ["a binary file"],
    "gzip": ["a binary file"],
    "nul in text": ["a binary file"],
    "folder": ["is a folder, not a"],
    "missing": ["no such file"],
    "under a file": ["no such file", "a folder in the path is a file"],
    "fifo": ["not a regular file"],
    "too large": ["too large"],
    "deep": ["nested too deeply"],
    "unreadable": ["cannot be read", "permission denied"],
    "not toml": ["not valid TOML"],
}


def _bad_file(tmp_path, kind, suffix=".toml"):
    p = _make(kind, tmp_path / f"bad{suffix}")
    if p is None:
        pytest.skip(f"{kind}: not possible here")
    return p


@pytest.mark.parametrize("kind", list(KINDS))
def test_load_refuses_file(tmp_path, kind):
    path = _bad_file(tmp_path, kind)
    with pytest.raises(jaxsusp.ConfigError) as info:
        jaxsusp.load(path)
    check_message(str(info.value), [str(path), *KINDS[kind]])


JSON_KINDS = ["empty", "utf-16 bom", "utf-16-le", "latin-1", "binary", "folder", "unreadable"]


@pytest.mark.parametrize("kind", JSON_KINDS)
def test_load_refuses_chrono_file(tmp_path, kind):
    path = _bad_file(tmp_path, kind, ".json")
    words = [w.replace("TOML", "JSON") for w in KINDS[kind]]
    with pytest.raises(jaxsusp.ConfigError) as info:
        jaxsusp.load(path)
    check_message(str(info.value), [str(path), *words])


def test_utf8_with_byte_order_mark_is_read(tmp_path):
    p = tmp_path / "bom.toml"
    p.write_bytes(b"\xef\xbb\xbf" + DW.encode())
    assert [c.name for c in jaxsusp.load_loadcases(p)][0] == "parallel_travel"


CLI_KINDS = ["empty", "utf-16 bom", "latin-1", "binary", "folder", "missing", "unreadable"]
CONFIG_COMMANDS = {
    "sweep": lambda p: ["sweep", p, "--out", "out"],
    "optimize": lambda p: ["optimize", p, "--out", "out"],
    "doe": lambda p: ["doe", p, "--out", "out"],
    "paper": lambda p: ["paper", "--config", p, "--out", "out"],
}


@pytest.mark.parametrize("command", list(CONFIG_COMMANDS))
@pytest.mark.parametrize("kind", CLI_KINDS)
def test_command_refuses_config_file(tmp_path, monkeypatch, capsys, command, kind):
    monkeypatch.chdir(tmp_path)
    path = _bad_file(tmp_path, kind)
    code, out, err = run_cli(capsys, *CONFIG_COMMANDS[command](path))
    check_cli(code, out, err, [str(path), *KINDS[kind]])
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("kind", ["empty", "utf-16-le", "binary", "folder", "missing"])
def test_convert_refuses_chrono_file(tmp_path, monkeypatch, capsys, kind):
    monkeypatch.chdir(tmp_path)
    path = _bad_file(tmp_path, kind, ".json")
    words = [w.replace("TOML", "JSON") for w in KINDS[kind]]
    code, out, err = run_cli(capsys, "convert", "chrono", path, "-o", "new.toml")
    check_cli(code, out, err, [str(path), *words])
    assert not (tmp_path / "new.toml").exists()


@pytest.mark.parametrize("kind", ["utf-16 bom", "folder"])
def test_convert_refuses_steering_file(tmp_path, monkeypatch, capsys, kind):
    monkeypatch.chdir(tmp_path)
    path = _bad_file(tmp_path, kind, ".json")
    words = [w.replace("TOML", "JSON") for w in KINDS[kind]]
    argv = ["convert", "chrono", CHRONO, "--steering", path, "-o", "new.toml"]
    code, out, err = run_cli(capsys, *argv)
    check_cli(code, out, err, [str(path), *words])


# --------------------------------------------------------------------------- arguments

DWC = CONFIGS / "double_wishbone.toml"
MLC = CONFIGS / "multilink_front.toml"

ARGUMENT_CASES = [
    # (argv, words, from argparse)
    (["sweep", DWC, "--bogus"], ["unrecognized arguments: --bogus"], True),
    (["optimize", MLC, "--bogus"], ["unrecognized arguments: --bogus"], True),
    (["doe", MLC, "--bogus"], ["unrecognized arguments: --bogus"], True),
    (["paper", "--bogus"], ["unrecognized arguments: --bogus"], True),
    (["convert", "chrono", CHRONO, "-o", "x.toml", "--bogus"], ["--bogus"], True),
    (["sweep"], ["required: config"], True),
    (["optimize"], ["required: config"], True),
    (["doe"], ["required: config"], True),
    (["convert"], ["required"], True),
    (["convert", "adams", "x.json", "-o", "x.toml"], ["invalid choice: 'adams'"], True),
    (["convert", "chrono", CHRONO], ["-o/--output"], True),
    (["sweep", DWC, "--steps", "0"], ["--steps", "from 2 to 10000", "got 0"], False),
    (["sweep", DWC, "--steps", "1"], ["--steps", "from 2 to 10000"], False),
    (["sweep", DWC, "--steps", "-5"], ["--steps", "from 2 to 10000"], False),
    (["sweep", DWC, "--steps", "20000"], ["--steps", "from 2 to 10000", "20000"], False),
    (["sweep", DWC, "--steps", "abc"], ["--steps", "invalid int value: 'abc'"], True),
    (["sweep", DWC, "--steps", "2.5"], ["--steps", "invalid int value"], True),
    (["sweep", DWC, "--mode", "fast"], ["--mode", "invalid choice: 'fast'"], True),
    (
        ["sweep", DWC, "--loadcase", "braking_lft"],
        [str(DWC), "no load case named 'braking_lft'", "braking_left"],
        False,
    ),
    (["sweep", DWC, "--loadcase"], ["--loadcase", "expected at least one argument"], True),
    (["sweep", "nope.toml"], ["nope.toml", "no such file"], False),
    (["optimize", "nope.toml"], ["nope.toml", "no such file"], False),
    (["doe", "nope.toml"], ["nope.toml", "no such file"], False),
    (["paper", "--config", "nope.toml"], ["nope.toml", "no such file"], False),
    (["convert", "chrono", "nope.json", "-o", "x.toml"], ["nope.json", "no such file"], False),
    (["optimize", DWC], [str(DWC), "no [optimize] section"], False),
    (["doe", DWC], [str(DWC), "no [optimize] section"], False),
    (["optimize", MLC, "--iterations", "-1"], ["--iterations", ">= 0"], False),
    (["optimize", MLC, "--iterations", "x"], ["--iterations", "invalid int value"], True),
    (["optimize", MLC, "--method", "sgd"], ["--method", "invalid choice: 'sgd'"], True),
    (["doe", MLC, "--samples", "0"], ["--samples", ">= 1"], False),
    (["doe", MLC, "--batch", "0"], ["--batch", ">= 1"], False),
    (["doe", MLC, "--seed", "-1"], ["--seed", ">= 0"], False),
    (["doe", MLC, "--method", "grid"], ["--method", "invalid choice: 'grid'"], True),
    (["doe", MLC, "--format", "xlsx"], ["--format", "invalid choice: 'xlsx'"], True),
    (["doe", MLC, "--cpu-devices", "0"], ["--cpu-devices", ">= 1"], False),
    (["doe", MLC, "--coordinator", "localhost:1234"], ["go together"], False),
    (
        ["doe", MLC, "--coordinator", "h:1", "--num-processes", "2", "--process-id", "5"],
        ["--process-id", "0 .. --num-processes - 1"],
        False,
    ),
    (["doe", MLC, "--devices", "999"], ["--devices must be in 1 .."], False),
    (
        ["convert", "chrono", CHRONO, "--loaded-radius", "-5", "-o", "x.toml"],
        [str(CHRONO), "loaded_radius", "positive"],
        False,
    ),
    (
        ["convert", "chrono", CHRONO, "--loaded-radius", "nan", "-o", "x.toml"],
        [str(CHRONO), "loaded_radius", "positive"],
        False,
    ),
    (
        ["convert", "chrono", CHRONO, "--loaded-radius", "big", "-o", "x.toml"],
        ["--loaded-radius", "invalid float value"],
        True,
    ),
    (["convert", "chrono", CHRONO, "-o", CHRONO], ["is an input file"], False),
    (["convert", "chrono", CHRONO, "--steering", CHRONO, "-o", "x.toml"], ["not a"], False),
]


@pytest.mark.parametrize("argv,words,from_argparse", ARGUMENT_CASES)
def test_command_argument(tmp_path, monkeypatch, capsys, argv, words, from_argparse):
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli(capsys, *argv)
    check_cli(code, out, err, words, argparse=from_argparse)
    assert not (tmp_path / "x.toml").exists()


def test_convert_does_not_overwrite(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "x.toml").write_text("keep\n")
    code, out, err = run_cli(capsys, "convert", "chrono", CHRONO, "-o", "x.toml")
    check_cli(code, out, err, ["x.toml", "exists", "--force"])
    assert (tmp_path / "x.toml").read_text() == "keep\n"


def test_unknown_command(capsys):
    from jaxsusp import cli

    assert cli.main(["swep"]) == 2
    err = capsys.readouterr().err
    assert "unknown command 'swep'" in err and "Traceback" not in err


def test_optimize_resume_without_checkpoint(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "run").mkdir()
    code, out, err = run_cli(capsys, "optimize", MLC, "--out", "run", "--resume")
    check_cli(code, out, err, ["run", "no checkpoint.pkl"])


CHECKPOINTS = {
    "garbage": b"this is not a pickle\n",
    "empty": b"",
    "a list": pickle.dumps([1, 2, 3]),
}


@pytest.mark.parametrize("kind", list(CHECKPOINTS))
def test_optimize_resume_from_a_bad_checkpoint(tmp_path, monkeypatch, capsys, kind):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "checkpoint.pkl").write_bytes(CHECKPOINTS[kind])
    code, out, err = run_cli(capsys, "optimize", MLC, "--out", "run", "--resume")
    check_cli(code, out, err, ["checkpoint.pkl"])


# --------------------------------------------------------------------------- output folders

OUT_COMMANDS = {
    "sweep": lambda out: ["sweep", DWC, "--out", out],
    "optimize": lambda out: ["optimize", MLC, "--out", out],
    "doe": lambda out: ["doe", MLC, "--out", out],
    "paper": lambda out: ["paper", "--out", out],
}


def _out(kind, tmp_path):
    """(the --out to give, words of the message) for a bad output location."""
    (tmp_path / "afile").write_text("x\n")
    if kind == "a file":
        return tmp_path / "afile", ["is a file, not a folder"]
    if kind == "under a file":
        return tmp_path / "afile" / "out", ["afile is a file", "no folder can be created"]
    if kind == "deep under a file":
        return tmp_path / "afile" / "a" / "b", ["afile is a file"]
    if kind == "cannot be created":
        return "/proc/jaxsusp-out", ["cannot create the folder /proc/jaxsusp-out"]
    if kind == "not writable":
        return "/proc/self", ["not writable"]
    if kind == "broken link":
        os.symlink(tmp_path / "nowhere", tmp_path / "link")
        return tmp_path / "link", ["broken symbolic link"]
    if kind == "name too long":
        return tmp_path / ("x" * 300), ["too long"]
    raise AssertionError(kind)


OUT_KINDS = ["a file", "under a file", "deep under a file", "cannot be created", "not writable"]
OUT_KINDS += ["broken link", "name too long"]


@pytest.mark.parametrize("command", list(OUT_COMMANDS))
@pytest.mark.parametrize("kind", OUT_KINDS)
def test_command_refuses_output_folder(tmp_path, monkeypatch, capsys, command, kind):
    if sys_platform_is_not_linux() and kind in ("cannot be created", "not writable"):
        pytest.skip("needs /proc")
    monkeypatch.chdir(tmp_path)
    out, words = _out(kind, tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    code, stdout, err = run_cli(capsys, *OUT_COMMANDS[command](out))
    check_cli(code, stdout, err, ["--out", str(out), *words])
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing left behind


@pytest.mark.skipif(ROOT_USER, reason="root writes into a read-only folder anyway")
def test_sweep_refuses_read_only_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        code, out, err = run_cli(capsys, "sweep", DWC, "--out", ro / "new")
        check_cli(code, out, err, ["--out", "cannot create the folder", "permission denied"])
        code, out, err = run_cli(capsys, "sweep", DWC, "--out", ro)
        check_cli(code, out, err, ["--out", "not writable", "permission denied"])
    finally:
        ro.chmod(0o755)


def sys_platform_is_not_linux() -> bool:
    import sys

    return not sys.platform.startswith("linux")


CONVERT_OUT = [
    ("folder", lambda t: t, ["is a folder", "file to write"]),
    ("under a file", lambda t: t / "afile" / "x.toml", ["afile is a file"]),
    ("cannot be created", lambda t: "/proc/jaxsusp/x.toml", ["cannot create the folder"]),
]


@pytest.mark.parametrize("kind,where,words", CONVERT_OUT, ids=[c[0] for c in CONVERT_OUT])
def test_convert_refuses_output(tmp_path, monkeypatch, capsys, kind, where, words):
    if sys_platform_is_not_linux() and kind == "cannot be created":
        pytest.skip("needs /proc")
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("x\n")
    out = where(tmp_path)
    code, stdout, err = run_cli(capsys, "convert", "chrono", CHRONO, "-o", out)
    check_cli(code, stdout, err, ["--output", str(out), *words])


def test_check_out_dir_leaves_nothing(tmp_path):
    from jaxsusp.cli._paths import check_out_dir

    assert check_out_dir(tmp_path / "a" / "b" / "c") is None
    assert list(tmp_path.iterdir()) == []
    assert check_out_dir(tmp_path) is None
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- Python API


def _model():
    return jaxsusp.load(DWC)


API_CASES = [
    # (call, exception, words)
    (lambda: jaxsusp.loadcase("a", "brakng", 0, 1), ["type", "did you mean 'braking'"]),
    (lambda: jaxsusp.loadcase("a", 5, 0, 1), ["jaxsusp.loadcase", "type", "5"]),
    (lambda: jaxsusp.loadcase("", "braking", 0, 1), ["jaxsusp.loadcase", "name", "non-empty"]),
    (lambda: jaxsusp.loadcase(None, "braking", 0, 1), ["jaxsusp.loadcase", "name"]),
    (lambda: jaxsusp.loadcase("a", "braking", 0, 1, 1), ["steps", "from 2 to 10000", "got 1"]),
    (lambda: jaxsusp.loadcase("a", "braking", 0, 1, 0), ["steps", "from 2 to 10000"]),
    (lambda: jaxsusp.loadcase("a", "braking", 0, 1, -3), ["steps", "from 2 to 10000"]),
    (lambda: jaxsusp.loadcase("a", "braking", 0, 1, 20000), ["steps", "got 20000"]),
    (lambda: jaxsusp.loadcase("a", "braking", 0, 1, 2.5), ["steps", "integer", "2.5"]),
    (lambda: jaxsusp.loadcase("a", "braking", 0, 1, True), ["steps", "integer"]),
    (lambda: jaxsusp.loadcase("a", "braking", 0, 1, "21"), ["steps", "integer"]),
    (lambda: jaxsusp.loadcase("a", "braking", 0, float("nan")), ["stop", "finite"]),
    (lambda: jaxsusp.loadcase("a", "braking", -np.inf, 1), ["start", "finite"]),
    (lambda: jaxsusp.loadcase("a", "braking", "0", 1), ["start", "expected a number", "'0'"]),
    (lambda: jaxsusp.loadcase("a", "braking", [0, 1], 2), ["start", "expected a number"]),
    (lambda: jaxsusp.loadcase("a", "braking", 5, 5), ["start and stop are equal"]),
    (lambda: jaxsusp.loadcase("a", "braking", 0, 1, sid="left"), ["'sid'", "did you mean 'side'"]),
    (lambda: jaxsusp.loadcase("a", "braking", 0, 1, side="lft"), ["side", "did you mean 'left'"]),
    (lambda: jaxsusp.loadcase("a", "braking", 0, 1, side="opposed"), ["'opposed' is for"]),
    (lambda: jaxsusp.loadcase("a", "braking", 0, 1, wheels="free"), ["wheels", "'free'"]),
    (lambda: jaxsusp.loadcase("a", "braking", 0, 1, steering="wheel"), ["steering", "'wheel'"]),
    (lambda: jaxsusp.loadcase("a", "braking", 0, 1, steer=np.nan), ["steer", "finite"]),
    (lambda: jaxsusp.loadcase("a", "braking", 0, 1, wheel_travel=3), ["wheel_travel", "two"]),
    (
        lambda: jaxsusp.loadcase("a", "braking", 0, 1, wheel_travel=(0, np.inf)),
        ["wheel_travel", "finite"],
    ),
    (
        lambda: jaxsusp.loadcase("a", "braking", 0, 1, loads={"contact_force": [1, 2]}),
        ["loads contact_force", "shape (2, 3)"],
    ),
    (
        lambda: jaxsusp.loadcase("a", "braking", 0, 1, loads={"contact_forc": np.zeros((2, 3))}),
        ["loads key", "did you mean 'contact_force'"],
    ),
    (
        lambda: jaxsusp.loadcase("a", "braking", 0, 1, loads={"rack_force": "big"}),
        ["loads rack_force", "expected a number"],
    ),
    (lambda: jaxsusp.loadcase("a", "braking", 0, 1, loads=5), ["loads", "expected"]),
    (lambda: jaxsusp.loadcase("r", "roll_vertical_force", -40, 40), ["roll angles", "+-30"]),
    (lambda: jaxsusp.LoadCase("a", "braking", (1.0,)), ["load case 'a'", "values", "2 to 10000"]),
    (lambda: jaxsusp.LoadCase("a", "braking", 5.0), ["load case 'a'", "values", "sequence"]),
    (lambda: jaxsusp.LoadCase("a", "braking", "ab"), ["load case 'a'", "values", "sequence"]),
    (lambda: jaxsusp.LoadCase("a", "braking", (0.0, np.nan)), ["values", "finite"]),
    (lambda: jaxsusp.LoadCase("a", "braking", (0.0, "1")), ["values", "expected a number"]),
    (lambda: jaxsusp.LoadCase("a", "brake", (0.0, 1.0)), ["type", "did you mean 'braking'"]),
    (lambda: jaxsusp.LoadCase(3, "braking", (0.0, 1.0)), ["LoadCase", "name"]),
    (lambda: jaxsusp.LoadCase("a", "braking", (0.0, 1.0), side=None), ["side", "None"]),
    (lambda: jaxsusp.LoadCase("a", "braking", tuple(range(10001))), ["values", "got 10001"]),
    (lambda: jaxsusp.default_loadcases(1), ["steps", "from 2 to 10000"]),
    (lambda: jaxsusp.stacked([]), ["jaxsusp.stacked", "no load cases"]),
    (lambda: jaxsusp.stacked(["braking"]), ["jaxsusp.stacked", "LoadCase"]),
    (lambda: jaxsusp.Loads(contact_force=[1, 2]), ["jaxsusp.Loads", "contact_force", "(2, 3)"]),
    (lambda: jaxsusp.Loads(contact_force=[1, 2, 3]), ["contact_force", "shape (3,)"]),
    (lambda: jaxsusp.Loads(center_force=np.zeros((3, 2))), ["center_force", "shape (3, 2)"]),
    (lambda: jaxsusp.Loads(center_moment=np.zeros(6)), ["center_moment", "N*mm"]),
    (
        lambda: jaxsusp.Loads(contact_force=[[1, 2, 3], [4, 5]]),
        ["contact_force", "[[1, 2, 3], [4, 5]]"],
    ),
    (lambda: jaxsusp.Loads(contact_force="3 kN"), ["contact_force", "'3 kN'"]),
    (
        lambda: jaxsusp.Loads(contact_force=[[1, 2, np.nan], [0, 0, 0]]),
        ["contact_force", "finite"],
    ),
    (
        lambda: jaxsusp.Loads(center_force=np.full((2, 3), np.inf)),
        ["center_force", "finite"],
    ),
    (lambda: jaxsusp.Loads(rack_force=[1, 2]), ["rack_force", "a number (N)"]),
    (lambda: jaxsusp.Loads(rack_force=np.nan), ["rack_force", "finite"]),
    (lambda: jaxsusp.Loads(rack_force="x"), ["rack_force", "'x'"]),
    (
        lambda: jaxsusp.Loads(contact_force=np.zeros((5, 2, 3)), rack_force=np.zeros(4)),
        ["leading (batch) axes", "contact_force (5,)", "rack_force (4,)"],
    ),
    (
        lambda: jaxsusp.Loads(contact_force=np.zeros((5, 2, 3)), center_force=np.zeros((4, 2, 3))),
        ["leading (batch) axes", "center_force (4,)"],
    ),
    (lambda: jaxsusp.Drivers((1.0, 2.0, 3.0)), ["jaxsusp.Drivers", "wheel_travel", "(3,)"]),
    (lambda: jaxsusp.Drivers(5.0), ["wheel_travel", "shape ()"]),
    (lambda: jaxsusp.Drivers((0.0, np.nan)), ["wheel_travel", "finite"]),
    (lambda: jaxsusp.Drivers((0.0, 0.0), "x"), ["steer", "'x'"]),
    (lambda: jaxsusp.Drivers((0.0, 0.0), [1.0, 2.0]), ["steer", "shape (2,)"]),
    (
        lambda: jaxsusp.Drivers(np.zeros((3, 2)), np.zeros(4)),
        ["leading (batch) axes", "wheel_travel (3,)", "steer (4,)"],
    ),
    (lambda: jaxsusp.Drivers((0.0, 0.0), wheel_force=(1.0,)), ["wheel_force", "(1,)"]),
    (lambda: jaxsusp.Drivers((0.0, 0.0), wheel_force=(1.0, np.inf)), ["wheel_force", "finite"]),
    (lambda: jaxsusp.load(5), ["jaxsusp.load", "path", "int"]),
    (lambda: jaxsusp.load(None), ["jaxsusp.load", "path", "NoneType"]),
    (lambda: jaxsusp.load(DWC, mode="kinematc"), ["mode", "did you mean 'kinematic'"]),
    (lambda: jaxsusp.load(DWC, mode="rigid"), ["jaxsusp.load", "mode", "'rigid'"]),
    (lambda: jaxsusp.load(DWC, mode=1), ["jaxsusp.load", "mode", "1"]),
    (lambda: jaxsusp.sweep(str(DWC), [0.0, 1.0]), ["jaxsusp.sweep", "model", "jaxsusp.load"]),
    (lambda: jaxsusp.sweep(_model(), 5.0), ["jaxsusp.sweep", "wheel_travel", "shape ()"]),
    (lambda: jaxsusp.sweep(_model(), []), ["wheel_travel", "n >= 1"]),
    (lambda: jaxsusp.sweep(_model(), [[0, 1, 2]]), ["wheel_travel", "(1, 3)"]),
    (lambda: jaxsusp.sweep(_model(), np.zeros((2, 2, 2))), ["wheel_travel", "(2, 2, 2)"]),
    (lambda: jaxsusp.sweep(_model(), [0.0, np.nan]), ["wheel_travel", "finite"]),
    (lambda: jaxsusp.sweep(_model(), "up"), ["wheel_travel", "'up'"]),
    (lambda: jaxsusp.sweep(_model(), [0.0, 1.0], [1.0, 2.0, 3.0]), ["rack_travel", "(3,)"]),
    (lambda: jaxsusp.sweep(_model(), [0.0, 1.0], np.zeros((2, 2))), ["rack_travel", "(2, 2)"]),
    (lambda: jaxsusp.sweep(_model(), [0.0, 1.0], np.inf), ["rack_travel", "finite"]),
    (
        lambda: jaxsusp.sweep(_model(), [0.0, 1.0], loads=jaxsusp.Loads()),
        ["loads", "leading step axis of 2", "contact_force"],
    ),
    (lambda: jaxsusp.sweep(_model(), [0.0, 1.0], loads=5), ["loads", "jaxsusp.Loads"]),
    (lambda: jaxsusp.sweep(_model(), [0.0, 1.0], max_steps=0), ["max_steps", ">= 1"]),
    (
        lambda: jaxsusp.run(_model(), "braking_left"),
        ["jaxsusp.run", "case", "jaxsusp.LoadCase"],
    ),
    (
        lambda: jaxsusp.run("model", jaxsusp.loadcase("a", "braking", 0, 1)),
        ["jaxsusp.run", "model"],
    ),
    (lambda: jaxsusp.solve(_model(), (0.0, 1.0, 2.0)), ["wheel_travel", "(3,)"]),
    (lambda: jaxsusp.solve(_model(), (0.0, np.nan)), ["wheel_travel", "finite"]),
    (lambda: jaxsusp.solve(_model(), (0.0, 0.0), wheel_load=(1.0,)), ["wheel_force", "(1,)"]),
    (
        lambda: jaxsusp.solve(_model(), (0.0, 0.0), loads=jaxsusp.Loads(contact_force=[1, 2, 3])),
        ["contact_force", "(3,)"],
    ),
    (
        lambda: jaxsusp.solve("configs/double_wishbone.toml"),
        ["jaxsusp.solve", "model", "jaxsusp.load(path)"],
    ),
    (lambda: jaxsusp.solve(_model(), loads=5), ["jaxsusp.solve", "loads", "jaxsusp.Loads"]),
    (
        lambda: importlib.import_module("jaxsusp._model").Vehicle(axle="middle"),
        ["jaxsusp.Vehicle", "axle", "'front' or 'rear'", "'middle'"],
    ),
    (
        lambda: jaxsusp.solve(_model(), init=jaxsusp.Loads()),
        ["jaxsusp.solve", "init", "jaxsusp.State", "Loads"],
    ),
]


@pytest.fixture
def as_users_call_it():
    """The suite's jaxtyping hook (pyproject addopts) checks annotated argument types before
    a function runs; users run without it, so these calls do too."""
    import jaxtyping

    was = jaxtyping.config.jaxtyping_disable
    jaxtyping.config.update("jaxtyping_disable", True)
    yield
    jaxtyping.config.update("jaxtyping_disable", was)


@pytest.mark.parametrize("call,words", API_CASES)
def test_api_argument(as_users_call_it, call, words):
    with pytest.raises(jaxsusp.InputError) as info:
        call()
    assert isinstance(info.value, ValueError) and isinstance(info.value, TypeError)
    check_message(str(info.value), words)


def test_checks_keep_transformations_working():
    """Shapes are checked under jit and vmap too (static); traced values are not looked at."""
    import jax
    import jax.numpy as jnp

    d = jax.vmap(lambda w, r: jaxsusp.Drivers(w, r))(jnp.zeros((4, 2)), jnp.zeros(4))
    assert d.wheel_travel.shape == (4, 2)
    # A tuple of traced numbers (the benchmarks' parallel travel): stacked, not refused.
    d = jax.vmap(lambda w: jaxsusp.Drivers((w, w), 0.0))(jnp.arange(3.0))
    assert d.wheel_travel.shape == (3, 2)
    lo = jax.vmap(lambda f: jaxsusp.Loads(contact_force=[[f, 0.0, 0.0], [0.0, 0.0, 0.0]]))(
        jnp.arange(3.0)
    )
    assert lo.contact_force.shape == (3, 2, 3)
    with pytest.raises(jaxsusp.InputError, match="wheel_travel"):
        jax.vmap(lambda w: jaxsusp.Drivers((w, w, w)))(jnp.arange(3.0))
    lo = jax.jit(lambda f: jaxsusp.Loads(contact_force=f, rack_force=f[0, 0]))(jnp.ones((2, 3)))
    assert lo.contact_force.shape == (2, 3)
    stepped = jax.tree_util.tree_map(lambda x: jnp.stack([x, x]), jaxsusp.Loads())
    assert stepped.rack_force.shape == (2,)
    with pytest.raises(jaxsusp.InputError, match="contact_force"):
        jax.jit(lambda f: jaxsusp.Loads(contact_force=f))(jnp.ones(3))
    # NaN inside a JAX array is the caller's (e.g. a traced NaN): not checked.
    assert jaxsusp.Loads(rack_force=jnp.asarray(jnp.nan)).rack_force.shape == ()


def test_corpus_size():
    """The issue asks for at least 150 distinct bad inputs; this file alone has more."""
    n = (
        len(CONFIG_CASES)
        + len(LOADCASE_CASES)
        + len(LOADCASE_WHOLE)
        + len(OPTIMIZE_CASES)
        + len(DOE_CASES)
        + len(KINDS)
        + len(JSON_KINDS)
        + len(CLI_KINDS) * len(CONFIG_COMMANDS)
        + 5  # convert's Chrono file
        + 2  # convert's steering file
        + len(ARGUMENT_CASES)
        + 3  # overwrite, unknown command, resume without checkpoint
        + len(CHECKPOINTS)
        + len(OUT_KINDS) * len(OUT_COMMANDS)
        + len(CONVERT_OUT)
        + len(API_CASES)
    )
    assert n >= 150, n


def test_sweep_reads_a_chrono_file_as_json_not_toml(capsys, tmp_path):
    # A Chrono file is a config the sweep runs the standard suite on; a broken one is named
    # as JSON, not as "not valid TOML".
    code, out, err = run_cli(capsys, "sweep", CHRONO, "--list")
    assert code == 0, err
    assert out.splitlines()[0].startswith("parallel_travel")
    bad = tmp_path / "broken.json"
    bad.write_text('{"Name": ')
    code, out, err = run_cli(capsys, "sweep", bad, "--list")
    check_cli(code, out, err, [str(bad), "not valid JSON"])
