"""Twist beam: two trailing arms, each the wheel carrier, joined by a cross beam that twists
and bends, each on one body bushing.

Bodies per corner: ``arm`` (the trailing arm with the wheel carrier, reference point the
wheel centre) on its body bushing at ``arm_pivot`` (``[bushings.arm_pivot]``; local z
lateral, pointing inboard, unless the table gives ``axis``). The cross beam is an elastic
element between the two arms at its shear centre ``beam_shear_center`` (a hardpoint on the
centre line, y = 0): ``[beam]`` gives the rates of the relative motion of the right arm
against the left there, ``stiffness = [x, y, z]`` (N/mm) and ``torsional = [x, y, z]``
(N*mm/deg, about the global axes: y is the beam's torsion, x its bending in the vertical
plane, z in the horizontal one). In parallel travel the beam does not twist (it bends under
the symmetric loads); a rigid beam makes the axle turn about the line through the two body
bushings. In opposite travel the beam twists and
each arm turns about the line from its body bushing to the shear centre (for a beam stiff
in bending): the shear centre's position sets the roll steer and roll camber, and the
beam's bending the compliance toe under braking. There is no toe link and no rack; the
values of a steering axis are not reported (:attr:`jaxsusp.Model.steered`). The coil spring
and the stops act between ``spring_lower`` (on the arm) and ``spring_upper`` (body).
Kinematic mode makes each body bushing a ball joint; the beam is the axle's structure and
stays elastic.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from .._config import ConfigError
from .._model import CHASSIS, Bushing
from .._parameters import BUSHING_SI
from ._builder import TemplateSpec

HARDPOINTS = {
    "arm_pivot": "trailing arm, body bushing",
    "wheel_center": "wheel centre (on the arm)",
    "beam_shear_center": "shear centre of the cross beam, on the centre line (y = 0)",
    "spring_lower": "spring seat on the arm",
    "spring_upper": "spring seat on the body",
}
OPTIONAL = {
    "damper_lower": "damper (stops) lower mount on the arm",
    "damper_upper": "damper (stops) upper mount on the body",
}

BEAM_KEYS = ("stiffness", "torsional")


def corner(b, side):
    arm = b.body("arm", "wheel_center")
    inboard = (0.0, 1.0 if side == "L" else -1.0, 0.0)
    b.bushing("arm_pivot", arm, "arm_pivot", inboard, "spherical")
    b.spring_and_stops(arm, CHASSIS)
    return arm


def axle(b, carriers):
    """The cross beam: a 6-DOF elastic element from the left arm to the right one at the
    shear centre (``L.beam_shear_center``; the right side's copy is the same point)."""
    file = b.cfg.file
    for side in ("L", "R"):
        y = float(b.points[f"{side}.beam_shear_center"][1])
        if abs(y) > 1e-3:
            raise ConfigError(
                f"{file}: [hardpoints] beam_shear_center: the shear centre lies on the "
                f"centre line, y = 0; got y = {y * 1e3:g} mm"
            )
    sec = b.cfg.table("beam", required=True)
    sec.check_keys(BEAM_KEYS, required=BEAM_KEYS)
    k = np.asarray(sec.vector("stiffness", positive=True)) * BUSHING_SI["stiffness"][1]
    kt = np.asarray(sec.vector("torsional", nonneg=True)) * BUSHING_SI["torsional"][1]
    b.elements.append(
        Bushing(
            name="beam",
            i=carriers[0],
            j=carriers[1],
            key="L.beam_shear_center",
            axis=(0.0, 0.0, 1.0),  # local axes = global: x, y, z
            x_ref=(1.0, 0.0, 0.0),
            k=jnp.asarray(k),
            kt=jnp.asarray(kt),
            curves=(None,) * 6,
        )
    )


SPEC = TemplateSpec(
    name="twist_beam",
    hardpoints=tuple(HARDPOINTS),
    optional_hardpoints=tuple(OPTIONAL),
    bushings=("arm_pivot",),
    distinct=(
        ("arm_pivot", "wheel_center"),
        ("arm_pivot", "beam_shear_center"),
        ("spring_lower", "spring_upper"),
    ),
    corner=corner,
    lower_arm="arm",
    doc={**HARDPOINTS, **OPTIONAL},
    toe="none",
    axle=axle,
)
