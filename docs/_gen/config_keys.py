"""Units and meanings of the config keys, for the generated config reference.

The keys themselves, their defaults, ranges and choices are read from the parsers
(``reference.config_schema``); this table only says what each means. ``tests/test_docs.py``
fails when a key is read by the code but missing here, or listed here but not read.
"""

from __future__ import annotations

# (file kind, table) -> a note printed under the table's heading.
TABLES = {
    ("config", "(top level)"): "The keys and tables of the file itself.",
    ("config", "[hardpoints]"): (
        "One key per hardpoint of the template's left corner, `NAME = [x, y, z]` in mm "
        "(the names, required and optional, are on [Templates](templates.md)). With "
        "`toe_link_inner` / `toe_link_outer` in place of the tie rod's points a steerable "
        "template builds an unsteered axle."
    ),
    ("config", "[hardpoints_right]"): (
        "Optional: every hardpoint of the right corner, the same names as `[hardpoints]` "
        "(mm, right side, y > 0). Without it the right corner is the mirror image of the left."
    ),
    ("config", "[bushings]"): (
        "One sub-table `[bushings.NAME]` per bushing of the template (names on "
        "[Templates](templates.md)), plus `[bushings.toe_link]` / `[bushings.toe_link_outer]` "
        "on an unsteered axle."
    ),
    ("config", "[bushings.NAME]"): (
        "A 6-DOF bushing in its own chassis-fixed frame: local z along `axis`, local x the "
        "component normal to z of `x_axis` or of the direction to `x_point` (default: up for "
        "an axis more than 55° from vertical, rearward within 35° of vertical), y = z × x. "
        "Force and moment on the arm: −rate × deflection, or −curve(deflection). The "
        "conventions in full: [The model](../concepts/model.md)."
    ),
    ("config", "[spring]"): "The coil spring of each corner, between `spring_lower` and "
    "`spring_upper`: `rate` with `preload` or `free_length`, or a `curve`.",
    ("config", "[bump_stop]"): "Optional; along the damper line (`damper_lower` / "
    "`damper_upper`, else the spring's).",
    ("config", "[rebound_stop]"): "Optional; along the damper line, acting in extension.",
    ("config", "[steering]"): "Required with tie rods to a rack, refused on an unsteered axle: "
    "hardy disc and torsion bar in series between the held steering wheel and the pinion.",
    ("config", "[arb]"): "Optional anti-roll bar (hardpoints `arb_link_lower`, "
    "`arb_link_upper`, `arb_pivot`).",
    ("config", "[beam]"): "Template `twist_beam` only (required there): the cross beam from the "
    "left arm to the right one at `beam_shear_center`, rates about the global axes.",
    ("config", "[vehicle]"): "Optional: the vehicle data of the anti- values, and which axle "
    "this is.",
    ("config", "[[loadcase]]"): "Optional load cases; without any, the standard suite "
    "(13 cases, 12 on an unsteered axle). See [Sweeps and load cases](../guides/sweeps.md).",
    ("config", "[loadcase.loads]"): "Constant extra loads of a load case, global Adams axes "
    "(`[optimize.loadcase.loads]` and `[test.loads]` take the same keys).",
    ("config", "[optimize]"): "The optimiser's settings "
    "([Optimisation](../guides/optimisation.md)).",
    ("config", "[[optimize.variable]]"): "A design variable: one of `hardpoint`, `rate` or "
    "`curve`. `[[fit.variable]]` takes the same keys.",
    ("config", "[[optimize.loadcase]]"): "A load case for the targets: the keys of `[[loadcase]]`.",
    ("config", "[[optimize.target]]"): "A target on a value along a load case: `window` "
    "or `target` with `tolerance`.",
    ("config", "[[optimize.box]]"): "Packaging: a hardpoint's design position stays in the "
    "box (`[[fit.box]]` takes the same keys).",
    ("config", "[[optimize.link]]"): "A link's design length changes by at most `max_change`.",
    ("config", "[[optimize.bushing]]"): "A bushing's deflection at every step of every "
    "optimisation load case.",
    ("config", "[doe]"): "Optional; every key can be overridden on the command line "
    "([Design of experiments](../guides/doe.md)).",
    ("config", "[fit]"): "The fit's settings ([Fitting to rig data](../guides/fitting.md)).",
    ("config", "[[fit.variable]]"): "A fitted parameter: the keys of `[[optimize.variable]]`.",
    ("kc", "(top level)"): "The keys of the mapping file itself.",
    ("kc", "[[test]]"): "One rig test: its CSV file, its load case (the keys of "
    "`[[loadcase]]`), its swept input and its channels.",
    ("kc", "[test.input]"): "The swept input's column.",
    ("kc", "[[test.channel]]"): "One measured channel (an inline table of `channel = [...]`).",
    ("kc", "[test.simulate]"): "The steps `python -m jaxsusp.fit --simulate` writes for the test.",
}

