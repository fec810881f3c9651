"""Shared assembly of an axle from a validated config: corners, rack, steering, ARB.

A template describes one (left) corner with :class:`CornerBuilder`; this module mirrors it,
adds the rack and steering system and the optional anti-roll bar, and returns a
:class:`jaxsusp.Model`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import jax.numpy as jnp
import numpy as np

from .._config import ConfigError, Section
from .._curves import Curve
from .._model import (
    CHASSIS,
    Bushing,
    CoilSpring,
    Distance,
    Inline,
    Model,
    Orientation,
    Spherical,
    Steering,
    Stop,
    TorsionBar,
    Vehicle,
    Wheel,
    least_aligned_axis,
    strong_floats,
)
from .._parameters import BUSHING_SI, RATE_BY_PATH
from .._units import DEG, MM

# Default radial axes of a bushing (Bushing): local x up for an axis at least HORIZONTAL_FROM
# deg from vertical, rearward within VERTICAL_WITHIN deg; a given reference direction must
# be at least MIN_REFERENCE_ANGLE deg from the axis.
HORIZONTAL_FROM = 55.0
VERTICAL_WITHIN = 35.0
MIN_REFERENCE_ANGLE = 10.0


@dataclass
class TemplateSpec:
    name: str
    hardpoints: tuple  # required left-side hardpoints
    optional_hardpoints: tuple
    bushings: tuple  # bushing names of one corner
    distinct: tuple  # pairs of hardpoints that must not coincide
    corner: Callable[..., Any]  # corner(builder, side) -> the carrier body
    lower_arm: str  # body carrying arb_link_lower
    doc: dict = field(default_factory=dict)  # hardpoint -> meaning
    # "tierod": tie rods to a rack, or toe links to the body in their place
    # (``toe_link_inner`` / ``toe_link_outer``: an unsteered axle); "toe_link": always toe
    # links (a rear template); "none": the carrier's own pivots set its toe (no rack).
    toe: str = "tierod"
    # axle(builder, carriers): elements between the two corners (a twist beam's cross beam)
    axle: Callable[..., Any] | None = None


TIEROD = ("tierod_inner", "tierod_outer")
TOE_LINK = ("toe_link_inner", "toe_link_outer")
TOE_LINK_DOC = {
    "toe_link_inner": "toe link, body end (bushing [bushings.toe_link] / universal joint)",
    "toe_link_outer": "toe link, wheel-carrier end (ball joint, or [bushings.toe_link_outer])",
}


def steered_points(spec: TemplateSpec, names) -> bool:
    """Whether a corner's hardpoint names make a steered axle: a template with tie rods
    steers unless the toe links' points replace the tie rods'."""
    if spec.toe != "tierod":
        return False
    return not any(n in names for n in TOE_LINK)


def required_points(spec: TemplateSpec, steered: bool) -> tuple:
    """The hardpoints a corner needs: the template's, with the toe links' in place of the
    tie rods' on an unsteered axle of a steerable template."""
    if spec.toe != "tierod" or steered:
        return spec.hardpoints
    return tuple(n for n in spec.hardpoints if n not in TIEROD) + TOE_LINK


