"""Double wishbone: lower and upper A-arms on two bushings each, tie rod to the rack.

Bodies per corner: ``lca``, ``uca``, ``knuckle`` (wheel carrier, reference point the wheel
centre). Ball joints at ``lca_outer`` and ``uca_outer``; the tie rod is a two-force member
from ``tierod_outer`` (knuckle) to ``tierod_inner`` (rack). The coil spring and the stops act
between ``spring_lower`` (on the lower arm) and ``spring_upper`` (chassis); the stops use
``damper_lower``/``damper_upper`` when given. Kinematic mode replaces each arm's front
bushing by a ball joint and its rear bushing by an in-line joint along the pivot axis: a
revolute joint.

An arm may instead sit on one pivot bushing, as in Project Chrono's double wishbone: give
``lca_pivot`` / ``uca_pivot`` (the bushing centre, usually midway between the two chassis
pivots, which then only define the pivot axis) and ``[bushings.lca]`` / ``[bushings.uca]``
(local z along the pivot axis, front -> rear; a zero torsional z rate leaves the arm free to
swing). Kinematic mode makes that bushing a revolute joint about the pivot axis.
"""

from .._config import ConfigError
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
    "lca_pivot": "lower control arm, single pivot bushing (replaces the two bushings)",
    "uca_pivot": "upper control arm, single pivot bushing (replaces the two bushings)",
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
    bushings = b.cfg.data.get("bushings", {})
    for arm, body in (("lca", lca), ("uca", uca)):
        pivot = b.axis(f"{arm}_front", f"{arm}_rear")
        if b.has_point(f"{arm}_pivot"):
            for name in (f"{arm}_front", f"{arm}_rear"):
                if name in bushings:
                    raise ConfigError(
                        f"{b.cfg.file}: [bushings.{name}]: the arm is on one bushing "
                        f"([hardpoints] {arm}_pivot); give [bushings.{arm}] instead"
                    )
            b.bushing(arm, body, f"{arm}_pivot", pivot, "revolute", kin_axis=pivot)
        else:
            if arm in bushings:
                raise ConfigError(
                    f"{b.cfg.file}: [bushings.{arm}]: a single pivot bushing needs "
                    f"[hardpoints] {arm}_pivot"
                )
            b.bushing(f"{arm}_front", body, f"{arm}_front", pivot, "spherical")
            b.bushing(f"{arm}_rear", body, f"{arm}_rear", pivot, "inline", kin_axis=pivot)
        b.spherical(f"{arm}_outer", knuckle, body, f"{arm}_outer")
    b.spring_and_stops(lca, CHASSIS)
    return knuckle


SPEC = TemplateSpec(
    name="double_wishbone",
    hardpoints=tuple(HARDPOINTS),
    optional_hardpoints=tuple(OPTIONAL),
    bushings=("lca_front", "lca_rear", "uca_front", "uca_rear", "lca", "uca"),
    distinct=(
        ("lca_front", "lca_rear"),
        ("uca_front", "uca_rear"),
        ("lca_outer", "uca_outer"),
        ("lca_outer", "lca_front"),
        ("uca_outer", "uca_front"),
        ("lca_pivot", "lca_outer"),
        ("uca_pivot", "uca_outer"),
        ("tierod_inner", "tierod_outer"),
        ("spring_lower", "spring_upper"),
    ),
    corner=corner,
    lower_arm="lca",
    doc={**HARDPOINTS, **OPTIONAL},
)