_CASE = {
    "name": ("", "the case's name (letters, digits, `_`, `-`): its files are NAME.csv, ..."),
    "type": ("", "what is swept (see [Sweeps and load cases](../guides/sweeps.md))"),
    "range": ("mm, N, N·mm or deg", "start and stop of the swept input, in the unit of `type`"),
    "steps": ("", "number of steps, 2 to 10,000 (default 21)"),
    "values": ("as `range`", "the swept input's values instead of `range` (at least 2)"),
    "side": (
        "",
        "which wheel is loaded or moved: default `left` for single travel and one-sided "
        "force cases, `both` otherwise",
    ),
    "wheel_travel": ("mm", "base wheel travel [left, right] (e.g. a roll position)"),
    "rack_travel": ("mm", "rack held at this travel (instead of the steering wheel)"),
    "steering_wheel_angle": ("deg", "steering wheel held at this angle"),
    "input": ("", "`steering`: the swept input, `rack_travel` (default) or `steering_wheel_angle`"),
    "wheels": (
        "",
        "force cases: `load` (default; wheels free vertically under their loads) or `height` "
        "(held); the default differs between case types",
    ),
    "loads": ("", "constant extra loads (table, see `[loadcase.loads]`)"),
}

_VARIABLE = {
    "hardpoint": ("", "a hardpoint name: its coordinates are variables (left and right tied)"),
    "axis": ("", "one or more of `x`, `y`, `z` (default all three)"),
    "rate": (
        "",
        "a rate's path: `bushings.NAME.stiffness.x|y|z`, `bushings.NAME.torsional.x|y|z`, "
        "`spring.rate`, `bump_stop.rate`, `rebound_stop.rate`, `arb.rate`, "
        "`steering.torsion_bar_rate` / `hardy_disc_rate`, `wheel.tyre_vertical_rate`, "
        "`beam.stiffness|torsional.x|y|z` (optimised in log space)",
    ),
    "curve": (
        "",
        "a curve's path (`bushings.NAME.curve_z`, `spring.curve`, ...): a scale "
        "factor on its forces",
    ),
    "bounds": ("mm, or the rate's unit", "absolute [lo, hi]"),
    "range": (
        "mm, or factors",
        "[lo, hi] from the initial value (hardpoints: offsets in mm; rates and curves: factors)",
    ),
    "split": ("", "left and right as separate variables (writes `[hardpoints_right]`)"),
}

_LOADS = {
    "contact_force_left": ("N", "force at the left contact patch [x, y, z]"),
    "contact_force_right": ("N", "force at the right contact patch"),
    "center_force_left": ("N", "force at the left wheel centre"),
    "center_force_right": ("N", "force at the right wheel centre"),
    "center_moment_left": ("N·mm", "moment at the left wheel centre"),
    "center_moment_right": ("N·mm", "moment at the right wheel centre"),
    "rack_force": ("N", "force on the rack, + toward +y"),
}

