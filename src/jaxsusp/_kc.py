"""Standard K&C outputs (Adams/Car conventions) from the compliance matrix at a state.

Every gradient-type value (bump steer, wheel rate, roll-centre height, anti-dive, compliance
steer) is the *tangent* of the equilibrium, read from ``C``, not a finite difference along a
sweep, so it exists at every operating point of every load case, is exact, and is
differentiable. The tests compare each against finite differences along a sweep.

Wheel travel tangents. With ``Z`` the 2 x 2 block of ``C`` for the two vertical wheel-centre
DOFs (3 and 9), a travel pattern ``v`` (parallel ``(1, 1)``, opposite ``(1, -1)``) needs the
vertical force increments ``a = Z^-1 v`` (N per m of travel), and moves every DOF by
``T = C[:, (3, 9)] a``. So, per side (right wheel: the same on the mirrored axle):

- ``wheel_rate = a_1`` for parallel travel (the roll bar does not act), ``ride_rate`` is it in
  series with the tyre rate (equal to the wheel rate when the tyre is rigid);
- ``bump_steer = d toe / d z`` and ``bump_camber = d camber / d z`` along ``T`` (parallel);
- the contact patch (on the ground below the wheel centre, SPEC section 3) moves with
  ``v_cp = T_trans + T_rot x (-R e_z)``; anti-dive (outboard brakes: the braking force acts
  at the contact patch) is ``-v_cp,x / v_cp,z * L / h * brake_front * 100`` % and anti-lift
  (driven wheel, drive torque reacted by the body: force at the wheel centre) is
  ``-v_wc,x / v_wc,z * L / h * drive_front * 100`` %, with wheelbase ``L``, centre-of-gravity
  height ``h`` and the front axle's shares of braking and drive force from ``[vehicle]``; on
  a rear axle (``[vehicle] axle = "rear"``) anti-lift is braking's, ``+v_cp,x / v_cp,z * L /
  h * (1 - brake_front) * 100``, and anti-squat acceleration's, ``+v_wc,x / v_wc,z * L / h *
  (1 - drive_front) * 100`` (:func:`_anti`);
- axle: roll-centre height is where the front-view lines through each contact patch,
  perpendicular to its velocity in parallel travel (the lines through the wheels' instant
  centres), intersect, measured from the ground under the wheels; roll rate is the roll moment
  per roll angle in opposite travel, ``t^2 (a_L - a_R) / 4`` with ``t`` the wheel-centre track.

Roll (Adams/Car and MotionView: opposing unit vertical forces, up at the reported wheel and
down at the other, both wheels free): the axle rolls by ``dz / t`` with
``dz = C(3,3) - C(3,9) - C(9,3) + C(9,9) + 1/k_t + 1/k_t'`` (the contact patches' height
difference, tyres included) and ``t`` the wheel-centre track; per radian of that roll, roll
steer is the toe change (+ toe-in) and roll camber the camber change (+ top outward, to the
body), both of the wheel that moves up (roll caster, like bump caster, is a slope along a
sweep: :func:`jaxsusp._characteristics.caster_slopes`). Total roll rate is ``t^2 / dz``
(the suspension's roll rate in series with the tyres'). With the extended matrix
(:func:`jaxsusp.compliance_matrix` ``spring_locks=True``): the spring's motion ratio, its
compression per wheel travel in parallel travel. Wheel-centre stiffnesses are ``1 / C(i,i)``
(this wheel loaded alone; the other free, the steering wheel held), the longitudinal
compliances the wheel centre's x displacement per unit x force at the wheel centre
(``C(1,1)``) and at the contact patch (``C(1,1) - R C(1,5)``). Swing arms (MotionView):
the front-view instant centre of the wheel centre in parallel travel (its velocity ``v`` and
the carrier's rotation ``w`` along ``T``) lies at ``(-v_z, v_y) / w_x`` from the wheel centre
in (y, z), the side-view one at ``(v_z, -v_x) / w_y`` in (x, z); a swing arm's length is the
distance from the wheel centre to it (+ when it is inboard, resp. rearward), its angle that of
the line to it above the horizontal. The steering ratio is the
steering-wheel angle through the rack (rack travel over the pinion's gain: the torsion bar
untwisted) per this wheel's steer, for a rack force with the wheel heights held (the pads,
tyres in series: vertical forces ``-(Z + K_t^-1)^-1 C[(3, 9), 14]``).

Compliance steer and camber (Adams/Car static-load definitions, both wheels loaded alike; in the
reported side's frame, so a symmetric axle gives equal left and right values). "Steer" is the
wheel's rotation about +z (``C(6, j)``), "camber" its rotation about +x (``C(4, j)``, + top
outward for the left wheel); per unit load on both wheels:

- aligning-torque steer ``C(6,6) + C(6,12)`` and camber ``C(4,6) + C(4,12)`` (deg/kN*m);
- lateral-force steer / camber, a lateral force ``F_y`` at both contact patches (toward +y: the
  inboard side of the left wheel), ``C(6,2) + R C(6,4) + C(6,8) + R' C(6,10)`` (deg/kN);
- braking-force steer / camber, a braking force ``F_x`` (+x, rearward) at both contact patches,
  ``C(6,1) - R C(6,5) + C(6,7) - R' C(6,11)`` (deg/kN).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from . import _indexing as ix
from ._linalg import solve
from ._rotation import skew
from ._units import MM, RAD2DEG

FAR = 1000.0  # m: a swing arm longer than this is NaN (the instant centre at infinity)


def vehicle(model) -> dict:
    """Vehicle data for anti-dive / anti-lift / anti-squat and Ackermann (SI; arrays:
    ``model.vehicle``); ``rear`` is 1.0 for a rear axle, else 0.0 (a Python number: static)."""
    v = model.vehicle
    return {
        "wheelbase": v.wheelbase,
        "cg_height": v.cg_height,
        "brake_front": v.brake_front,
        "drive_front": v.drive_front,
        "rear": 1.0 if v.axle == "rear" else 0.0,
    }


def toe_camber(s: Float[Array, "3"]) -> Float[Array, "2"]:
    """Toe (+ toe-in) and camber (+ top outward), rad, of a left-wheel outboard spin axis."""
    toe = jnp.arctan2(-s[0], -s[1])
    camber = jnp.arcsin(jnp.clip(-s[2], -1.0, 1.0))
    return jnp.stack([toe, camber])


def alignment_rows(s: Float[Array, "3"]) -> Float[Array, "2 3"]:
    """d(toe, camber)/d(rotation increment about the global axes), (2, 3): a rotation
    ``theta`` moves the axis by ``theta x s = -[s]x theta``."""
    return jax.jacfwd(toe_camber)(s) @ -skew(s)


IZ = np.array([2, 8])  # the wheels' vertical DOFs


def _zz(C):
    """``C[iz][:, iz]``: the block of the wheels' vertical DOFs."""
    return ix.rows(ix.rows(C, IZ), IZ, axis=1)


