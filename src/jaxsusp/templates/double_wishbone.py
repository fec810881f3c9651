"""Double wishbone: lower and upper A-arms on two bushings each, tie rod to the rack.

Bodies per corner: ``lca``, ``uca``, ``knuckle`` (wheel carrier, reference point the wheel
centre). Ball joints at ``lca_outer`` and ``uca_outer``; the tie rod is a two-force member
from ``tierod_outer`` (knuckle) to ``tierod_inner`` (rack). The coil spring and the stops act
between ``spring_lower`` (on the lower arm) and ``spring_upper`` (chassis); the stops use
``damper_lower``/``damper_upper`` when given. Kinematic mode replaces each arm's front
bushing by a ball joint and its rear bushing by an in-line joint along the pivot axis: a
revolute joint.
"""

from .._model import CHASSIS
from ._builder import TemplateSpec

HARDPOINTS = {
    "lca_front": "lower control arm, front chassis pivot (bushing)",
    "lca_rear": "lower control arm, rear chassis pivot (bushing)",
    "lca_outer": "lower ball joint",
    "uca_front": "upper control arm, front chassis pivot (bushing)",
    "uca_rear": "upper control arm, rear chassis pivot (bushing)",
    "uca_outer": "upper ball joint",
    "tierod_inner": "tie rod inner joint, on the rack",
    "tierod_outer": "tie rod outer joint, on the wheel carrier",
    "wheel_center": "wheel centre",
    "spring_lower": "spring seat on the lower control arm",
    "spring_upper": "spring seat on the chassis",
}
OPTIONAL = {
    "damper_lower": "damper (stops) lower mount on the lower control arm",
    "damper_upper": "damper (stops) upper mount on the chassis",
    "arb_link_lower": "anti-roll bar drop link, lower end (on the lower control arm)",
    "arb_link_upper": "anti-roll bar drop link, upper end (on the bar arm)",
    "arb_pivot": "anti-roll bar bearing on the chassis (bar axis along y)",
}


def corner(b, side):
    lca = b.body("lca", "lca_outer")
    uca = b.body("uca", "uca_outer")
    knuckle = b.body("knuckle", "wheel_center")
    for arm, body in (("lca", lca), ("uca", uca)):
        pivot = b.axis(f"{arm}_front", f"{arm}_rear")
        b.bushing(f"{arm}_front", body, f"{arm}_front", pivot, "spherical")
        b.bushing(f"{arm}_rear", body, f"{arm}_rear", pivot, "inline", kin_axis=pivot)
        b.spherical(f"{arm}_outer", knuckle, body, f"{arm}_outer")
    b.spring_and_stops(lca, CHASSIS)
    return knuckle


SPEC = TemplateSpec(
    name="double_wishbone",
    hardpoints=tuple(HARDPOINTS),
    optional_hardpoints=tuple(OPTIONAL),
    bushings=("lca_front", "lca_rear", "uca_front", "uca_rear"),
    distinct=(
        ("lca_front", "lca_rear"),
        ("uca_front", "uca_rear"),
        ("lca_outer", "uca_outer"),
        ("lca_outer", "lca_front"),
        ("uca_outer", "uca_front"),
        ("tierod_inner", "tierod_outer"),
        ("spring_lower", "spring_upper"),
    ),
    corner=corner,
    lower_arm="lca",
    doc={**HARDPOINTS, **OPTIONAL},
)
