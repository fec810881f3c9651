"""The axle model: rigid bodies, exact joints and elastic elements, as equinox Modules.

Conventions (internal, SI): lengths in m, forces in N, moments in N*m, angles in rad,
translational rates in N/m, rotational rates in N*m/rad. The global frame is the Adams/Car
vehicle frame (x rearward, y to the right, z up).

Every body has its design orientation equal to the identity and a reference point given by a
hardpoint (the wheel centre for a wheel carrier). A body point with design coordinates ``X``
is at ``p + R @ (X - X_ref)`` in a pose ``(p, R)``. Hardpoints are stored once, in
``Model.points``, and every joint and element refers to them by key, so a derivative with
respect to a hardpoint collects every place it is used. Topology (body indices, keys, the
kind of each joint) is static; coordinates and rates are differentiable leaves.
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from . import _indexing as ix
from ._curves import Curve, evaluate, smooth_ramp
from ._rotation import log_so3

CHASSIS = -1


class Poses(eqx.Module):
    """Poses of all bodies: reference-point positions ``p`` (m) and rotations ``R``."""

    p: Float[Array, "nb 3"]
    R: Float[Array, "nb 3 3"]


def _unit(v):
    return v / jnp.sqrt(jnp.dot(v, v))


def least_aligned_axis(a) -> int:
    """Index of the global axis least aligned with ``a`` (evaluated at build time)."""
    import numpy as np

    return int(np.argmin(np.abs(np.asarray(a))))


# --------------------------------------------------------------------------- model access


def world_point(model: Model, poses: Poses, body: int, key: str):
    """World position (m) of hardpoint ``key`` taken as fixed to ``body``."""
    X = model.points[key]
    if body == CHASSIS:
        return X
    X_ref = model.points[model.body_ref[body]]
    return poses.p[body] + poses.R[body] @ (X - X_ref)


def axis_of(model: Model, axis) -> Float[Array, "3"]:
    """Unit axis from a spec: a pair of point keys ``(from, to)`` or a fixed 3-vector."""
    if isinstance(axis, tuple) and len(axis) == 2 and isinstance(axis[0], str):
        return _unit(model.points[axis[1]] - model.points[axis[0]])
    return _unit(jnp.asarray(axis, dtype=float))


# --------------------------------------------------------------------------- joints


class AbstractJoint(eqx.Module):
    """A rigid joint: constraint equations ``g(poses) = 0`` (m; angles times 1 m)."""

    name: eqx.AbstractVar[str]

    @abc.abstractmethod
    def size(self) -> int: ...

    @abc.abstractmethod
    def residual(self, model: Model, poses: Poses) -> Float[Array, " k"]: ...


class Spherical(AbstractJoint):
    """Ball joint: the point ``key`` of body ``i`` coincides with that of body ``j``."""

    name: str = eqx.field(static=True)
    i: int = eqx.field(static=True)
    j: int = eqx.field(static=True)
    key: str = eqx.field(static=True)

    def size(self):
        return 3

    def residual(self, model, poses):
        return batch_residual(Spherical, model, extended(model, poses), [self])


class Inline(AbstractJoint):
    """Point ``key`` of body ``i`` stays on the line through it along ``axis`` (in ``j``)."""

    name: str = eqx.field(static=True)
    i: int = eqx.field(static=True)
    j: int = eqx.field(static=True)
    key: str = eqx.field(static=True)
    axis: tuple = eqx.field(static=True)
    hint: int = eqx.field(static=True)

    def size(self):
        return 2

    def residual(self, model, poses):
        return batch_residual(Inline, model, extended(model, poses), [self])


class Orientation(AbstractJoint):
    """Locks rotations of body ``i`` relative to body ``j``.

    ``free_axis`` ``None`` locks all three rotations; an axis spec leaves the rotation about
    that axis free (revolute); ``spin_axis`` leaves two rotations free and locks only the
    spin about the given axis (the extra equation of a universal joint).
    """

    name: str = eqx.field(static=True)
    i: int = eqx.field(static=True)
    j: int = eqx.field(static=True)
    kind: str = eqx.field(static=True)  # "fixed" | "revolute" | "universal"
    axis: tuple | None = eqx.field(static=True, default=None)
    hint: int = eqx.field(static=True, default=0)

    def size(self):
        return {"fixed": 3, "revolute": 2, "universal": 1}[self.kind]

    def residual(self, model, poses):
        return batch_residual(Orientation, model, extended(model, poses), [self])


class Distance(AbstractJoint):
    """Two-force member with ball ends: design distance between two points is kept."""

    name: str = eqx.field(static=True)
    i: int = eqx.field(static=True)
    key_i: str = eqx.field(static=True)
    j: int = eqx.field(static=True)
    key_j: str = eqx.field(static=True)

    def size(self):
        return 1

    def residual(self, model, poses):
        return batch_residual(Distance, model, extended(model, poses), [self])


# --------------------------------------------------------------------------- elements


class AbstractElement(eqx.Module):
    """An elastic element: generalized deflections ``d(poses)`` and ``dV/dd``.

    The residual collects ``-(dd/dq)^T dV/dd`` by one vector-Jacobian product over all
    elements, so every element is conservative by construction unless its law is not a
    gradient (none here is).
    """

    name: eqx.AbstractVar[str]

    @abc.abstractmethod
    def deflection(self, model: Model, poses: Poses) -> Float[Array, " k"]: ...

    @abc.abstractmethod
    def force(self, d: Float[Array, " k"]) -> Float[Array, " k"]: ...


class Bushing(AbstractElement):
    """6-DOF bushing between body ``i`` (the arm) and body ``j`` (the chassis) at ``key``.

    The bushing frame is fixed to body ``j`` and is computed from the hardpoints wherever the
    residual is evaluated (so a model moved in place and the same design rebuilt from its
    file have the same frame): local z along ``axis``; local x the unit component of the
    reference direction ``x_ref`` normal to z; local y = z x x. ``x_ref`` is an axis spec
    (a fixed 3-vector, or a pair of point keys ``(from, to)``), see :func:`bushing_frame`.
    Deflections: translation of the point ``key`` on ``i`` relative to the same point on
    ``j``, and the rotation vector of ``R_j^T R_i``, both in the bushing frame. Per axis
    either a linear rate or a tabulated curve (force in N against deflection in m, or moment
    in N*m against rad); the restoring force is ``-rate * deflection``.

    ``frame``: how ``x_ref`` was chosen (static, for messages): ``"given"`` (the config's
    ``x_axis`` / ``x_point``), ``"vertical"`` / ``"rearward"`` (the defaults for a horizontal
    or a near-vertical axis) or ``"any"`` (radially isotropic with its axis in the band where
    neither default applies: the frame does not change the forces).
    """

    name: str = eqx.field(static=True)
    i: int = eqx.field(static=True)
    j: int = eqx.field(static=True)
    key: str = eqx.field(static=True)
    axis: tuple = eqx.field(static=True)
    x_ref: tuple = eqx.field(static=True)
    k: Float[Array, "3"]  # N/m, local x, y, z
    kt: Float[Array, "3"]  # N*m/rad, about local x, y, z
    curves: tuple  # six entries, Curve or None (x, y, z, rx, ry, rz)
    frame: str = eqx.field(static=True, default="given")

    def deflection(self, model, poses):
        return batch_deflection(Bushing, model, extended(model, poses), [self])[0]

    def radially_isotropic(self) -> bool:
        """Equal linear radial rates (x, y; conical rx, ry) and no radial curves: the forces
        do not depend on the choice of the radial axes (evaluated at build time)."""
        import numpy as np

        k, kt = np.asarray(self.k), np.asarray(self.kt)
        curves = [self.curves[a] for a in (0, 1, 3, 4)]
        return bool(k[0] == k[1] and kt[0] == kt[1] and all(c is None for c in curves))

    def force(self, d):
        return batch_force(Bushing, [self], d[None])[0]


def _length(model, poses, i, key_i, j, key_j):
    d = world_point(model, poses, i, key_i) - world_point(model, poses, j, key_j)
    return jnp.sqrt(jnp.dot(d, d))


def _design_length(model, key_i, key_j):
    return jnp.sqrt(jnp.sum((model.points[key_i] - model.points[key_j]) ** 2))


class CoilSpring(AbstractElement):
    """Coil spring between two points; compressive force ``preload + rate * compression``.

    ``compression`` is the shortening from the design length (m). With a ``curve``, the
    compressive force is ``curve(compression)`` instead (the curve carries the preload).
    A spring given by free length has ``preload = rate * (free_length - design_length)``.
    """

    name: str = eqx.field(static=True)
    i: int = eqx.field(static=True)
    key_i: str = eqx.field(static=True)
    j: int = eqx.field(static=True)
    key_j: str = eqx.field(static=True)
    rate: Float[Array, ""]  # N/m
    preload: Float[Array, ""]  # N at design length
    curve: Curve | None
    L_design: Float[Array, ""]  # m, design length (kept as a leaf so preload is explicit)

    def deflection(self, model, poses):
        return jnp.stack([_length(model, poses, self.i, self.key_i, self.j, self.key_j)])

    def compressive_force(self, L):
        return -line_forces([self], jnp.reshape(L, (1,)))[0]

    def force(self, d):
        return line_forces([self], d)


class Stop(AbstractElement):
    """One-sided bump or rebound stop acting along the line between two points.

    Engages after ``clearance`` (m) of compression (bump) or extension (rebound) from the
    design length, with a C2 onset of ``width`` (m). Force = ``rate * penetration`` or
    ``curve(penetration)`` (N).
    """

    name: str = eqx.field(static=True)
    i: int = eqx.field(static=True)
    key_i: str = eqx.field(static=True)
    j: int = eqx.field(static=True)
    key_j: str = eqx.field(static=True)
    kind: str = eqx.field(static=True)  # "bump" | "rebound"
    clearance: Float[Array, ""]
    width: Float[Array, ""]
    rate: Float[Array, ""]
    curve: Curve | None
    L_design: Float[Array, ""]

    def deflection(self, model, poses):
        return jnp.stack([_length(model, poses, self.i, self.key_i, self.j, self.key_j)])

    def stop_force(self, L):
        f = line_forces([self], jnp.reshape(L, (1,)))[0]
        return -f if self.kind == "bump" else f

    def force(self, d):
        return line_forces([self], d)


class TorsionBar(AbstractElement):
    """Anti-roll bar: torsional rate between two halves turning about a common axis.

    Each half's angle about ``axis`` is read from the rotation of its arm (from ``pivot`` to
    ``arm`` hardpoint); the bar torque is ``rate * (angle_left - angle_right)``.
    """

    name: str = eqx.field(static=True)
    left: int = eqx.field(static=True)
    right: int = eqx.field(static=True)
    arm_keys: tuple = eqx.field(static=True)  # ((pivot_l, arm_l), (pivot_r, arm_r))
    axis: Float[Array, "3"]
    rate: Float[Array, ""]  # N*m/rad

    def deflection(self, model, poses):
        return batch_deflection(TorsionBar, model, extended(model, poses), [self])

    def force(self, d):
        return self.rate * d


class Steering(eqx.Module):
    """Rack-and-pinion steering with its compliance, held at the steering wheel.

    Hardy disc and torsion bar act in series between the held steering wheel and the
    pinion; the torsion-bar torque ``T = k_col * (phi_sw - 2 pi u / pinion_ratio)``
    (``u``: rack travel, m) is amplified by the EPS assist ``A(T)`` (both N*m) and the rack
    feels ``F = 2 pi / pinion_ratio * (T + A(T))`` toward +y.
    """

    rack: int = eqx.field(static=True)
    pinion_ratio: Float[Array, ""]  # m of rack travel per pinion revolution
    hardy_disc_rate: Float[Array, ""]  # N*m/rad
    torsion_bar_rate: Float[Array, ""]  # N*m/rad
    boost: Curve | None  # assist torque (N*m) against torsion-bar torque (N*m), odd

    @property
    def column_rate(self):
        return 1.0 / (1.0 / self.hardy_disc_rate + 1.0 / self.torsion_bar_rate)

    def gain(self):
        """Rack travel (m) per rad of steering-wheel angle with no load: p / (2 pi)."""
        return self.pinion_ratio / (2.0 * jnp.pi)

    def torsion_bar_torque(self, u, phi_sw):
        return self.column_rate * (phi_sw - u / self.gain())

    def rack_force(self, u, phi_sw):
        T = self.torsion_bar_torque(u, phi_sw)
        A = self.boost(T) if self.boost is not None else 0.0
        return (T + A) / self.gain()


class Wheel(eqx.Module):
    """One wheel: its carrier body, loaded radius, static alignment and optional tyre."""

    side: str = eqx.field(static=True)  # "left" | "right"
    carrier: int = eqx.field(static=True)
    center_key: str = eqx.field(static=True)
    loaded_radius: Float[Array, ""]  # m, wheel centre to ground at design
    toe: Float[Array, ""]  # rad at design, + toe-in
    camber: Float[Array, ""]  # rad at design, + top outward
    tyre_rate: Float[Array, ""] | None  # N/m; None: rigid, the driver acts on the centre

    @property
    def sign(self):
        return -1.0 if self.side == "left" else 1.0

    def spin_axis_design(self):
        """Outboard wheel spin axis at design (global)."""
        d, g = self.toe, self.camber
        s_left = jnp.stack([-jnp.sin(d) * jnp.cos(g), -jnp.cos(d) * jnp.cos(g), -jnp.sin(g)])
        return s_left if self.side == "left" else s_left * jnp.array([1.0, -1.0, 1.0])


# ``[vehicle]`` defaults (SI): what anti-dive / anti-lift / anti-squat and the Ackermann
# error need; the axle is a front axle unless ``axle = "rear"``.
DEFAULT_VEHICLE = {
    "wheelbase": 2.765,  # m
    "cg_height": 0.55,  # m
    "brake_front": 0.7,  # front axle's share of the braking force
    "drive_front": 1.0,  # front axle's share of the drive force (front-wheel drive)
}


AXLES = ("front", "rear")


class Vehicle(eqx.Module):
    """The vehicle around the axle (``[vehicle]``; SI): data, so differentiable and shared by
    one compilation whatever the values; `axle` (``"front"`` or ``"rear"``: which formulas
    of anti-dive, anti-lift and anti-squat apply) is static."""

    wheelbase: Float[Array, ""]
    cg_height: Float[Array, ""]
    brake_front: Float[Array, ""]
    drive_front: Float[Array, ""]
    axle: str = eqx.field(static=True)

    def __init__(
        self, wheelbase=None, cg_height=None, brake_front=None, drive_front=None, axle="front"
    ):
        if axle not in AXLES:
            from ._config import InputError

            raise InputError(f"jaxsusp.Vehicle: axle: expected 'front' or 'rear', got {axle!r}")
        self.axle = axle
        d = DEFAULT_VEHICLE
        self.wheelbase = jnp.asarray(d["wheelbase"] if wheelbase is None else wheelbase, float)
        self.cg_height = jnp.asarray(d["cg_height"] if cg_height is None else cg_height, float)
        self.brake_front = jnp.asarray(
            d["brake_front"] if brake_front is None else brake_front, float
        )
        self.drive_front = jnp.asarray(
            d["drive_front"] if drive_front is None else drive_front, float
        )


class Model(eqx.Module):
    """A whole axle: left corner, right corner, one rack, optional anti-roll bar.

    Built by :func:`jaxsusp.load` from a config, or directly for custom topologies.

    Static data (part of every compilation's key) is only what changes the structure or the
    formulas: the names, the template, the mode and the linear-algebra mode `linalg`
    (``"lapack"``, or ``"plain"`` for solves written in plain JAX, :mod:`jaxsusp._linalg`).
    """

    points: dict  # str -> Float[Array, "3"] (m, design, global)
    body_names: tuple = eqx.field(static=True)
    body_ref: tuple = eqx.field(static=True)  # reference hardpoint key per body
    joints: tuple
    elements: tuple
    steering: Steering
    wheels: tuple  # (Wheel left, Wheel right)
    info: tuple = eqx.field(static=True, default=())  # ((key, value), ...), hashable
    vehicle: Vehicle = eqx.field(default_factory=Vehicle)
    linalg: str = eqx.field(static=True, default="lapack")

    @property
    def plain(self) -> bool:
        """Whether the solves are traced as plain JAX (``linalg == "plain"``)."""
        return self.linalg == "plain"

    def meta(self, key, default=None):
        return dict(self.info).get(key, default)

    @property
    def steered(self) -> bool:
        """Whether the axle steers: tie rods to a rack. An unsteered axle (toe links to the
        body, or none) keeps a placeholder rack, a body on its steering column joined to
        nothing, so that every axle has one layout of unknowns; its rows and columns of C
        are zero and the values that need a rack are left out of the results
        (:data:`jaxsusp._outputs.STEERED_ONLY`)."""
        return self.meta("steered", True)

    @property
    def n_bodies(self) -> int:
        return len(self.body_names)

    @property
    def rack(self) -> int:
        return self.steering.rack

    def design_poses(self) -> Poses:
        p = jnp.stack([self.points[k] for k in self.body_ref])
        R = jnp.broadcast_to(jnp.eye(3), (self.n_bodies, 3, 3))
        return Poses(p=p, R=R)

    def element(self, name: str):
        for e in self.elements:
            if e.name == name:
                return e
        raise KeyError(name)

    def body(self, name: str) -> int:
        return self.body_names.index(name)


# --------------------------------------------------------------------------- batched evaluation
#
# Elements and joints of the most numerous kinds (bushings, ball joints, distance links) are
# evaluated together, vectorised over the elements: the traced graph (and so the compile
# time, and the cost of every Jacobian) then grows with the number of kinds, not of parts.
# The chassis is appended as the last pose, so CHASSIS = -1 indexes it directly.


def strong_floats(tree):
    """`tree` with every floating-point array leaf a float64 ``jax.Array`` that is not weakly
    typed (``jnp.asarray(0.5)`` is weak; a NumPy scalar is no ``jax.Array``). A weak and a
    strong leaf of one shape trace as different types, so a model loaded from a file and the
    same model moved by a design (``Design.apply``) would compile separately. The builder and
    :func:`jaxsusp.templates._builder.derived` return their models through this, and
    :func:`jaxsusp.solve` and :func:`jaxsusp.continuation` (so every sweep) pass the model they
    are given through it before compiling (a tree walk, about 0.3 ms on the five-link)."""

    def strong(x):
        if isinstance(x, jax.Array):
            t = jax.typeof(x)
            if t.dtype == jnp.float64 and not t.weak_type:
                return x  # the common case (traced too), at no cost and no operation
        elif not isinstance(x, (np.ndarray, np.generic)):
            return x
        if jnp.issubdtype(x.dtype, jnp.floating):
            return jnp.asarray(x, dtype=jnp.float64)
        return x

    return jax.tree_util.tree_map(strong, tree)


def extended(model: Model, poses: Poses):
    """Poses with the chassis appended, and the design reference points (chassis: 0)."""
    p = jnp.concatenate([poses.p, jnp.zeros((1, 3))])
    R = jnp.concatenate([poses.R, jnp.eye(3)[None]])
    ref = jnp.stack([model.points[k] for k in model.body_ref] + [jnp.zeros(3)])
    return p, R, ref


def _world_points(ext, bodies, X):
    p, R, ref = ext
    return ix.rows(p, bodies) + jnp.einsum(
        "nij,nj->ni", ix.rows(R, bodies), X - ix.rows(ref, bodies)
    )


def _points(model, keys):
    return jnp.stack([model.points[k] for k in keys])


def _axes(model, specs):
    return jnp.stack([axis_of(model, a) for a in specs])


def bushing_frame(axes, refs):
    """Bushing frames (n, 3, 3), columns local x, y, z: z along ``axes``; x the unit
    component of ``refs`` normal to z; y = z x x. Continuous (and differentiable) in both
    wherever ``refs`` is not parallel to ``axes``."""
    b1 = refs - jnp.sum(refs * axes, axis=-1, keepdims=True) * axes
    b1 = b1 / jnp.linalg.norm(b1, axis=-1, keepdims=True)
    b2 = jnp.cross(axes, b1)
    return jnp.stack([b1, b2, axes], axis=-1)


def _pair(items, bodies):
    """Body indices into ``ext`` of the two ends of each item: its own ``i`` and ``j``, or
    ``bodies`` (two index arrays) where ``ext`` holds the items' bodies in another order
    (the assembled Jacobian's per-item poses, :mod:`jaxsusp._assembly`)."""
    if bodies is None:
        return [it.i for it in items], [it.j for it in items]
    return bodies


class EquationRows(eqx.Module):
    """The equations of Inline or Orientation joints (one kind), one row per equation, in the
    joints' order: ``g = (R_i a) . (R_j b)`` (Orientation) or ``g = (x_i - x_j) . (R_j b)``
    (Inline, ``x`` the point ``keys`` on each body), with ``a`` (m, 3) fixed to body ``i`` and
    ``b`` (m, 3) to body ``j`` (design frame, so that ``R = I`` at design)."""

    i: tuple = eqx.field(static=True)
    j: tuple = eqx.field(static=True)
    keys: tuple = eqx.field(static=True)
    a: Float[Array, "m 3"]
    b: Float[Array, "m 3"]


def equation_rows(kind, model: Model, joints) -> EquationRows:
    """:class:`EquationRows` of `joints` (all of `kind`: :class:`Inline` or
    :class:`Orientation`). The axes and their perpendicular pairs are computed together,
    one vectorised evaluation for all joints."""
    specs = [j for j in joints if kind is Inline or j.kind != "fixed"]
    if specs:
        A = jnp.stack([axis_of(model, j.axis) for j in specs])
        E = jnp.eye(3)[np.asarray([j.hint for j in specs])]
        B1 = jnp.cross(A, E)
        B1 = B1 / jnp.linalg.norm(B1, axis=-1, keepdims=True)
        B2 = jnp.cross(A, B1)
        table = jnp.concatenate([jnp.eye(3), A, B1, B2])
    else:
        table = jnp.eye(3)
    n = len(specs)
    at = {id(j): k for k, j in enumerate(specs)}
    ia, ib, I, J, keys = [], [], [], [], []
    for j in joints:
        if kind is Inline:
            k = at[id(j)]
            pairs = [(0, 3 + n + k), (0, 3 + 2 * n + k)]  # a unused
        elif j.kind == "fixed":
            pairs = [(0, 1), (1, 2), (2, 0)]
        else:
            k = at[id(j)]
            ax, b1, b2 = 3 + k, 3 + n + k, 3 + 2 * n + k
            pairs = [(ax, b1), (ax, b2)] if j.kind == "revolute" else [(b2, b1)]
        for pa, pb in pairs:
            ia.append(pa)
            ib.append(pb)
            I.append(j.i)
            J.append(j.j)
            keys.append(getattr(j, "key", None))
    return EquationRows(tuple(I), tuple(J), tuple(keys), ix.rows(table, ia), ix.rows(table, ib))


def batch_residual(kind, model: Model, ext, joints, bodies=None):
    """Stacked residuals of joints of one kind (same order as ``joints``). For
    :class:`Inline` and :class:`Orientation` joints ``bodies`` (if given) index the ends of
    each equation (:func:`equation_rows`), not of each joint."""
    if kind in (Inline, Orientation):
        rows = equation_rows(kind, model, joints)
        I, J = (rows.i, rows.j) if bodies is None else bodies
        _, R, _ = ext
        b = jnp.einsum("nab,nb->na", ix.rows(R, J), rows.b)
        if kind is Orientation:
            a = jnp.einsum("nab,nb->na", ix.rows(R, I), rows.a)
            return jnp.sum(a * b, axis=-1)
        X = _points(model, rows.keys)
        d = _world_points(ext, I, X) - _world_points(ext, J, X)
        return jnp.sum(d * b, axis=-1)
    I, J = _pair(joints, bodies)
    if kind is Spherical:
        X = _points(model, [j.key for j in joints])
        xi = _world_points(ext, I, X)
        xj = _world_points(ext, J, X)
        return (xi - xj).reshape(-1)
    if kind is Distance:
        Xi = _points(model, [j.key_i for j in joints])
        Xj = _points(model, [j.key_j for j in joints])
        L0 = jnp.linalg.norm(Xi - Xj, axis=-1)
        d = _world_points(ext, I, Xi) - _world_points(ext, J, Xj)
        return (jnp.sum(d * d, axis=-1) - L0**2) / (2.0 * L0)
    raise TypeError(kind)


def torsion_arms(model: Model, bars):
    """Per anti-roll bar (:class:`TorsionBar`): its unit axis ``a`` (k, 3) and each half's
    design arm from pivot to arm hardpoint normal to ``a`` (k, 2, 3)."""
    a = jnp.stack([_unit(e.axis) for e in bars])
    u0 = jnp.stack(
        [jnp.stack([model.points[t] - model.points[f] for f, t in e.arm_keys]) for e in bars]
    )
    return a, u0 - jnp.sum(u0 * a[:, None], axis=-1, keepdims=True) * a[:, None]


def torsion_angle(a, u0, R):
    """A bar half's angle about ``a`` (rad): of its arm ``u0`` turned by ``R``."""
    u = jnp.einsum("...ij,...j->...i", R, u0)
    return jnp.arctan2(jnp.sum(a * jnp.cross(u0, u), axis=-1), jnp.sum(u0 * u, axis=-1))


def batch_deflection(kind, model: Model, ext, elems, bodies=None):
    if kind is TorsionBar:
        _, R, _ = ext
        L, Rt = ([e.left for e in elems], [e.right for e in elems]) if bodies is None else bodies
        a, u0 = torsion_arms(model, elems)
        tl = torsion_angle(a, u0[:, 0], ix.rows(R, L))
        tr = torsion_angle(a, u0[:, 1], ix.rows(R, Rt))
        return tl - tr
    if kind is Bushing:
        p, R, _ = ext
        X = _points(model, [e.key for e in elems])
        I, J = _pair(elems, bodies)
        B = bushing_frame(
            _axes(model, [e.axis for e in elems]), _axes(model, [e.x_ref for e in elems])
        )
        Rj = ix.rows(R, J)
        Ri = ix.rows(R, I)
        d = _world_points(ext, I, X) - _world_points(ext, J, X)
        BtRjt = jnp.einsum("nki,nlk->nil", B, Rj)  # B^T Rj^T
        trans = jnp.einsum("nil,nl->ni", BtRjt, d)
        rel = jnp.einsum("nki,nkj->nij", Rj, Ri)  # Rj^T Ri
        rot = jnp.einsum("nki,nk->ni", B, jax.vmap(log_so3)(rel))  # B^T log(Rj^T Ri)
        return jnp.concatenate([trans, rot], axis=1)  # (n, 6)
    raise TypeError(kind)


def batch_force(kind, elems, d):
    if kind is TorsionBar:
        return jnp.stack([jnp.asarray(e.rate, d.dtype) for e in elems]) * d
    if kind is Bushing:
        rates = jnp.stack([jnp.concatenate([e.k, e.kt]) for e in elems])
        f = rates * d
        at = [(n, a) for n, e in enumerate(elems) for a, c in enumerate(e.curves) if c is not None]
        if at:
            n, a = np.asarray(at).T
            flat = n * f.shape[1] + a
            q = ix.rows(d.reshape(-1), flat)
            f = ix.set_rows(f.reshape(-1), flat, evaluate([elems[k].curves[b] for k, b in at], q))
            f = f.reshape(d.shape)
        return f
    raise TypeError(kind)


LINE_ELEMENTS = (CoilSpring, Stop)


def split_lines(elems):
    """``(lines, others)``: the springs and stops among `elems` (evaluated together by
    :func:`line_lengths` and :func:`line_forces`) and the rest, in their order."""
    lines = [e for e in elems if isinstance(e, LINE_ELEMENTS)]
    return lines, [e for e in elems if not isinstance(e, LINE_ELEMENTS)]


def line_lengths(model: Model, ext, lines):
    """Lengths (m,) of springs and stops between their two points (``ext``: :func:`extended`)."""
    xi = _world_points(ext, [e.i for e in lines], _points(model, [e.key_i for e in lines]))
    xj = _world_points(ext, [e.j for e in lines], _points(model, [e.key_j for e in lines]))
    d = xi - xj
    return jnp.sqrt(jnp.sum(d * d, axis=-1))


def line_forces(lines, L):
    """``dV/dL`` (m,) of springs and stops at lengths ``L`` (m,), evaluated together (one
    trace per kind and law): the law of every spring and stop (their ``force``,
    ``compressive_force`` and ``stop_force`` call this). A spring's compressive force is
    ``preload + rate * compression`` or ``curve(compression)``; a stop's is ``rate * pen`` or
    ``curve(pen)`` with ``pen`` the smoothed penetration past its clearance."""
    out = jnp.zeros(len(lines), L.dtype)

    def kinds(cls, curve):
        return np.asarray(
            [
                k
                for k, e in enumerate(lines)
                if isinstance(e, cls) and (e.curve is not None) == curve
            ],
            int,
        )

    def leaf(idx, name):
        return jnp.stack([jnp.asarray(getattr(lines[k], name), L.dtype) for k in idx])

    for curve in (False, True):
        idx = kinds(CoilSpring, curve)
        if idx.size:
            c = leaf(idx, "L_design") - ix.rows(L, idx)
            if curve:
                f = evaluate([lines[k].curve for k in idx], c)
            else:
                f = leaf(idx, "preload") + leaf(idx, "rate") * c
            out = ix.set_rows(out, idx, -f)
        idx = kinds(Stop, curve)
        if idx.size:
            bump = np.asarray([lines[k].kind == "bump" for k in idx])
            gap = leaf(idx, "L_design") - ix.rows(L, idx)
            travel = jnp.where(bump, gap, -gap)
            pen = smooth_ramp(travel - leaf(idx, "clearance"), leaf(idx, "width"))
            f = evaluate([lines[k].curve for k in idx], pen) if curve else leaf(idx, "rate") * pen
            # Bump stops push the ends apart (dV/dL < 0), rebound stops pull them together.
            out = ix.set_rows(out, idx, jnp.where(bump, -f, f))
    return out


BATCHED_JOINTS = (Spherical, Distance)
BATCHED_ELEMENTS = (Bushing, TorsionBar)
# Joints whose equations are evaluated together per kind, one row per equation, though their
# multipliers keep the order of the other joints (after the batched kinds).
ROW_JOINTS = (Inline, Orientation)


def rest_residuals(model: Model, ext, poses: Poses, joints):
    """The residuals of `joints` (not of the batched kinds) concatenated in their order: the
    :data:`ROW_JOINTS` kinds evaluated together per kind, any other through its own
    ``residual``."""
    parts, where = [], []
    sizes = [j.size() for j in joints]
    starts = np.cumsum([0] + sizes)
    for kind in ROW_JOINTS:
        idx = [k for k, j in enumerate(joints) if type(j) is kind]
        if idx:
            parts.append(batch_residual(kind, model, ext, [joints[k] for k in idx]))
            where += [np.arange(starts[k], starts[k + 1]) for k in idx]
    for k, j in enumerate(joints):
        if type(j) not in ROW_JOINTS:
            parts.append(j.residual(model, poses))
            where.append(np.arange(starts[k], starts[k + 1]))
    if not parts:
        return jnp.zeros((0,))
    order = np.argsort(np.concatenate(where), kind="stable")
    return jnp.concatenate(parts)[order]


def grouped(items, batched):
    """Split into ``[(kind, [items...]), ...]`` batches and a list of the rest, stable order."""
    groups: dict = {}
    rest = []
    for it in items:
        if type(it) in batched:
            groups.setdefault(type(it), []).append(it)
        else:
            rest.append(it)
    return list(groups.items()), rest
