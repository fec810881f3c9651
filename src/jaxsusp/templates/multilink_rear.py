"""Rear five-link (integral-free multilink): two upper links, a lower spring link, a trailing
link and a toe link.

Each of the five links is a body with a bushing at its body end (``*_inner``) and a ball
joint at the wheel carrier (``*_outer``): the two upper (camber) links, the lower
transverse link that carries the spring (``lower``), the trailing link that takes the
longitudinal forces (``trailing``) and the toe link (``toe_link``; it may have a bushing at
its carrier end too, ``[bushings.toe_link_outer]``). The axle does not steer: there is no
rack, and the values of a steering axis are not reported (:attr:`jaxsusp.Model.steered`).
The coil spring and the stops act between ``spring_lower`` (on the lower link) and
``spring_upper`` (body); the stops use ``damper_lower``/``damper_upper`` when given.
Kinematic mode replaces each body-end bushing by a universal joint (ball joint with the
link's spin about its own axis locked).
"""

from ._builder import TOE_LINK_DOC, TemplateSpec
from .multilink_5 import link_corner

LINKS = ("upper_front", "upper_rear", "lower", "trailing")

HARDPOINTS = {
    "upper_front_inner": "front upper (camber) link, body bushing",
    "upper_front_outer": "front upper link, ball joint on the wheel carrier",
    "upper_rear_inner": "rear upper (camber) link, body bushing",
    "upper_rear_outer": "rear upper link, ball joint on the wheel carrier",
    "lower_inner": "lower transverse (spring) link, body bushing",
    "lower_outer": "lower transverse link, ball joint on the wheel carrier",
    "trailing_inner": "trailing link, body bushing (ahead of the wheel)",
    "trailing_outer": "trailing link, ball joint on the wheel carrier",
    **TOE_LINK_DOC,
    "wheel_center": "wheel centre",
    "spring_lower": "spring seat on the lower link",
    "spring_upper": "spring seat on the body",
}
OPTIONAL = {
    "damper_lower": "damper (stops) lower mount on the lower link",
    "damper_upper": "damper (stops) upper mount on the body",
    "arb_link_lower": "anti-roll bar drop link, lower end (on the lower link)",
    "arb_link_upper": "anti-roll bar drop link, upper end (on the bar arm)",
    "arb_pivot": "anti-roll bar bearing on the body (bar axis along y)",
}


def corner(b, side):
    return link_corner(b, LINKS, "lower")  # the builder adds the toe link


SPEC = TemplateSpec(
    name="multilink_rear",
    hardpoints=tuple(HARDPOINTS),
    optional_hardpoints=tuple(OPTIONAL),
    bushings=LINKS + ("toe_link", "toe_link_outer"),
    distinct=tuple((f"{k}_inner", f"{k}_outer") for k in LINKS)
    + (
        ("upper_front_outer", "upper_rear_outer"),
        ("upper_front_outer", "lower_outer"),
        ("upper_rear_outer", "lower_outer"),
        ("lower_outer", "trailing_outer"),
        ("spring_lower", "spring_upper"),
    ),
    corner=corner,
    lower_arm="lower",
    doc={**HARDPOINTS, **OPTIONAL},
    toe="toe_link",
)