class AxleBuilder:
    """Collects points, bodies, joints and elements while a template describes a corner."""

    def __init__(self, cfg: Section, spec: TemplateSpec, points_mm: dict, mode: str):
        self.cfg = cfg
        self.spec = spec
        self.mode = mode
        self.points: dict = {}
        for key, xyz in points_mm.items():
            self.points[key] = np.asarray(xyz, float) * MM
        self.bodies: list = []
        self.refs: list = []
        self.joints: list = []
        self.elements: list = []
        self.side = "L"

    # -- naming
    def k(self, name: str) -> str:
        return f"{self.side}.{name}"

    def has_point(self, name: str) -> bool:
        return self.k(name) in self.points

    def body(self, name: str, ref: str) -> int:
        self.bodies.append(self.k(name))
        self.refs.append(self.k(ref))
        return len(self.bodies) - 1

    def axis(self, a: str, b: str) -> tuple:
        return (self.k(a), self.k(b))

    def _axis_vec(self, axis) -> np.ndarray:
        if isinstance(axis[0], str):
            v = self.points[axis[1]] - self.points[axis[0]]
        else:
            v = np.asarray(axis, float)
        return v / np.linalg.norm(v)

    # -- joints
    def spherical(self, name, i, j, point):
        self.joints.append(Spherical(name=self.k(name), i=i, j=j, key=self.k(point)))

    def distance(self, name, i, pi, j, pj):
        self.joints.append(
            Distance(name=self.k(name), i=i, key_i=self.k(pi), j=j, key_j=self.k(pj))
        )

    def translational(self, name, i, j, point, axis):
        h = least_aligned_axis(self._axis_vec(axis))
        self.joints.append(
            Inline(name=self.k(name), i=i, j=j, key=self.k(point), axis=axis, hint=h)
        )
        self.joints.append(Orientation(name=self.k(name) + ":orient", i=i, j=j, kind="fixed"))

    # -- elements
    def bushing(self, name, body, point, axis, kinematic: str, kin_axis=None, to=CHASSIS):
        """A bushing to the chassis (or to the body ``to``) at ``point``; ``kinematic`` names
        its rigid replacement.

        ``kinematic``: ``"spherical"``; ``"inline"`` (the point may slide along
        ``kin_axis`` only: second pivot of an arm); ``"universal"`` (spherical with the spin
        about ``kin_axis`` locked: inner end of a link; a bushing table's ``spin_axis``
        replaces ``kin_axis``); ``"revolute"`` (spherical with rotation only about ``kin_axis``: an
        arm on a single pivot bushing).
        """
        sec = self.cfg.table("bushings", required=self.mode != "kinematic")
        b = sec.table(name, required=self.mode != "kinematic") if sec is not None else None
        rigid = self.mode == "kinematic" or (b is not None and b.boolean("rigid", False))
        if b is not None:
            _check_bushing(b)
        if b is not None and b.has("axis"):
            axis = self._frame_axis(b, "axis")
        if rigid:
            if kinematic == "inline":
                h = least_aligned_axis(self._axis_vec(kin_axis))
                self.joints.append(
                    Inline(
                        name=self.k(name),
                        i=body,
                        j=to,
                        key=self.k(point),
                        axis=kin_axis,
                        hint=h,
                    )
                )
                return
            self.spherical(name, body, to, point)
            if kinematic in ("universal", "revolute"):
                if kinematic == "universal" and b is not None and b.has("spin_axis"):
                    kin_axis = self._frame_axis(b, "spin_axis")
                h = least_aligned_axis(self._axis_vec(kin_axis))
                self.joints.append(
                    Orientation(
                        name=self.k(name) + (":spin" if kinematic == "universal" else ":axis"),
                        i=body,
                        j=to,
                        kind=kinematic,
                        axis=kin_axis,
                        hint=h,
                    )
                )
            return
        assert b is not None  # an elastic bushing has its table (checked above)
        k = np.asarray(b.vector("stiffness", positive=True)) * BUSHING_SI["stiffness"][1]
        kt = np.asarray(b.vector("torsional", nonneg=True)) * BUSHING_SI["torsional"][1]
        curves: list[Curve | None] = []
        for n, ax in enumerate(("x", "y", "z", "rx", "ry", "rz")):
            key = f"curve_{ax}"
            if b.has(key):
                xs, ys = b.curve(key, x_name="deflection", y_name="force")
                sx = MM if n < 3 else DEG
                sy = 1.0 if n < 3 else MM
                curves.append(Curve(jnp.asarray(xs) * sx, jnp.asarray(ys) * sy))
            else:
                curves.append(None)
        bushing = Bushing(
            name=self.k(name),
            i=body,
            j=to,
            key=self.k(point),
            axis=axis,
            x_ref=(0.0, 0.0, 1.0),
            k=jnp.asarray(k),
            kt=jnp.asarray(kt),
            curves=tuple(curves),
        )
        x_ref, frame = self._radial_reference(b, name, point, axis, bushing.radially_isotropic())
        self.elements.append(dataclasses.replace(bushing, x_ref=x_ref, frame=frame))

    def _radial_reference(self, b: Section, name: str, point: str, axis, isotropic: bool):
        """The bushing's radial reference direction and how it was chosen (see
        :class:`jaxsusp._model.Bushing`): the config's ``x_axis`` (a direction, in the
        config's frame, mirrored on the right) or ``x_point`` (a hardpoint the local x points
        to); otherwise up (``+z``) for an axis more than 55 deg from vertical, rearward
        (``+x``, Adams frame) for one within 35 deg of vertical. Between the two, radially
        anisotropic rates need ``x_axis`` or ``x_point``."""
        a = self._axis_vec(axis)
        if b.has("x_axis") and b.has("x_point"):
            raise b.error("x_point", "give x_axis or x_point, not both")
        if b.has("x_axis") or b.has("x_point"):
            if b.has("x_axis"):
                key = "x_axis"
                ref = self._frame_axis(b, "x_axis")
                v = np.asarray(ref)
            else:
                key = "x_point"
                target = b.string("x_point")
                if not self.has_point(target):
                    corner = sorted(k[2:] for k in self.points if k.startswith(self.side + "."))
                    raise b.error(
                        "x_point",
                        f"unknown hardpoint {target!r}; the corner has {', '.join(corner)}",
                    )
                ref = (self.k(point), self.k(target))
                v = self.points[ref[1]] - self.points[ref[0]]
                if np.linalg.norm(v) == 0:
                    raise b.error("x_point", f"is the bushing's own point {point!r}")
                v = v / np.linalg.norm(v)
            off = math.degrees(math.asin(min(1.0, float(np.linalg.norm(np.cross(a, v))))))
            if off < MIN_REFERENCE_ANGLE:
                raise b.error(
                    key,
                    f"is {off:.1f} deg from the bushing's axis (local z); the local x is its "
                    f"component normal to the axis, so it must be at least "
                    f"{MIN_REFERENCE_ANGLE:g} deg away",
                )
            return ref, "given"
        tilt = math.degrees(math.acos(min(1.0, abs(float(a[2])))))  # from vertical
        if tilt >= HORIZONTAL_FROM:
            return (0.0, 0.0, 1.0), "vertical"
        if tilt <= VERTICAL_WITHIN:
            return (1.0, 0.0, 0.0), "rearward"
        if isotropic:
            return (0.0, 0.0, 1.0), "any"
        raise b.error(
            "stiffness",
            f"radial rates differ (x and y of stiffness, torsional or curves) and the axis of "
            f"bushing '{name}' is {tilt:.1f} deg from vertical, between the defaults for "
            f"near-vertical (up to {VERTICAL_WITHIN:g} deg: local x rearward) and horizontal "
            f"(from {HORIZONTAL_FROM:g} deg: local x up) axes; give x_axis = [x, y, z] (a "
            'direction its local x points to) or x_point = "HARDPOINT"',
        )

    def _frame_axis(self, b: Section, key: str) -> tuple:
        """A unit axis from a bushing table, in the Adams frame, mirrored on the right."""
        v = np.asarray(b.vector(key), float)
        if np.linalg.norm(v) == 0:
            raise b.error(key, "must not be the zero vector")
        v = self.cfg_frame_vec(v)
        if self.side == "R":
            v = v * np.array([1.0, -1.0, 1.0])
        return tuple(float(x) for x in v / np.linalg.norm(v))

    def cfg_frame_vec(self, v):
        return v * np.array([-1.0, -1.0, 1.0]) if self.cfg.data.get("frame") == "iso" else v

    def spring_and_stops(self, lower_body, upper_body=CHASSIS):
        """Coil spring between spring_lower and spring_upper; stops along the damper."""
        sec = self.cfg.table("spring", required=True)
        sec.check_keys(("rate", "preload", "free_length", "curve"))
        lo, up = self.k("spring_lower"), self.k("spring_upper")
        L = float(design_length(self.points, lo, up, np))
        curve = None
        rate = 0.0
        preload = 0.0
        if sec.has("curve"):
            for other in ("rate", "preload", "free_length"):
                if sec.has(other):
                    raise sec.error(other, "give either curve or rate with preload/free_length")
            xs, ys = sec.curve("curve", x_name="compression_mm", y_name="force_N")
            curve = Curve(jnp.asarray(xs) * MM, jnp.asarray(ys))
        else:
            rate = RATE_BY_PATH["spring.rate"].read(sec)
            if sec.has("preload") == sec.has("free_length"):
                raise sec.error(None, "give exactly one of preload (N) or free_length (mm)")
            if sec.has("preload"):
                preload = sec.number("preload")
            else:
                free = sec.number("free_length", positive=True)
                preload = preload_from_free_length(rate, free, L)
        self.elements.append(
            CoilSpring(
                name=self.k("spring"),
                i=lower_body,
                key_i=lo,
                j=upper_body,
                key_j=up,
                rate=jnp.asarray(rate),
                preload=jnp.asarray(preload),
                curve=curve,
                L_design=jnp.asarray(L),
            )
        )
        dl = "damper_lower" if self.has_point("damper_lower") else "spring_lower"
        du = "damper_upper" if self.has_point("damper_upper") else "spring_upper"
        self.stops(lower_body, dl, upper_body, du)

    def stops(self, lower_body, lower_key, upper_body, upper_key):
        lo, up = self.k(lower_key), self.k(upper_key)
        L = float(design_length(self.points, lo, up, np))
        for kind in ("bump", "rebound"):
            sec = self.cfg.table(f"{kind}_stop")
            if sec is None:
                continue
            sec.check_keys(("clearance", "rate", "curve", "smoothing"), required=("clearance",))
            clearance = sec.number("clearance", min=0.0) * MM
            width = sec.number("smoothing", default=1.0, min=0.0) * MM
            curve = None
            rate = 0.0
            if sec.has("curve") == sec.has("rate"):
                raise sec.error(None, "give exactly one of rate (N/mm) or curve")
            if sec.has("curve"):
                xs, ys = sec.curve("curve", x_name="penetration_mm", y_name="force_N")
                curve = Curve(jnp.asarray(xs) * MM, jnp.asarray(ys))
            else:
                rate = RATE_BY_PATH[f"{kind}_stop.rate"].read(sec)
            self.elements.append(
                Stop(
                    name=self.k(f"{kind}_stop"),
                    i=lower_body,
                    key_i=lo,
                    j=upper_body,
                    key_j=up,
                    kind=kind,
                    clearance=jnp.asarray(clearance),
                    width=jnp.asarray(width),
                    rate=jnp.asarray(rate),
                    curve=curve,
                    L_design=jnp.asarray(L),
                )
            )


