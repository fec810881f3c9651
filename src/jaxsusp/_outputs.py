"""Every value jaxsusp reports, in one registry: key, group, unit, plot label, definition.

The characteristic values (:func:`jaxsusp.characteristics`), the per-step CSV columns and the
printed table of the sweep command, the K&C plot panels, and the names the optimiser's targets
and the sensitivities accept are all read from :data:`OUTPUTS`. A new output is one entry
here plus its formula (a test checks that what is computed is what is registered, key for key
and in order).

Groups: ``side`` (each wheel, in its own side's frame: the right wheel's values are those of
the mirrored axle), ``rack``, ``axle``. Units are those of the key's suffix (SPEC section 1).
"""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class Output:
    """One reported value.

    - `key`: its name in results and CSV columns, ending in its unit (``toe_deg``).
    - `group`: ``"side"``, ``"rack"`` or ``"axle"``.
    - `unit`: as printed (``deg``, ``mm/deg``, ...).
    - `label`: axis label of its plot panel, with unit.
    - `doc`: what it is (sign, reference, source).
    - `short`: column head in the sweep command's printed table; ``""``: not printed.
    - `panels`: ``((kind, position), ...)``: the K&C plot panels it appears in (kinds
      ``travel``, ``steering``, ``force``; position in that figure's grid, row by row).
    - `sweep_only`: only a sweep computes it (it needs the sweep's design point).
    - `source`: whose definition it follows: the paper (SPEC section 5), Adams/Car (SPEC
      section 6), MotionView, a K&C rig's, or the operating point itself.
    """

    key: str
    group: str
    unit: str
    label: str
    doc: str
    short: str = ""
    panels: tuple = ()
    sweep_only: bool = False
    source: str = ""


SOURCES = ("paper (SPEC §5)", "Adams/Car (SPEC §6)", "MotionView", "K&C rig", "operating point")


def _o(key, group, unit, label, doc, short="", panels=(), sweep_only=False, source=""):
    if source not in SOURCES:  # pragma: no cover - a registry edit gone wrong
        raise RuntimeError(f"output {key!r}: source {source!r} is not one of {SOURCES}")
    return Output(key, group, unit, label, doc, short, tuple(panels), sweep_only, source)


T, S, F = "travel", "steering", "force"

