"""MacPherson strut: lower control arm on two bushings, strut on a top mount.

Bodies per corner: ``lca``, ``strut_rod`` (piston rod, on the top-mount bushing at
``strut_upper``) and ``knuckle`` (wheel carrier with the strut tube, reference point the wheel
centre). The rod slides in the tube along the strut axis ``strut_lower -> strut_upper``
(translational joint). The coil spring acts between ``spring_lower`` (seat on the strut tube)
and ``spring_upper`` (upper seat, on the rod); the stops act along the strut. Kinematic mode:
arm pivots become a revolute joint, the top mount a ball joint.
"""

from ._builder import TemplateSpec

HARDPOINTS = {
    "lca_front": "lower control arm, front chassis pivot (bushing)",
    "lca_rear": "lower control arm, rear chassis pivot (bushing)",
    "lca_outer": "lower ball joint",
    "strut_lower": "a point on the strut axis fixed to the wheel carrier (tube)",
    "strut_upper": "top mount centre (bushing to the chassis), on the strut axis",
    "tierod_inner": "tie rod inner joint, on the rack",
    "tierod_outer": "tie rod outer joint, on the wheel carrier",
    "wheel_center": "wheel centre",
    "spring_lower": "lower spring seat, on the strut tube",
    "spring_upper": "upper spring seat, on the piston rod / top mount",
}
OPTIONAL = {
    "arb_link_lower": "anti-roll bar drop link, lower end (on the lower control arm)",
    "arb_link_upper": "anti-roll bar drop link, upper end (on the bar arm)",
    "arb_pivot": "anti-roll bar bearing on the chassis (bar axis along y)",
}


def corner(b, side):
    lca = b.body("lca", "lca_outer")
    rod = b.body("strut_rod", "strut_upper")
    knuckle = b.body("knuckle", "wheel_center")
    pivot = b.axis("lca_front", "lca_rear")
    b.bushing("lca_front", lca, "lca_front", pivot, "spherical")
    b.bushing("lca_rear", lca, "lca_rear", pivot, "inline", kin_axis=pivot)
    b.spherical("lca_outer", knuckle, lca, "lca_outer")
    strut = b.axis("strut_lower", "strut_upper")
    b.translational("strut", rod, knuckle, "strut_upper", strut)
    b.bushing("top_mount", rod, "strut_upper", strut, "spherical")
    b.spring_and_stops(knuckle, rod)
    return knuckle


SPEC = TemplateSpec(
    name="macpherson",
    hardpoints=tuple(HARDPOINTS),
    optional_hardpoints=tuple(OPTIONAL),
    bushings=("lca_front", "lca_rear", "top_mount"),
    distinct=(
        ("lca_front", "lca_rear"),
        ("lca_outer", "lca_front"),
        ("strut_lower", "strut_upper"),
        ("tierod_inner", "tierod_outer"),
        ("spring_lower", "spring_upper"),
    ),
    corner=corner,
    lower_arm="lca",
    doc={**HARDPOINTS, **OPTIONAL},
)