_TOP = {
    "template": ("", "the suspension template ([Templates](templates.md))"),
    "frame": (
        "",
        "`adams` (x rearward, y right, z up) or `iso` (x forward, y left): "
        "coordinates are converted on load",
    ),
    "mode": ("", "`kinematic` makes every bushing the joint its template makes of it"),
    "name": ("", "a title for plots and files"),
    "description": ("", "free text"),
    "wheel": ("", "the wheel (table)"),
    "hardpoints": ("mm", "the left corner's hardpoints (table)"),
    "hardpoints_right": ("mm", "the right corner's, when it is not the mirror image (table)"),
    "bushings": ("", "the bushings (tables `[bushings.NAME]`)"),
    "spring": ("", "the coil spring (table)"),
    "bump_stop": ("", "bump stop (table)"),
    "rebound_stop": ("", "rebound stop (table)"),
    "steering": ("", "steering system (table; required with tie rods)"),
    "arb": ("", "anti-roll bar (table)"),
    "beam": ("", "twist beam's cross beam (table; `twist_beam` only, required there)"),
    "vehicle": ("", "vehicle data (table)"),
    "loadcase": ("", "load cases (array of tables `[[loadcase]]`)"),
    "optimize": ("", "optimisation problem (table)"),
    "doe": ("", "design-of-experiments settings (table)"),
    "fit": ("", "fit to rig data (table)"),
}

_STOP = {
    "clearance": ("mm", "compression (bump) or extension (rebound) from design before contact"),
    "rate": ("N/mm", "linear rate after contact (or `curve`)"),
    "curve": ("[[mm, N]]", "force against penetration (natural cubic spline)"),
    "smoothing": ("mm", "width of the C2 onset at contact"),
}

_BUSHING = {
    "rigid": ("", "replace the bushing by its template's joint (as kinematic mode does)"),
    "stiffness": ("N/mm", "[radial x, radial y, axial z] translational rates"),
    "torsional": ("N·mm/deg", "[conical x, conical y, torsion z] rotational rates"),
    "axis": ("direction", "local z (default the arm's pivot axis, front → rear, or the link's)"),
    "x_axis": (
        "direction",
        "reference direction of local x (config frame; mirrored on the "
        "right); at least 10° from the axis",
    ),
    "x_point": ("", "a hardpoint of the same corner: local x points toward it"),
    "spin_axis": (
        "direction",
        "kinematic mode, a link's inner end: the axis of the "
        "universal joint's locked spin (default the link's axis)",
    ),
    "curve_x": ("[[mm, N]]", "force against deflection along local x (replaces the rate)"),
    "curve_y": ("[[mm, N]]", "along local y"),
    "curve_z": ("[[mm, N]]", "along local z"),
    "curve_rx": ("[[deg, N·mm]]", "moment against rotation about local x"),
    "curve_ry": ("[[deg, N·mm]]", "about local y"),
    "curve_rz": ("[[deg, N·mm]]", "about local z (torsion)"),
}