def _check_bushing(b: Section):
    b.check_keys(
        ("stiffness", "torsional", "axis", "x_axis", "x_point", "spin_axis", "rigid")
        + tuple(f"curve_{a}" for a in ("x", "y", "z", "rx", "ry", "rz"))
    )
    if not b.boolean("rigid", False):
        for key in ("stiffness", "torsional"):
            if not b.has(key):
                raise b.error(key, "missing (required unless rigid = true)")


# What the builder derives from the hardpoints; :func:`derived` recomputes it for a model whose
# hardpoints were moved in place (the design variables), so that a moved model equals the
# same design loaded from its config.


def rack_center(points: dict):
    """The rack's reference point: midway between the tie rods' inner points."""
    return 0.5 * (points["L.tierod_inner"] + points["R.tierod_inner"])


def design_length(points: dict, key_i: str, key_j: str, xp=jnp):
    """Design length (m) of a spring or stop between two hardpoints; `xp`: the array module
    (the builder computes it in NumPy, a moved design in JAX, possibly traced)."""
    return xp.linalg.norm(xp.asarray(points[key_i]) - xp.asarray(points[key_j]))


def preload_from_free_length(rate, free_length_mm, length):
    """A linear spring's preload (N) at its design `length` (m) from its free length (mm)."""
    return rate * (free_length_mm * MM - length)