OUTPUTS = (
    # -- each wheel: angles and the kinematic steering axis (paper, section 3) ----------------
    _o(
        "toe_deg",
        "side",
        "deg",
        "toe (+ toe-in) [deg]",
        "toe angle, + toe-in",
        "toe",
        ((T, 0), (S, 0), (F, 0)),
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "camber_deg",
        "side",
        "deg",
        "camber (+ top out) [deg]",
        "camber angle, + top outward",
        "camber",
        ((T, 1), (S, 2), (F, 1)),
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "caster_deg",
        "side",
        "deg",
        "caster [deg]",
        "caster angle of Adams/Car's steer axis (instant axis, spring travel locked), + top "
        "rearward",
        "caster",
        ((T, 2), (S, 3), (F, 15)),
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "kpi_deg",
        "side",
        "deg",
        "kingpin inclination [deg]",
        "kingpin inclination of Adams/Car's steer axis, + top inboard",
        "KPI",
        ((T, 3), (S, 4)),
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "scrub_radius_mm",
        "side",
        "mm",
        "scrub radius (Adams/Car) [mm]",
        "Adams/Car's steer axis at the ground: lateral distance from the contact point, + axis "
        "inboard",
        panels=((T, 16), (S, 12)),
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "caster_trail_mm",
        "side",
        "mm",
        "caster trail (Adams/Car) [mm]",
        "Adams/Car's steer axis at the ground: longitudinal distance from the contact point "
        "(caster moment arm), + axis ahead",
        panels=((T, 17), (S, 13)),
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "kingpin_offset_mm",
        "side",
        "mm",
        "kingpin offset [mm]",
        "Adams/Car's steer axis at wheel-centre height: lateral distance from the wheel "
        "centre, + axis inboard",
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "caster_offset_mm",
        "side",
        "mm",
        "caster offset [mm]",
        "Adams/Car's steer axis at wheel-centre height: longitudinal distance from the wheel "
        "centre, + axis ahead",
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "caster_k_deg",
        "side",
        "deg",
        "caster, C-based axis [deg]",
        "caster angle of the paper's kinematic steering axis (column 14 of C, wheels free "
        "vertically under their loads), + top rearward",
        source="paper (SPEC §5)",
    ),
    _o(
        "kpi_k_deg",
        "side",
        "deg",
        "KPI, C-based axis [deg]",
        "kingpin inclination of the paper's kinematic steering axis (column 14 of C), + top "
        "inboard",
        source="paper (SPEC §5)",
    ),
    _o(
        "r_k_mm",
        "side",
        "mm",
        "r_k, C-based scrub radius [mm]",
        "kinematic steering axis: lateral lever arm at the contact patch (scrub radius), + when "
        "the axis meets the ground inboard of the contact point",
        "r_k",
        ((T, 4), (S, 5), (F, 2)),
        source="paper (SPEC §5)",
    ),
    _o(
        "n_k_mm",
        "side",
        "mm",
        "n_k, C-based caster trail [mm]",
        "kinematic steering axis: longitudinal lever arm at the contact patch (caster trail), + "
        "when the axis meets the ground ahead of the contact point",
        "n_k",
        ((T, 5), (S, 6), (F, 3)),
        source="paper (SPEC §5)",
    ),
    _o(
        "p_k_mm",
        "side",
        "mm",
        "wheel load arm p_k [mm]",
        "kinematic steering axis: lever arm of the vertical wheel load",
        "p_k",
        ((T, 6), (F, 4)),
        source="paper (SPEC §5)",
    ),
    _o(
        "kingpin_offset_k_mm",
        "side",
        "mm",
        "kingpin offset, C-based axis [mm]",
        "the paper's kinematic steering axis at wheel-centre height: lateral distance from "
        "the wheel centre, c14,1 / c14,6",
        source="paper (SPEC §5)",
    ),
    _o(
        "caster_offset_k_mm",
        "side",
        "mm",
        "caster offset, C-based axis [mm]",
        "the paper's kinematic steering axis at wheel-centre height: longitudinal distance "
        "from the wheel centre, c14,2 / c14,6",
        source="paper (SPEC §5)",
    ),
    _o(
        "i_steer_mm_per_deg",
        "side",
        "mm/deg",
        "i_steer [mm/deg]",
        "steering ratio: rack travel per degree of wheel steer",
        "i_steer",
        ((T, 7), (S, 7), (F, 5)),
        source="paper (SPEC §5)",
    ),
    # -- each wheel: the elastic steering axis / toe neutral point (paper, section 3) ---------
    _o(
        "steering_ratio_deg_per_deg",
        "side",
        "deg/deg",
        "steering ratio [deg/deg]",
        "steering-wheel angle (through the rack: rack travel over the pinion's gain) per this "
        "wheel's steer, wheel heights held",
        panels=((S, 14),),
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "r_e_mm",
        "side",
        "mm",
        "toe neutral point r_e [mm]",
        "elastic axis: lateral position of the toe neutral point (a longitudinal force there "
        "gives no toe)",
        "r_e",
        ((T, 8), (S, 8), (F, 6)),
        source="paper (SPEC §5)",
    ),
    _o(
        "n_e_mm",
        "side",
        "mm",
        "toe neutral point n_e [mm]",
        "elastic axis: longitudinal position of the toe neutral point for lateral force",
        "n_e",
        ((T, 9), (S, 9), (F, 7)),
        source="paper (SPEC §5)",
    ),
    _o(
        "p_e_mm",
        "side",
        "mm",
        "toe neutral arm p_e [mm]",
        "elastic axis: lever arm of the vertical wheel load about it",
        "p_e",
        ((T, 10), (F, 8)),
        source="paper (SPEC §5)",
    ),
    _o(
        "c66_deg_per_kNm",
        "side",
        "deg/kNm",
        "c6,6 [deg/kN·m]",
        "toe compliance: wheel rotation about z per moment about z, C(6,6)",
        "c6,6",
        ((T, 11), (S, 10), (F, 9)),
        source="paper (SPEC §5)",
    ),
    # -- each wheel: position and load --------------------------------------------------------
    _o(
        "wheel_center_x_mm",
        "side",
        "mm",
        "wheel centre x [mm]",
        "wheel centre, global x",
        source="operating point",
    ),
    _o(
        "wheel_center_y_mm",
        "side",
        "mm",
        "wheel centre y [mm]",
        "wheel centre, global y",
        source="operating point",
    ),
    _o(
        "wheel_center_z_mm",
        "side",
        "mm",
        "wheel centre z [mm]",
        "wheel centre, global z",
        source="operating point",
    ),
    _o(
        "wheel_travel_mm",
        "side",
        "mm",
        "wheel travel [mm]",
        "wheel-centre z from design, + bump",
        panels=((F, 11),),
        source="operating point",
    ),
    _o(
        "loaded_radius_mm",
        "side",
        "mm",
        "loaded radius [mm]",
        "loaded tyre radius at the operating point",
        source="operating point",
    ),
    _o(
        "vertical_force_N",
        "side",
        "N",
        "vertical wheel force [N]",
        "upward force on the wheel centre from the jack or the tyre",
        panels=((F, 14),),
        source="operating point",
    ),
    _o(
        "wheel_recession_mm",
        "side",
        "mm",
        "wheel recession (+ rear) [mm]",
        "wheel-centre x from design, + rearward",
        panels=((T, 14), (F, 10)),
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "track_change_mm",
        "side",
        "mm",
        "track change (+ out) [mm]",
        "tyre contact point's lateral move from design, + outward",
        panels=((T, 13),),
        source="Adams/Car (SPEC §6)",
    ),
    # -- each wheel: K&C tangents (Adams/Car definitions, from C) -----------------------------
    _o(
        "bump_steer_deg_per_mm",
        "side",
        "deg/mm",
        "bump steer [deg/mm]",
        "d toe / d wheel travel in parallel travel",
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "bump_camber_deg_per_mm",
        "side",
        "deg/mm",
        "bump camber [deg/mm]",
        "d camber / d wheel travel in parallel travel",
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "wheel_rate_N_per_mm",
        "side",
        "N/mm",
        "wheel rate [N/mm]",
        "vertical force per wheel travel in parallel travel",
        panels=((T, 12),),
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "ride_rate_N_per_mm",
        "side",
        "N/mm",
        "ride rate [N/mm]",
        "the wheel rate in series with the tyre rate",
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "anti_dive_pct",
        "side",
        "%",
        "anti-dive [%]",
        "front axle: braking at the contact patch (outboard brakes), with [vehicle]'s brake "
        "share; NaN on a rear axle",
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "anti_lift_pct",
        "side",
        "%",
        "anti-lift [%]",
        "front axle: drive force at the wheel centre, with [vehicle]'s drive share; rear axle: "
        "braking at the contact patch, with the rear brake share (1 - brake_front)",
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "anti_squat_pct",
        "side",
        "%",
        "anti-squat [%]",
        "rear axle: drive force at the wheel centre (inboard drive), with the rear drive share "
        "(1 - drive_front); NaN on a front axle",
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "aligning_torque_steer_deg_per_kNm",
        "side",
        "deg/kNm",
        "aligning-torque steer [deg/kN·m]",
        "rotation about +z per aligning torque on both wheels, C(6,6) + C(6,12) (Adams/Car's "
        "steer compliance: + steers the left wheel to the left, i.e. toe-out of this wheel in "
        "its own side's frame; not the toe-in sign of toe_deg)",
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "aligning_torque_camber_deg_per_kNm",
        "side",
        "deg/kNm",
        "aligning-torque camber [deg/kN·m]",
        "camber per aligning torque on both wheels, C(4,6) + C(4,12)",
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "lateral_force_steer_deg_per_kN",
        "side",
        "deg/kN",
        "lateral-force steer [deg/kN]",
        "rotation about +z per lateral force (+y) at both contact patches (+ toe-out of this "
        "wheel in its own side's frame, as Adams/Car's steer angle of the left wheel: the "
        "opposite of toe_deg's sign)",
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "lateral_force_camber_deg_per_kN",
        "side",
        "deg/kN",
        "lateral-force camber [deg/kN]",
        "camber per lateral force (+y) at both contact patches",
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "braking_force_steer_deg_per_kN",
        "side",
        "deg/kN",
        "braking-force steer [deg/kN]",
        "rotation about +z per braking force (+x) at both contact patches (+ toe-out of this "
        "wheel in its own side's frame, as Adams/Car's steer angle of the left wheel: the "
        "opposite of toe_deg's sign)",
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "braking_force_camber_deg_per_kN",
        "side",
        "deg/kN",
        "braking-force camber [deg/kN]",
        "camber per braking force (+x) at both contact patches",
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "bump_caster_deg_per_mm",
        "side",
        "deg/mm",
        "bump caster [deg/mm]",
        "slope of caster_deg (Adams/Car's steer axis) over this wheel's travel along a "
        "parallel-travel sweep, second-order differences of the steps; NaN at steps of other "
        "motions",
        panels=((T, 24),),
        sweep_only=True,
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "jacking_force_N_per_kN",
        "side",
        "N/kN",
        "jacking force [N/kN]",
        "vertical force change at this wheel (+ up, lifting the body) per lateral force at "
        "both contact patches (+y in this side's frame: toward the left wheel's inboard side), "
        "the wheel pads held (K&C rig lateral test)",
        panels=((F, 19),),
        source="K&C rig",
    ),
    _o(
        "roll_steer_deg_per_deg",
        "side",
        "deg/deg",
        "roll steer [deg/deg]",
        "toe (+ toe-in) per axle roll that lifts this wheel, opposing vertical forces, tyres "
        "included in the roll (Adams/Car)",
        panels=((T, 18),),
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "roll_camber_deg_per_deg",
        "side",
        "deg/deg",
        "roll camber [deg/deg]",
        "camber to the body (+ top outward) per axle roll that lifts this wheel",
        panels=((T, 19),),
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "roll_caster_deg_per_deg",
        "side",
        "deg/deg",
        "roll caster [deg/deg]",
        "slope of caster_deg (Adams/Car's steer axis, + top rearward) over the axle roll that "
        "lifts this wheel, along a roll sweep (opposite travel, roll & vertical force), "
        "second-order differences of the steps; NaN at steps of other motions",
        panels=((T, 27),),
        sweep_only=True,
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "fvsa_length_mm",
        "side",
        "mm",
        "front-view swing arm [mm]",
        "wheel centre to its front-view instant centre in parallel travel, + instant centre "
        "inboard; NaN beyond 1 km (the arms parallel in that view)",
        panels=((T, 22),),
        source="MotionView",
    ),
    _o(
        "fvsa_angle_deg",
        "side",
        "deg",
        "front-view swing arm angle [deg]",
        "of the line from the wheel centre to that instant centre, + instant centre above",
        source="MotionView",
    ),
    _o(
        "svsa_length_mm",
        "side",
        "mm",
        "side-view swing arm [mm]",
        "wheel centre to its side-view instant centre in parallel travel, + instant centre "
        "rearward; NaN beyond 1 km",
        panels=((T, 23),),
        source="MotionView",
    ),
    _o(
        "svsa_angle_deg",
        "side",
        "deg",
        "side-view swing arm angle [deg]",
        "of the line from the wheel centre to that instant centre, + instant centre above",
        source="MotionView",
    ),
    _o(
        "spring_motion_ratio_mm_per_mm",
        "side",
        "mm/mm",
        "spring motion ratio [mm/mm]",
        "spring compression per wheel travel in parallel travel",
        panels=((T, 20),),
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "damper_motion_ratio_mm_per_mm",
        "side",
        "mm/mm",
        "damper motion ratio [mm/mm]",
        "compression of the damper (stop) line per wheel travel in parallel travel (the "
        "template's damper points, else the spring's); NaN without a corner spring",
        panels=((T, 25),),
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "arb_link_motion_ratio_mm_per_mm",
        "side",
        "mm/mm",
        "ARB link motion ratio [mm/mm]",
        "travel of the anti-roll-bar drop link's arm end along the link, toward the bar, per "
        "wheel travel in parallel travel; NaN without a bar",
        panels=((T, 26),),
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "wheel_center_x_stiffness_N_per_mm",
        "side",
        "N/mm",
        "wheel-centre x stiffness [N/mm]",
        "1 / C(1,1): x force at this wheel centre alone per its x displacement",
        panels=((F, 16),),
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "wheel_center_y_stiffness_N_per_mm",
        "side",
        "N/mm",
        "wheel-centre y stiffness [N/mm]",
        "1 / C(2,2)",
        panels=((F, 17),),
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "wheel_center_z_stiffness_N_per_mm",
        "side",
        "N/mm",
        "wheel-centre z stiffness [N/mm]",
        "1 / C(3,3) (the other wheel free: the anti-roll bar acts)",
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "longitudinal_compliance_wc_mm_per_kN",
        "side",
        "mm/kN",
        "x compliance, wheel centre [mm/kN]",
        "wheel-centre x displacement per x force at the wheel centre, C(1,1)",
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "longitudinal_compliance_cp_mm_per_kN",
        "side",
        "mm/kN",
        "x compliance, contact patch [mm/kN]",
        "wheel-centre x displacement per x force at the contact patch, C(1,1) - R C(1,5)",
        panels=((F, 18),),
        source="Adams/Car (SPEC §6)",
    ),
    # -- the rack ------------------------------------------------------------------------------
    _o(
        "rack_travel_mm",
        "rack",
        "mm",
        "rack travel (+ toward +y) [mm]",
        "rack travel from design, + toward +y",
        panels=((F, 13),),
        source="operating point",
    ),
    _o(
        "rack_force_N",
        "rack",
        "N",
        "rack force, steering on rack\n(+ pushes the rack toward +y) [N]",
        "force of the steering system on the rack, + toward +y (pushing the rack that way; "
        "the opposite of the tie rods' force on a held rack)",
        panels=((S, 11), (F, 12)),
        source="operating point",
    ),
    _o(
        "steering_wheel_angle_deg",
        "rack",
        "deg",
        "steering-wheel angle [deg]",
        "held steering-wheel angle",
        source="operating point",
    ),
    _o(
        "torsion_bar_torque_Nm",
        "rack",
        "N·m",
        "torsion-bar torque [N·m]",
        "torque in the steering column's torsion bar",
        source="operating point",
    ),
    # -- the axle ------------------------------------------------------------------------------
    _o(
        "roll_center_height_mm",
        "axle",
        "mm",
        "roll-centre height [mm]",
        "kinematic roll centre above the ground under the wheels",
        panels=((T, 15),),
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "roll_center_y_mm",
        "axle",
        "mm",
        "roll-centre y [mm]",
        "kinematic roll centre, global y",
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "force_roll_center_height_mm",
        "axle",
        "mm",
        "force roll-centre height [mm]",
        "above the ground under the wheels: where the front-view lines of the ground-force "
        "increments (lateral force at both contact patches, the pads held: lateral and "
        "jacking force) meet (K&C rig)",
        panels=((F, 20),),
        source="K&C rig",
    ),
    _o(
        "force_roll_center_y_mm",
        "axle",
        "mm",
        "force-based roll-centre y [mm]",
        "force-based roll centre, global y",
        source="K&C rig",
    ),
    _o(
        "roll_rate_Nmm_per_deg",
        "axle",
        "N·mm/deg",
        "roll rate [N·mm/deg]",
        "roll moment per roll angle in opposite travel",
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "total_roll_rate_Nmm_per_deg",
        "axle",
        "N·mm/deg",
        "total roll rate [N·mm/deg]",
        "roll moment per axle roll with the tyres (in series with the roll rate)",
        panels=((T, 21),),
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "track_mm",
        "axle",
        "mm",
        "track [mm]",
        "between the tyre contact points",
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "steer_angle_left_deg",
        "axle",
        "deg",
        "steer angle left [deg]",
        "left wheel's steer from the design toe, + turning left",
        sweep_only=True,
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "steer_angle_right_deg",
        "axle",
        "deg",
        "steer angle right [deg]",
        "right wheel's steer from the design toe, + turning left",
        sweep_only=True,
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "ackermann_error_deg",
        "axle",
        "deg",
        "Ackermann error [deg]",
        "inner wheel's steer minus the Ackermann angle for the outer one, + inner steers more",
        panels=((S, 1),),
        sweep_only=True,
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "percent_ackermann_pct",
        "axle",
        "%",
        "Ackermann [%]",
        "inner minus outer steer angle over the ideal inner minus the outer (0 % parallel, "
        "100 % axes meeting on the rear-axle line); NaN unless both wheels steer one way, "
        "0.1 deg or more on average",
        sweep_only=True,
        panels=((S, 15),),
        source="Adams/Car (SPEC §6)",
    ),
    _o(
        "turning_circle_mm",
        "axle",
        "mm",
        "turning circle [mm]",
        "kerb-to-kerb diameter, 2 sqrt((L / tan(mean steer) + t / 2)^2 + L^2) (MotionView, "
        "method 1); NaN unless both wheels steer one way, 0.1 deg or more on average",
        sweep_only=True,
        panels=((S, 16),),
        source="MotionView",
    ),
)

