"""Front five-link: two upper links, lower transverse link, tension strut, tie rod.

Each of the four links is a body with a bushing at its chassis end (``*_inner``) and a ball
joint at the wheel carrier (``*_outer``); the tie rod is a two-force member to the rack. The
coil spring and stops act between ``spring_lower`` (on the lower transverse link) and
``spring_upper`` (chassis). The tension strut's chassis bushing (``[bushings.strut]``) is the
hydro bushing; give it a progressive ``curve_z`` (local z runs along the strut, from the
chassis end to the wheel carrier). Kinematic mode replaces each chassis bushing by a
universal joint (ball joint with the link's spin about its own axis locked).
"""

from .._model import CHASSIS
from ._builder import TemplateSpec

LINKS = ("upper_front", "upper_rear", "lower", "strut")

HARDPOINTS = {
    "upper_front_inner": "front upper link, chassis bushing",
    "upper_front_outer": "front upper link, ball joint on the wheel carrier",
    "upper_rear_inner": "rear upper link, chassis bushing",
    "upper_rear_outer": "rear upper link, ball joint on the wheel carrier",
    "lower_inner": "lower transverse link, chassis bushing",
    "lower_outer": "lower transverse link, ball joint on the wheel carrier",
    "strut_inner": "tension strut, chassis (hydro) bushing",
    "strut_outer": "tension strut, ball joint on the wheel carrier",
    "tierod_inner": "tie rod inner joint, on the rack",
    "tierod_outer": "tie rod outer joint, on the wheel carrier",
    "wheel_center": "wheel centre",
    "spring_lower": "spring / damper mount on the lower transverse link",
    "spring_upper": "spring / damper mount on the chassis",
}
OPTIONAL = {
    "damper_lower": "damper (stops) lower mount on the lower transverse link",
    "damper_upper": "damper (stops) upper mount on the chassis",
    "arb_link_lower": "anti-roll bar drop link, lower end (on the lower transverse link)",
    "arb_link_upper": "anti-roll bar drop link, upper end (on the bar arm)",
    "arb_pivot": "anti-roll bar bearing on the chassis (bar axis along y)",
}


def link_corner(b, links, spring_link):
    """A carrier on links: each a body from a bushing at its chassis end (``*_inner``;
    kinematic: a universal joint) to a ball joint on the carrier (``*_outer``); the spring
    and stops on `spring_link`. Returns the carrier."""
    bodies = {link: b.body(link, f"{link}_outer") for link in links}
    knuckle = b.body("knuckle", "wheel_center")
    for link, body in bodies.items():
        axis = b.axis(f"{link}_inner", f"{link}_outer")
        b.bushing(link, body, f"{link}_inner", axis, "universal", kin_axis=axis)
        b.spherical(f"{link}_outer", knuckle, body, f"{link}_outer")
    b.spring_and_stops(bodies[spring_link], CHASSIS)
    return knuckle


def corner(b, side):
    return link_corner(b, LINKS, "lower")


SPEC = TemplateSpec(
    name="multilink_5",
    hardpoints=tuple(HARDPOINTS),
    optional_hardpoints=tuple(OPTIONAL),
    bushings=LINKS,
    distinct=tuple((f"{k}_inner", f"{k}_outer") for k in LINKS)
    + (
        ("upper_front_outer", "upper_rear_outer"),
        ("upper_front_outer", "lower_outer"),
        ("upper_rear_outer", "lower_outer"),
        ("lower_outer", "strut_outer"),
        ("tierod_inner", "tierod_outer"),
        ("spring_lower", "spring_upper"),
    ),
    corner=corner,
    lower_arm="lower",
    doc={**HARDPOINTS, **OPTIONAL},
)