def derived(model: Model, free_length_mm: float | None = None) -> Model:
    """`model` with what the builder derives from its hardpoints recomputed: the rack centre,
    the design lengths of springs and stops, and (with the config's spring ``free_length``, in
    mm) the spring preload."""
    import equinox as eqx

    from .._parameters import replace_element

    pts = dict(model.points)
    if "rack_center" in pts and "L.tierod_inner" in pts:
        pts["rack_center"] = rack_center(pts)
    model = eqx.tree_at(lambda m: m.points, model, pts)
    for e in model.elements:
        if isinstance(e, (CoilSpring, Stop)):
            L = design_length(pts, e.key_i, e.key_j)
            fields = {"L_design": L}
            if isinstance(e, CoilSpring) and free_length_mm is not None and e.curve is None:
                fields["preload"] = preload_from_free_length(e.rate, free_length_mm, L)
            model = replace_element(model, e.name, **fields)
    return strong_floats(model)


def build_axle(cfg: Section, spec: TemplateSpec, points_mm: dict, mode: str, file: str) -> Model:
    b = AxleBuilder(cfg, spec, points_mm, mode)
    steered = steered_points(spec, [k[2:] for k in b.points])
    carriers = []
    for side in ("L", "R"):
        b.side = side
        carriers.append(spec.corner(b, side))
        if not steered and b.has_point("toe_link_inner"):
            _toe_link(b, carriers[-1])
    if spec.axle is not None:
        b.side = "C"
        spec.axle(b, carriers)
    # Rack: a body translating along y, with the tie rods' inner points on it. An unsteered
    # axle keeps it as a placeholder joined to nothing (Model.steered).
    b.side = "C"
    if steered:
        b.points["rack_center"] = rack_center(b.points)
    else:
        wc = 0.5 * (b.points["L.wheel_center"] + b.points["R.wheel_center"])
        b.points["rack_center"] = np.array([wc[0], 0.0, wc[2]])
    b.bodies.append("rack")
    b.refs.append("rack_center")
    rack = len(b.bodies) - 1
    b.joints.append(
        Inline(
            name="rack:inline", i=rack, j=CHASSIS, key="rack_center", axis=(0.0, 1.0, 0.0), hint=0
        )
    )
    b.joints.append(Orientation(name="rack:orient", i=rack, j=CHASSIS, kind="fixed"))
    if steered:
        for side in ("L", "R"):
            b.side = side
            b.distance("tierod", carriers[side == "R"], "tierod_outer", rack, "tierod_inner")
    steering = _steering(cfg, rack) if steered else _placeholder_steering(cfg, rack)
    _arb(cfg, b, spec)

    wsec = cfg.table("wheel", required=True)
    wsec.check_keys(
        ("loaded_radius", "toe", "camber", "tyre_vertical_rate"), required=("loaded_radius",)
    )
    R0 = wsec.number("loaded_radius", positive=True) * MM
    toe = wsec.number("toe", default=0.0) * DEG
    camber = wsec.number("camber", default=0.0) * DEG
    tyre = None
    if wsec.has("tyre_vertical_rate"):
        tyre = jnp.asarray(RATE_BY_PATH["wheel.tyre_vertical_rate"].read(wsec))
    wheels = tuple(
        Wheel(
            side=side,
            carrier=carriers[n],
            center_key=f"{s}.wheel_center",
            loaded_radius=jnp.asarray(R0),
            toe=jnp.asarray(toe),
            camber=jnp.asarray(camber),
            tyre_rate=tyre,
        )
        for n, (side, s) in enumerate((("left", "L"), ("right", "R")))
    )
    points = {k: jnp.asarray(v) for k, v in b.points.items()}
    model = Model(
        points=points,
        body_names=tuple(b.bodies),
        body_ref=tuple(b.refs),
        joints=tuple(b.joints),
        elements=tuple(b.elements),
        steering=steering,
        wheels=wheels,
        # Static data: what changes the structure or the formulas, not where it came from (the
        # config's file name would make same-structure models compile separately).
        info=(("template", spec.name), ("mode", mode)) + (() if steered else (("steered", False),)),
        vehicle=_vehicle(cfg),
    )
    return strong_floats(model)  # one set of types for every model of the structure


