"""Semi-trailing arm: one arm, the wheel carrier itself, on two body bushings whose axis is
swept in plan view (and may be inclined in the rear view).

The topology of Project Chrono::Vehicle's ``SemiTrailingArm`` suspension. Bodies per
corner: ``arm`` (the trailing arm with the wheel carrier, reference point the wheel
centre). It pivots on the body at ``arm_inner`` and ``arm_outer`` (bushings, local z along
the pivot axis from the inner to the outer pivot); the pivot axis alone sets the toe and
camber in travel: there is no toe link and no rack, and the values of a steering axis are
not reported (:attr:`jaxsusp.Model.steered`). The coil spring and the stops act between
``spring_lower`` (on the arm) and ``spring_upper`` (body); the stops use
``damper_lower``/``damper_upper`` when given. Kinematic mode makes the two bushings a
revolute joint about the pivot axis.
"""

from .._model import CHASSIS
from ._builder import TemplateSpec

HARDPOINTS = {
    "arm_inner": "arm, inboard body pivot (bushing)",
    "arm_outer": "arm, outboard body pivot (bushing)",
    "wheel_center": "wheel centre (on the arm)",
    "spring_lower": "spring seat on the arm",
    "spring_upper": "spring seat on the body",
}
OPTIONAL = {
    "damper_lower": "damper (stops) lower mount on the arm",
    "damper_upper": "damper (stops) upper mount on the body",
    "arb_link_lower": "anti-roll bar drop link, lower end (on the arm)",
    "arb_link_upper": "anti-roll bar drop link, upper end (on the bar arm)",
    "arb_pivot": "anti-roll bar bearing on the body (bar axis along y)",
}


def corner(b, side):
    arm = b.body("arm", "wheel_center")
    pivot = b.axis("arm_inner", "arm_outer")
    b.bushing("arm_inner", arm, "arm_inner", pivot, "spherical")
    b.bushing("arm_outer", arm, "arm_outer", pivot, "inline", kin_axis=pivot)
    b.spring_and_stops(arm, CHASSIS)
    return arm


SPEC = TemplateSpec(
    name="semi_trailing_arm",
    hardpoints=tuple(HARDPOINTS),
    optional_hardpoints=tuple(OPTIONAL),
    bushings=("arm_inner", "arm_outer"),
    distinct=(
        ("arm_inner", "arm_outer"),
        ("arm_outer", "wheel_center"),
        ("spring_lower", "spring_upper"),
    ),
    corner=corner,
    lower_arm="arm",
    doc={**HARDPOINTS, **OPTIONAL},
    toe="none",
)