KEYS = {
    "config": {
        **{("(top level)", k): v for k, v in _TOP.items()},
        **{("[bushings.NAME]", k): v for k, v in _BUSHING.items()},
        ("[spring]", "rate"): ("N/mm", "spring rate"),
        ("[spring]", "preload"): ("N", "force at design (with `rate`)"),
        ("[spring]", "free_length"): ("mm", "free length (with `rate`, instead of `preload`)"),
        ("[spring]", "curve"): ("[[mm, N]]", "force against compression from design"),
        **{("[bump_stop]", k): v for k, v in _STOP.items()},
        **{("[rebound_stop]", k): v for k, v in _STOP.items()},
        ("[steering]", "pinion_ratio"): ("mm/rev", "rack travel per pinion revolution"),
        ("[steering]", "hardy_disc_rate"): ("N·mm/deg", "hardy disc torsional rate"),
        ("[steering]", "torsion_bar_rate"): ("N·mm/deg", "torsion bar rate"),
        ("[steering]", "boost"): (
            "[[N·m, N·m]]",
            "EPS assist torque against torsion-bar torque (given for torque ≥ 0, mirrored)",
        ),
        ("[arb]", "rate"): ("N·mm/deg", "bar torsional rate, left half against right"),
        ("[wheel]", "loaded_radius"): ("mm", "wheel centre to ground at design"),
        ("[wheel]", "toe"): ("deg", "toe at the unloaded design geometry, + toe-in"),
        ("[wheel]", "camber"): ("deg", "camber at design, + top outward"),
        ("[wheel]", "tyre_vertical_rate"): (
            "N/mm",
            "optional tyre rate at the contact patch (ride rate, total roll rate)",
        ),
        ("[optimize]", "method"): ("", "`lbfgs` (optax L-BFGS with line search) or `adam`"),
        ("[optimize]", "iterations"): ("", "at most this many iterations (default 50)"),
        ("[optimize]", "learning_rate"): ("", "Adam's step size (in the scaled variables)"),
        ("[optimize]", "max_step"): ("", "largest step per iteration (scaled variables)"),
        ("[optimize]", "memory"): ("", "L-BFGS memory (default 10)"),
        ("[optimize]", "margin"): (
            "",
            "how far inside a window a value must be, as a share of the window",
        ),
        ("[optimize]", "constraint_weight"): ("", "weight of the box, link and bushing terms"),
        ("[optimize]", "checkpoint_every"): ("", "iterations between checkpoints (default 5)"),
        ("[optimize]", "gtol"): ("", "stop when the gradient norm is below this"),
        ("[optimize]", "ftol"): ("", "stop when the objective changes by less than this"),
        ("[optimize]", "stop_when_met"): ("", "stop as soon as every target is met"),
        ("[optimize]", "variable"): ("", "design variables (`[[optimize.variable]]`)"),
        ("[optimize]", "target"): ("", "targets (`[[optimize.target]]`)"),
        ("[optimize]", "loadcase"): ("", "load cases of the targets (`[[optimize.loadcase]]`)"),
        ("[optimize]", "box"): ("", "packaging boxes (`[[optimize.box]]`)"),
        ("[optimize]", "link"): ("", "link-length limits (`[[optimize.link]]`)"),
        ("[optimize]", "bushing"): ("", "bushing-deflection limits (`[[optimize.bushing]]`)"),
        **{("[[optimize.variable]]", k): v for k, v in _VARIABLE.items()},
        **{("[[fit.variable]]", k): v for k, v in _VARIABLE.items()},
        ("[[optimize.box]]", "hardpoint"): ("", "a hardpoint name"),
        ("[[optimize.box]]", "min"): ("mm", "lower corner of the box"),
        ("[[optimize.box]]", "max"): ("mm", "upper corner of the box"),
        **{("[[optimize.loadcase]]", k): v for k, v in _CASE.items()},
        **{("[[loadcase]]", k): v for k, v in _CASE.items()},
        ("[[optimize.target]]", "name"): ("", "a label (default: `value`)"),
        ("[[optimize.target]]", "value"): (
            "output unit",
            "any per-wheel, rack or axle output "
            "([Outputs](outputs.md)), or the sum or difference "
            "of two",
        ),
        ("[[optimize.target]]", "loadcase"): ("", "the load case it is evaluated along"),
        ("[[optimize.target]]", "side"): ("", "which wheel of a per-wheel value"),
        ("[[optimize.target]]", "window"): (
            "output unit",
            "[lo, hi] every selected step must lie in",
        ),
        ("[[optimize.target]]", "target"): ("output unit", "a target value (with `tolerance`)"),
        ("[[optimize.target]]", "tolerance"): ("output unit", "met within this of `target`"),
        ("[[optimize.target]]", "weight"): ("", "weight of the term"),
        ("[[optimize.target]]", "scale"): ("output unit", "the value's scale in the objective"),
        ("[[optimize.target]]", "range"): (
            "input unit",
            "only the steps whose swept input lies in [lo, hi]",
        ),
        ("[[optimize.link]]", "points"): ("", "the link's two hardpoints"),
        ("[[optimize.link]]", "max_change"): ("mm", "largest change of its design length"),
        ("[[optimize.bushing]]", "name"): ("", "a bushing name"),
        ("[[optimize.bushing]]", "max_deflection"): ("mm", "largest translation magnitude"),
        ("[[optimize.bushing]]", "max_rotation"): ("deg", "largest rotation magnitude"),
        ("[doe]", "samples"): ("", "number of designs (default 256)"),
        ("[doe]", "method"): ("", "scrambled Sobol', Latin hypercube or random"),
        ("[doe]", "seed"): ("", "seed of the sample sequence (default 0)"),
        ("[doe]", "batch"): (
            "",
            "samples per device per batch (default 8; above 16 a multiple "
            "of 16); one chunk file per batch",
        ),
        ("[doe]", "format"): ("", "results table format (`parquet` needs pyarrow)"),
        ("[doe]", "curves"): ("", "also store every value over every load case"),
        ("[fit]", "variable"): ("", "fitted parameters (`[[fit.variable]]`)"),
        ("[fit]", "box"): (
            "",
            "tolerance boxes of hardpoints (`[[fit.box]]`, the keys of `[[optimize.box]]`)",
        ),
        ("[fit]", "iterations"): (
            "",
            "Levenberg–Marquardt iterations, accepted steps (default 40)",
        ),
        ("[fit]", "rtol"): ("", "optimistix's relative termination tolerance"),
        ("[fit]", "atol"): ("", "optimistix's absolute termination tolerance"),
        ("[fit]", "loss"): ("", "`soft_l1` or `cauchy` are robust to outliers"),
        ("[fit]", "loss_scale"): ("sigma", "residuals beyond this many sigmas count less"),
        ("[fit]", "absolute_sigma"): ("", "take the sigmas as exact (covariance not rescaled)"),
        ("[fit]", "undetermined_tol"): (
            "",
            "relative singular value below which a parameter direction is reported undetermined",
        ),
        ("[vehicle]", "wheelbase"): ("mm", "wheelbase L (default 2765)"),
        ("[vehicle]", "cg_height"): ("mm", "centre-of-gravity height h (default 550)"),
        ("[vehicle]", "brake_front"): ("", "front share of the braking force (default 0.7)"),
        ("[vehicle]", "drive_front"): ("", "front share of the drive force (default 1.0)"),
        ("[vehicle]", "axle"): ("", "which axle this is (default `front`)"),
        ("[beam]", "stiffness"): ("N/mm", "[x, y, z] about the global axes (x, z: bending)"),
        ("[beam]", "torsional"): ("N·mm/deg", "[x, y, z]; y is the beam's torsion"),
        **{("[loadcase.loads]", k): v for k, v in _LOADS.items()},
    },
    "kc": {
        ("(top level)", "test"): ("", "the tests (`[[test]]`)"),
        ("(top level)", "description"): ("", "free text"),
        **{("[[test]]", k): v for k, v in _CASE.items() if k not in ("input",)},
        ("[[test]]", "file"): ("", "the test's CSV file, relative to the mapping file"),
        ("[[test]]", "input"): ("", "the swept input's column (`[test.input]`)"),
        ("[[test]]", "channel"): ("", "the measured channels (`[[test.channel]]`)"),
        ("[[test]]", "simulate"): ("", "the steps of `--simulate` (`[test.simulate]`)"),
        ("[test.input]", "column"): ("", "the CSV column"),
        ("[test.input]", "unit"): (
            "",
            "its unit (mm, m, deg, rad, N, kN, N*m, ...); the "
            "default is the swept input's jaxsusp unit",
        ),
        ("[[test.channel]]", "column"): ("", "the CSV column"),
        ("[[test.channel]]", "unit"): ("", "its unit; the default is the output's jaxsusp unit"),
        ("[[test.channel]]", "output"): ("", "the output it measures ([Outputs](outputs.md))"),
        ("[[test.channel]]", "side"): ("", "the wheel of a per-wheel output"),
        ("[[test.channel]]", "sigma"): (
            "column unit",
            "the rig's repeatability (one standard deviation); default 1 % of the measured range",
        ),
        ("[[test.channel]]", "offset"): (
            "",
            "the channel's zero is the rig's own: its mean residual is removed",
        ),
        ("[test.simulate]", "range"): ("input unit", "start and stop of the simulated input"),
        ("[test.simulate]", "steps"): ("", "number of simulated steps"),
    },
}