BY_KEY = {o.key: o for o in OUTPUTS}
if len(BY_KEY) != len(OUTPUTS):  # pragma: no cover - a registry edit gone wrong
    raise RuntimeError("duplicate output keys")


def keys(group: str) -> tuple:
    """The keys of a group, in registry order."""
    return tuple(o.key for o in OUTPUTS if o.group == group)


SIDE_KEYS = keys("side")
RACK_KEYS = keys("rack")
AXLE_KEYS = keys("axle")


def panels(kind: str) -> tuple:
    """``((group, key, label), ...)`` of a K&C figure kind, in grid order."""
    entries = sorted(
        ((pos, o) for o in OUTPUTS for k, pos in o.panels if k == kind), key=lambda e: e[0]
    )
    return tuple((o.group, o.key, o.label) for _, o in entries)


PANEL_KINDS = ("travel", "steering", "force")

# The sweep command's printed table: (key, column head, unit).
COLUMNS = tuple((o.key, o.short, o.unit) for o in OUTPUTS if o.short)


def table_columns(values: dict) -> dict:
    """Flat CSV columns (name -> (n,) array) of a sweep's values: both wheels
    (``left_toe_deg``, ...), the rack (``rack_force_N``, ...) and the axle
    (``axle_track_mm``, ...), each group in its key order, then any other keys sorted."""
    import numpy as np

    order = {"left": SIDE_KEYS, "right": SIDE_KEYS, "rack": RACK_KEYS, "axle": AXLE_KEYS}
    out = {}
    for group in ("left", "right", "rack", "axle"):
        keys = [k for k in order[group] if k in values[group]]
        keys += sorted(k for k in values[group] if k not in order[group])
        for k in keys:
            name = f"{group}_{k}" if group in ("left", "right", "axle") else k
            out[name] = np.asarray(values[group][k])
    return out