def _travel(Cs, v):
    a = solve(_zz(Cs), v)
    return ix.rows(Cs, IZ, axis=1) @ a, a


def locked_twist(Cx: Float[Array, "24 24"]) -> Float[Array, "6"]:
    """The left carrier's twist (wheel-centre translation, rotation) per unit rack force with
    both spring lengths held: Adams/Car's "instant axis" steering motion. The lock forces
    ``lam`` solve ``Cx[locks, 13] + Cx[locks, locks] lam = 0``."""
    lock = slice(18, 20)
    # `solve`, not `jnp.linalg.solve`: batched (a sweep's steps, a `vmap` over designs) the
    # latter is jaxlib's LAPACK LU, which splits the batch over XLA's thread pool and can
    # hang the process (jaxsusp._linalg); a 2 x 2 system is eliminated in plain JAX.
    lam = -solve(Cx[lock, lock], Cx[lock, 13])
    return Cx[:6, 13] + Cx[:6, lock] @ lam


def _flex(tyre_rate):
    """A tyre's vertical compliance (m/N); 0 for a rigid one."""
    return 0.0 if tyre_rate is None else 1.0 / tyre_rate


def side_kc(
    Cs: Float[Array, "18 18"],
    R: Float[Array, ""],
    R_other: Float[Array, ""],
    spin_axis: Float[Array, "3"],
    tyre_rate: Float[Array, ""] | None,
    veh: dict,
    Cx: Float[Array, "24 24"] | None = None,
    track: Float[Array, ""] | None = None,
    tyre_rate_other: Float[Array, ""] | None = None,
    gain: Float[Array, ""] | None = None,
) -> dict:
    """K&C values of the left wheel of ``Cs`` (SI; the right wheel passes the mirrored C).

    ``spin_axis``: that wheel's outboard spin axis (left-wheel frame), ``R`` / ``R_other``:
    loaded radii of this and the other wheel (m). With ``Cx`` (the extended matrix, same
    frame), ``track`` (wheel centres, m) and the other wheel's tyre rate, also the roll
    coefficients, the spring's motion ratio and the wheel-centre stiffnesses (module doc).
    """
    out = _side_tangents(Cs, R, R_other, spin_axis, tyre_rate, veh)
    if Cx is None or track is None:
        return out
    G = alignment_rows(spin_axis)
    # Roll (Adams/Car, MotionView): opposing unit vertical forces, up at this wheel, down at
    # the other; the axle rolls by the difference of the contact patches' heights (tyres
    # included) over the track.
    dz = Cs[2, 2] - Cs[2, 8] - Cs[8, 2] + Cs[8, 8] + _flex(tyre_rate) + _flex(tyre_rate_other)
    roll = dz / track  # rad per N
    rot = Cs[3:6, 2] - Cs[3:6, 8]
    Tx = ix.rows(Cx, IZ, axis=1) @ solve(_zz(Cs), jnp.array([1.0, 1.0]))
    # Steering with the wheel heights held (the pads, tyres in series): a rack force with the
    # vertical forces that keep both pads in place.
    pads = _zz(Cs) + jnp.diag(jnp.stack([_flex(tyre_rate), _flex(tyre_rate_other)]))
    S = Cs[:, 13] + ix.rows(Cs, IZ, axis=1) @ -solve(pads, ix.rows(Cs[:, 13], IZ))
    steer = -(G[0] @ S[3:6])  # + turning left (this side's frame): minus the toe change
    patch = jnp.zeros(18).at[0].set(1.0).at[4].set(-R)  # +x force at the contact patch
    # Jacking: the vertical force change at this wheel's pad per lateral force at both
    # contact patches, the pads held (a K&C rig's lateral test).
    lateral = jnp.zeros(18).at[1].set(1.0).at[3].set(R).at[7].set(1.0).at[9].set(R_other)
    jack = -solve(pads, ix.rows(Cs, IZ) @ lateral)
    # Swing arms: the instant centres of the wheel-centre motion in parallel travel, in the
    # front view (y, z: rotation about x) and the side view (x, z: rotation about y).
    T, _ = _travel(Cs, jnp.array([1.0, 1.0]))
    v, w = T[0:3], T[3:6]
    # An instant centre beyond FAR: the wheel centre translates in that view (parallel
    # arms); its swing arm is not defined (NaN, not the rounding noise of a near-zero turn).
    arms = {}
    for name, r, wi in (
        ("fvsa", jnp.stack([-v[2], v[1]]), w[0]),  # (IC - wheel centre) * w_x: (y, z)
        ("svsa", jnp.stack([v[2], -v[0]]), w[1]),  # (IC - wheel centre) * w_y: (x, z)
    ):
        ok = jnp.abs(wi) * FAR > jnp.linalg.norm(r)
        d = r / jnp.where(ok, wi, 1.0)
        arms[f"{name}_length_mm"] = jnp.where(ok, jnp.sign(d[0]) * jnp.linalg.norm(d) / MM, jnp.nan)
        arms[f"{name}_angle_deg"] = jnp.where(
            ok, jnp.arctan2(d[1], jnp.abs(d[0])) * RAD2DEG, jnp.nan
        )
    out.update(arms)
    out.update(
        {
            "roll_steer_deg_per_deg": G[0] @ rot / roll,
            "roll_camber_deg_per_deg": G[1] @ rot / roll,
            "steering_ratio_deg_per_deg": S[13] / gain / steer if gain is not None else jnp.nan,
            "jacking_force_N_per_kN": jack[0] * 1e3,
            "spring_motion_ratio_mm_per_mm": -Tx[18],
            "damper_motion_ratio_mm_per_mm": -Tx[20],
            "arb_link_motion_ratio_mm_per_mm": Tx[22],
            "wheel_center_x_stiffness_N_per_mm": MM / Cs[0, 0],
            "wheel_center_y_stiffness_N_per_mm": MM / Cs[1, 1],
            "wheel_center_z_stiffness_N_per_mm": MM / Cs[2, 2],
            "longitudinal_compliance_wc_mm_per_kN": Cs[0, 0] / MM * 1e3,
            "longitudinal_compliance_cp_mm_per_kN": Cs[0] @ patch / MM * 1e3,
        }
    )
    return out