def _vehicle(cfg: Section) -> Vehicle:
    """``[vehicle]``: data used only by anti-dive / anti-lift / anti-squat and the Ackermann
    error; ``axle`` says whether the axle is the front or the rear one."""
    sec = cfg.table("vehicle")
    if sec is None:
        return Vehicle()
    sec.check_keys(("wheelbase", "cg_height", "brake_front", "drive_front", "axle"))
    out: dict = {}
    if sec.has("axle"):
        out["axle"] = sec.string("axle", choices=("front", "rear"))
    for key in ("wheelbase", "cg_height"):
        if sec.has(key):
            out[key] = sec.number(key, positive=True) * MM
    for key in ("brake_front", "drive_front"):
        if sec.has(key):
            v = sec.number(key, min=0.0)
            if v > 1.0:
                raise sec.error(key, f"expected a fraction between 0 and 1, got {v:g}")
            out[key] = v
    return Vehicle(**out)


def _toe_link(b: AxleBuilder, carrier: int):
    """A toe link in place of the tie rod: a body from ``toe_link_inner`` (a bushing to the
    body, ``[bushings.toe_link]``, local z along the link toward the carrier; kinematic: a
    universal joint) to ``toe_link_outer`` (a ball joint on the carrier, or a bushing there,
    ``[bushings.toe_link_outer]``, same local z; kinematic: a ball joint)."""
    link = b.body("toe_link", "toe_link_outer")
    axis = b.axis("toe_link_inner", "toe_link_outer")
    b.bushing("toe_link", link, "toe_link_inner", axis, "universal", kin_axis=axis)
    bushings = b.cfg.data.get("bushings", {})
    if "toe_link_outer" in bushings:
        b.bushing("toe_link_outer", link, "toe_link_outer", axis, "spherical", to=carrier)
    else:
        b.spherical("toe_link_outer", carrier, link, "toe_link_outer")