# The value each axle (``[vehicle] axle``) does not have (NaN in its results), and what it
# has instead.
AXLE_ONLY = {
    "front": ("anti_squat_pct", "anti_dive_pct (braking) and anti_lift_pct (acceleration)"),
    "rear": ("anti_dive_pct", "anti_lift_pct (braking) and anti_squat_pct (acceleration)"),
}


# What an unsteered axle (toe links to the body, no rack) does not have: every value of a
# steering axis or of the rack travel (SPEC section 7: absent, never numbers). Its elastic
# axis (r_e, n_e, p_e, c6,6) and every K&C value that needs no steering are reported.
STEERED_ONLY = frozenset(
    (
        "caster_deg",
        "kpi_deg",
        "scrub_radius_mm",
        "caster_trail_mm",
        "kingpin_offset_mm",
        "caster_offset_mm",
        "caster_k_deg",
        "kpi_k_deg",
        "r_k_mm",
        "n_k_mm",
        "p_k_mm",
        "kingpin_offset_k_mm",
        "caster_offset_k_mm",
        "i_steer_mm_per_deg",
        "steering_ratio_deg_per_deg",
        "bump_caster_deg_per_mm",
        "roll_caster_deg_per_deg",
        "steer_angle_left_deg",
        "steer_angle_right_deg",
        "ackermann_error_deg",
        "percent_ackermann_pct",
        "turning_circle_mm",
    )
    + RACK_KEYS
)

UNSTEERED_NOTE = (
    "unsteered axle (toe links to the body, no rack): the steering-axis values (r_k, n_k, p_k, "
    "i_steer, the C-based and Adams/Car's steer axes, caster and KPI), the rack's values and "
    "the steer angles are not defined and are left out"
)


def model_keys(steered: bool, group: str) -> tuple:
    """The keys of a group that an axle has: all of them with a rack, those not in
    :data:`STEERED_ONLY` without one."""
    return tuple(k for k in keys(group) if steered or k not in STEERED_ONLY)