def _anti(cp: Float[Array, ""], wc: Float[Array, ""], veh: dict) -> dict:
    """Anti-dive, anti-lift and anti-squat (%) from the side-view path slopes dx/dz of the
    contact patch (`cp`) and the wheel centre (`wc`) in parallel travel, each times L / h * 100
    (Adams/Car's definitions for an independent suspension, outboard brakes, inboard drive).
    Front axle: anti-dive (braking) ``-cp * brake_front``, anti-lift (acceleration)
    ``-wc * drive_front``; a rear axle's wheel has to move the other way (x is rearward):
    anti-lift (braking) ``cp * (1 - brake_front)``, anti-squat (acceleration)
    ``wc * (1 - drive_front)``. The value an axle does not have is NaN."""
    nan = jnp.full_like(cp, jnp.nan)
    if veh["rear"]:
        return {
            "anti_dive_pct": nan,
            "anti_lift_pct": cp * (1.0 - veh["brake_front"]),
            "anti_squat_pct": wc * (1.0 - veh["drive_front"]),
        }
    return {
        "anti_dive_pct": -cp * veh["brake_front"],
        "anti_lift_pct": -wc * veh["drive_front"],
        "anti_squat_pct": nan,
    }


def _side_tangents(Cs, R, R_other, spin_axis, tyre_rate, veh) -> dict:
    T, a = _travel(Cs, jnp.array([1.0, 1.0]))
    G = alignment_rows(spin_axis)
    wr = a[0]
    ride = wr if tyre_rate is None else wr * tyre_rate / (wr + tyre_rate)
    w, v = T[3:6], T[0:3]
    v_cp = v + jnp.cross(w, jnp.array([0.0, 0.0, -R]))
    k = veh["wheelbase"] / veh["cg_height"] * 100.0

    e = jnp.eye(18)
    braking = e[0] - R * e[4] + e[6] - R_other * e[10]
    lateral = e[1] + R * e[3] + e[7] + R_other * e[9]
    torque = e[5] + e[11]
    per_kN = RAD2DEG * 1e3
    return {
        "bump_steer_deg_per_mm": G[0] @ w * RAD2DEG * MM,
        "bump_camber_deg_per_mm": G[1] @ w * RAD2DEG * MM,
        "wheel_rate_N_per_mm": wr * MM,
        "ride_rate_N_per_mm": ride * MM,
        **_anti(v_cp[0] / v_cp[2] * k, v[0] / v[2] * k, veh),
        "aligning_torque_steer_deg_per_kNm": Cs[5] @ torque * per_kN,
        "aligning_torque_camber_deg_per_kNm": Cs[3] @ torque * per_kN,
        "lateral_force_steer_deg_per_kN": Cs[5] @ lateral * per_kN,
        "lateral_force_camber_deg_per_kN": Cs[3] @ lateral * per_kN,
        "braking_force_steer_deg_per_kN": Cs[5] @ braking * per_kN,
        "braking_force_camber_deg_per_kN": Cs[3] @ braking * per_kN,
    }