# The placeholder rack of an unsteered axle sits on a column of these rates: 1e5 N/m at the
# rack, the solver's force scale. Nothing else acts on it, so they move nothing else.
PLACEHOLDER_GAIN = 1.0  # m of rack travel per rad


def _placeholder_steering(cfg: Section, rack: int) -> Steering:
    sec = cfg.table("steering")
    if sec is not None:
        raise sec.error(
            None,
            "an unsteered axle (toe links to the body, or a template without tie rods) has no "
            "steering system; remove [steering], or give tierod_inner / tierod_outer in "
            "place of the toe links",
        )
    k = 2.0 * 1e5 * PLACEHOLDER_GAIN**2  # two rates in series: 1e5 N*m/rad
    return Steering(
        rack=rack,
        pinion_ratio=jnp.asarray(2.0 * jnp.pi * PLACEHOLDER_GAIN),
        hardy_disc_rate=jnp.asarray(k),
        torsion_bar_rate=jnp.asarray(k),
        boost=None,
    )


def _steering(cfg: Section, rack: int) -> Steering:
    sec = cfg.table("steering", required=True)
    sec.check_keys(
        ("pinion_ratio", "hardy_disc_rate", "torsion_bar_rate", "boost"),
        required=("pinion_ratio", "hardy_disc_rate", "torsion_bar_rate"),
    )
    p = sec.number("pinion_ratio", positive=True) * MM
    hd = RATE_BY_PATH["steering.hardy_disc_rate"].read(sec)
    tb = RATE_BY_PATH["steering.torsion_bar_rate"].read(sec)
    boost = None
    if sec.has("boost"):
        xs, ys = sec.curve("boost", x_name="torsion_bar_torque_Nm", y_name="assist_Nm")
        if xs[0] != 0.0 or ys[0] != 0.0:
            raise sec.error("boost", "the first row must be [0.0, 0.0] (assist is odd in torque)")
        # Odd extension through zero: the C2 spline of odd data has zero curvature there.
        X = [-x for x in xs[:0:-1]] + xs
        Y = [-y for y in ys[:0:-1]] + ys
        boost = Curve(jnp.asarray(X), jnp.asarray(Y))
    return Steering(
        rack=rack,
        pinion_ratio=jnp.asarray(p),
        hardy_disc_rate=jnp.asarray(hd),
        torsion_bar_rate=jnp.asarray(tb),
        boost=boost,
    )


def _arb(cfg: Section, b: AxleBuilder, spec: TemplateSpec):
    sec = cfg.table("arb")
    if sec is None:
        return
    sec.check_keys(("rate",), required=("rate",))
    rate = RATE_BY_PATH["arb.rate"].read(sec)
    for name in ("arb_link_lower", "arb_link_upper", "arb_pivot"):
        if f"L.{name}" not in b.points:
            raise ConfigError(f"{cfg.file}: [hardpoints] {name}: missing (required with [arb])")
    halves = []
    for side in ("L", "R"):
        b.side = side
        half = b.body("arb", "arb_pivot")
        halves.append(half)
        b.spherical("arb_pivot", half, CHASSIS, "arb_pivot")
        b.joints.append(
            Orientation(
                name=b.k("arb_pivot:axis"),
                i=half,
                j=CHASSIS,
                kind="revolute",
                axis=(0.0, 1.0, 0.0),
                hint=0,
            )
        )
        lower = b.bodies.index(b.k(spec.lower_arm))
        b.distance("arb_drop_link", lower, "arb_link_lower", half, "arb_link_upper")
    b.elements.append(
        TorsionBar(
            name="arb",
            left=halves[0],
            right=halves[1],
            arm_keys=(("L.arb_pivot", "L.arb_link_upper"), ("R.arb_pivot", "R.arb_link_upper")),
            axis=jnp.array([0.0, 1.0, 0.0]),
            rate=jnp.asarray(rate),
        )
    )


def distinct_check(file, spec: TemplateSpec, points_mm: dict, table="hardpoints"):
    for a, c in spec.distinct + (TOE_LINK,):
        pa, pc = points_mm.get(f"L.{a}"), points_mm.get(f"L.{c}")
        if pa is None or pc is None:
            continue
        d = math.dist(pa, pc)
        if d < 1.0:
            raise ConfigError(
                f"{file}: [{table}] {a} and {c} coincide ({d:.3g} mm apart); "
                "these points define a joint or link and must be distinct"
            )
