"""Multilink with an upper A-arm, a lateral link, a trailing link and a tie rod.

The topology of Project Chrono::Vehicle's ``MultiLink`` suspension. Bodies per corner:
``uca`` (upper A-arm on two chassis pivots, ball joint ``uca_outer``), ``lateral`` (lateral
link, chassis end ``lateral_inner``, ball joint ``lateral_outer``), ``trailing`` (trailing
link, chassis end ``trailing_inner``, ball joint ``trailing_outer``) and ``knuckle`` (wheel
carrier, reference point the wheel centre); the tie rod is a two-force member to the rack.
The coil spring and the stops act between ``spring_lower`` (on the trailing link) and
``spring_upper`` (chassis); the stops use ``damper_lower``/``damper_upper`` when given.

Bushings: ``uca_front``, ``uca_rear`` (local z along the pivot axis), ``lateral`` and
``trailing`` (local z along the link, chassis end to wheel carrier). Kinematic mode makes the
A-arm pivots a revolute joint and each link's chassis end a universal joint: a ball joint with
the link's spin locked about its own axis, or about the bushing table's ``spin_axis`` when
given (Chrono's universal joint locks the spin about the cross product of its two cross axes).
"""

from ._builder import TemplateSpec

HARDPOINTS = {
    "uca_front": "upper A-arm, front chassis pivot (bushing)",
    "uca_rear": "upper A-arm, rear chassis pivot (bushing)",
    "uca_outer": "upper A-arm ball joint on the wheel carrier",
    "lateral_inner": "lateral link, chassis end (bushing / universal joint)",
    "lateral_outer": "lateral link, ball joint on the wheel carrier",
    "trailing_inner": "trailing link, chassis end (bushing / universal joint)",
    "trailing_outer": "trailing link, ball joint on the wheel carrier",
    "tierod_inner": "tie rod inner joint, on the rack",
    "tierod_outer": "tie rod outer joint, on the wheel carrier",
    "wheel_center": "wheel centre",
    "spring_lower": "spring seat on the trailing link",
    "spring_upper": "spring seat on the chassis",
}
OPTIONAL = {
    "damper_lower": "damper (stops) lower mount on the trailing link",
    "damper_upper": "damper (stops) upper mount on the chassis",
    "arb_link_lower": "anti-roll bar drop link, lower end (on the trailing link)",
    "arb_link_upper": "anti-roll bar drop link, upper end (on the bar arm)",
    "arb_pivot": "anti-roll bar bearing on the chassis (bar axis along y)",
}


def corner(b, side):
    uca = b.body("uca", "uca_outer")
    links = {link: b.body(link, f"{link}_outer") for link in ("lateral", "trailing")}
    knuckle = b.body("knuckle", "wheel_center")
    pivot = b.axis("uca_front", "uca_rear")
    b.bushing("uca_front", uca, "uca_front", pivot, "spherical")
    b.bushing("uca_rear", uca, "uca_rear", pivot, "inline", kin_axis=pivot)
    b.spherical("uca_outer", knuckle, uca, "uca_outer")
    for link, body in links.items():
        axis = b.axis(f"{link}_inner", f"{link}_outer")
        b.bushing(link, body, f"{link}_inner", axis, "universal", kin_axis=axis)
        b.spherical(f"{link}_outer", knuckle, body, f"{link}_outer")
    b.spring_and_stops(links["trailing"])
    return knuckle


SPEC = TemplateSpec(
    name="multilink_trailing",
    hardpoints=tuple(HARDPOINTS),
    optional_hardpoints=tuple(OPTIONAL),
    bushings=("uca_front", "uca_rear", "lateral", "trailing"),
    distinct=(
        ("uca_front", "uca_rear"),
        ("uca_outer", "uca_front"),
        ("lateral_inner", "lateral_outer"),
        ("trailing_inner", "trailing_outer"),
        ("uca_outer", "lateral_outer"),
        ("uca_outer", "trailing_outer"),
        ("lateral_outer", "trailing_outer"),
        ("tierod_inner", "tierod_outer"),
        ("spring_lower", "spring_upper"),
    ),
    corner=corner,
    lower_arm="trailing",
    doc={**HARDPOINTS, **OPTIONAL},
)