def axle_kc(
    C: Float[Array, "18 18"],
    wc: Float[Array, "2 3"],
    R: Float[Array, "2"],
    tyre_rates: tuple = (None, None),
) -> dict:
    """Axle values from the global ``C``: roll-centre height, roll rate (of the suspension,
    and in all with the tyres), wheel-centre track.

    ``wc``: (2, 3) wheel-centre positions (m), ``R``: (2,) loaded radii (m), ``tyre_rates``:
    the wheels' (N/m, ``None``: rigid).
    """
    T, _ = _travel(C, jnp.array([1.0, 1.0]))
    cp = wc - jnp.stack([jnp.zeros(2), jnp.zeros(2), R], axis=1)
    vel = []
    for i in range(2):
        v, w = T[6 * i : 6 * i + 3], T[6 * i + 3 : 6 * i + 6]
        vel.append(v + jnp.cross(w, jnp.array([0.0, 0.0, -R[i]])))
    # Lines (P - cp_i) . (v_y, v_z)_i = 0 in the front view (y, z).
    A = jnp.stack([vel[0][1:], vel[1][1:]])
    b = jnp.stack([cp[0, 1:] @ vel[0][1:], cp[1, 1:] @ vel[1][1:]])
    y_rc, z_rc = solve(A, b)
    ground = 0.5 * (cp[0, 2] + cp[1, 2])
    t = wc[1, 1] - wc[0, 1]
    _, a = _travel(C, jnp.array([1.0, -1.0]))
    roll = t**2 * (a[0] - a[1]) / 4.0  # N*m/rad
    # With the tyres: opposing unit forces at the contact patches roll the axle by the
    # patches' height difference over the track (Adams/Car's total roll rate).
    dz = C[2, 2] - C[2, 8] - C[8, 2] + C[8, 8] + sum(_flex(k) for k in tyre_rates)
    # Force-based roll centre (K&C rig): a lateral force at both contact patches with the
    # pads held changes the vertical forces by dF; each wheel's ground-force increment
    # (1, dF_i) acts along a front-view line through its contact patch, and the lines meet
    # at the force-based roll centre.
    e = jnp.eye(18)
    lateral = e[1] + R[0] * e[3] + e[7] + R[1] * e[9]
    pads = _zz(C) + jnp.diag(jnp.stack([_flex(k) for k in tyre_rates]))
    dF = -solve(pads, ix.rows(C, IZ) @ lateral)
    # cp_0 + s_0 (1, dF_0) = cp_1 + s_1 (1, dF_1)
    M = jnp.array([[1.0, -1.0], [dF[0], -dF[1]]])
    s = solve(M, cp[1, 1:] - cp[0, 1:])
    y_f, z_f = cp[0, 1] + s[0], cp[0, 2] + s[0] * dF[0]
    return {
        "force_roll_center_height_mm": (z_f - ground) / MM,
        "force_roll_center_y_mm": y_f / MM,
        "roll_center_height_mm": (z_rc - ground) / MM,
        "roll_center_y_mm": y_rc / MM,
        "roll_rate_Nmm_per_deg": roll * 1e3 / RAD2DEG,
        "total_roll_rate_Nmm_per_deg": t**2 / dz * 1e3 / RAD2DEG,
        "track_mm": t / MM,
    }
