"""Characteristic values of the kinematic and elastic steering axes (paper eq. 6-9, 12-14).

For the left wheel, with ``c[i, j]`` the 1-based entries of the compliance matrix and ``R``
the loaded radius:

- kinematic steering axis, from ``d_rack,ty = 0`` (steering feedback):
  ``r_k = (c14,1 - c14,5 R) / c14,6``, ``n_k = (c14,2 + c14,4 R) / c14,6``,
  ``p_k = -c14,3 / c14,6``, kingpin offset ``c14,1 / c14,6``, caster offset
  ``c14,2 / c14,6``, ``i_steer = c14,14 / c6,14``;
- elastic steering axis / toe neutral point, from ``d_wheel,left,rz = 0`` (toe):
  ``r_e = (c6,1 - c6,5 R) / c6,6``, ``n_e = (c6,2 + c6,4 R) / c6,6``,
  ``p_e = -c6,3 / c6,6``, and ``c6,6``.

``n_e`` uses the sign convention of ``n_k`` (+ = ahead of the contact patch); the paper
prints it with the opposite sign. Lateral values are + inboard of the contact patch.

The right wheel uses the same formulas on the mirror image of the axle (``mirrored``), so a
mirror-symmetric axle gives equal values on both sides.

The C-based axis's inclinations and wheel-centre offsets are ``kpi_k_deg``,
``caster_k_deg``, ``kingpin_offset_k_mm`` and ``caster_offset_k_mm``: the screw axis of the
wheel-carrier motion that a rack force causes (column 14 of ``C``), with the wheels free
vertically under their loads, so that it includes the coupling of steer and travel through
the spring and the load stiffness.

Adams/Car's steer axis (:func:`steer_axis_values`) gives ``kpi_deg``, ``caster_deg``,
``scrub_radius_mm``, ``caster_trail_mm``, ``kingpin_offset_mm`` and ``caster_offset_mm``: the
instantaneous screw axis of the wheel carrier for a rack force with the suspension travel
locked (Adams/Car's "instant axis" method: a lock that "actually locks the spring travel";
here the length of each corner's coil spring, from the extended compliance matrix). On a
kinematic double wishbone it is the line through the ball joints, on a kinematic MacPherson
the line from the top mount to the lower ball joint, whatever the loads.

Toe and camber come from the wheel's spin axis.
"""

import jax.numpy as jnp
from jaxtyping import Array, Float

from ._compliance import arb_links, compliance_matrix, damper_lines, mirrored
from ._equilibrium import State, loaded_radius
from ._kc import axle_kc, locked_twist, side_kc, toe_camber, vehicle
from ._model import Model
from ._outputs import BY_KEY, model_keys
from ._units import DEG, MM, RAD2DEG
from ._xla import jit


def steering_axis_values(
    C: Float[Array, "18 18"], R: Float[Array, ""], steered: bool = True
) -> dict:
    """Kinematic and elastic steering-axis values from a left-wheel ``C`` (SI) and ``R`` (m);
    without `steered` (an axle without a rack) the elastic ones alone."""
    c = lambda i, j: C[i - 1, j - 1]  # noqa: E731  (1-based, as printed in the paper)
    elastic = {
        "r_e_mm": (c(6, 1) - c(6, 5) * R) / c(6, 6) / MM,
        "n_e_mm": (c(6, 2) + c(6, 4) * R) / c(6, 6) / MM,
        "p_e_mm": -c(6, 3) / c(6, 6) / MM,
        "c66_deg_per_kNm": c(6, 6) * RAD2DEG * 1e3,
    }
    if not steered:
        return elastic
    out = {
        "r_k_mm": (c(14, 1) - c(14, 5) * R) / c(14, 6) / MM,
        "n_k_mm": (c(14, 2) + c(14, 4) * R) / c(14, 6) / MM,
        "p_k_mm": -c(14, 3) / c(14, 6) / MM,
        "kingpin_offset_k_mm": c(14, 1) / c(14, 6) / MM,
        "caster_offset_k_mm": c(14, 2) / c(14, 6) / MM,
        "i_steer_mm_per_deg": c(14, 14) / c(6, 14) / MM * DEG,
        **elastic,
    }
    # Screw axis of the steering motion: wheel twist per unit rack force.
    w = C[3:6, 13]
    e = w / jnp.linalg.norm(w) * jnp.sign(w[2])
    out["kpi_k_deg"] = jnp.arctan2(e[1], e[2]) * RAD2DEG
    out["caster_k_deg"] = jnp.arctan2(e[0], e[2]) * RAD2DEG
    return out


def steer_axis_values(
    Cx: Float[Array, "24 24"],
    wc: Float[Array, "3"],
    s: Float[Array, "3"],
    R: Float[Array, ""],
) -> dict:
    """Adams/Car's steer axis of the left wheel (left-wheel frame; SI in, user units out).

    ``Cx``: the extended compliance matrix (:func:`jaxsusp.compliance_matrix` with
    ``spring_locks=True``); ``wc``: wheel centre; ``s``: spin axis; ``R``: loaded radius.
    A unit rack force with the two spring-length DOFs held (their lock forces ``lam`` solve
    ``Cx[locks, 13] + Cx[locks, locks] lam = 0``) moves the carrier by the twist ``t``
    (wheel-centre translation ``v``, rotation ``w``); its screw axis has the direction ``w``
    and passes through ``wc + w x v / |w|^2``. KPI and caster are its inclinations in the
    front and side views (+ top inboard, + top rearward); scrub radius and caster trail are
    measured at the ground plane (the horizontal plane through the contact point, ``R`` down
    in the wheel plane) from the contact point (+ axis inboard of it, + axis ahead of it);
    kingpin and caster offset at wheel-centre height from the wheel centre (same signs).
    """
    t = locked_twist(Cx)
    v, w = t[:3], t[3:]
    w2 = w @ w
    e = w / jnp.sqrt(w2) * jnp.sign(w[2])
    on_axis = wc + jnp.cross(w, v) / w2
    cp = contact_point(wc, s, R)

    def at_height(z):
        return on_axis + e * (z - on_axis[2]) / e[2]

    ground, centre = at_height(cp[2]), at_height(wc[2])
    return {
        "kpi_deg": jnp.arctan2(e[1], e[2]) * RAD2DEG,
        "caster_deg": jnp.arctan2(e[0], e[2]) * RAD2DEG,
        "scrub_radius_mm": (ground[1] - cp[1]) / MM,
        "caster_trail_mm": (cp[0] - ground[0]) / MM,
        "kingpin_offset_mm": (centre[1] - wc[1]) / MM,
        "caster_offset_mm": (wc[0] - centre[0]) / MM,
    }


def contact_point(
    wc: Float[Array, "3"], s: Float[Array, "3"], R: Float[Array, ""]
) -> Float[Array, "3"]:
    """Tyre contact point: ``R`` from the wheel centre, straight down in the wheel plane.

    ``s``: spin axis (left-wheel frame, pass the left-frame ``wc`` too).
    """
    down = jnp.array([0.0, 0.0, -1.0])
    d = down - (down @ s) * s
    return wc + R * d / jnp.linalg.norm(d)


def spin_axis(model: Model, state: State, i: int) -> Float[Array, "3"]:
    """Outboard spin axis of wheel ``i`` at ``state``, mirrored to the left for the right."""
    w = model.wheels[i]
    s = state.poses.R[w.carrier] @ w.spin_axis_design()
    if w.side == "right":
        s = s * jnp.array([1.0, -1.0, 1.0])
    return s


@jit
def characteristics(
    model: Model,
    state: State,
    C: Float[Array, "18 18"] | Float[Array, "24 24"] | None = None,
) -> dict:
    """All characteristic values at ``state``, per side and for the rack.

    `C`: the compliance matrix at `state`, if at hand (18 x 18; the 24 x 24 extended one of
    ``compliance_matrix(..., spring_locks=True)`` also serves Adams/Car's steer axis, which
    an 18 x 18 ``C`` does not: the extended matrix is then computed from `state`).

    **Returns:** ``{"left": {...}, "right": {...}, "rack": {...}, "axle": {...}}``. Per-side
    keys (user units, :data:`SIDE_KEYS`): ``toe_deg`` (+ toe-in), ``camber_deg`` (+ top
    outward); Adams/Car's steer axis (:func:`steer_axis_values`): ``caster_deg``,
    ``kpi_deg``, ``scrub_radius_mm``, ``caster_trail_mm``, ``kingpin_offset_mm``,
    ``caster_offset_mm``; the paper's C-based axes: ``caster_k_deg``, ``kpi_k_deg``,
    ``r_k_mm``, ``n_k_mm``, ``p_k_mm``, ``kingpin_offset_k_mm``, ``caster_offset_k_mm``,
    ``i_steer_mm_per_deg``, ``r_e_mm``, ``n_e_mm``, ``p_e_mm``, ``c66_deg_per_kNm``;
    ``wheel_center_{x,y,z}_mm`` (global), ``wheel_travel_mm``,
    ``loaded_radius_mm``, ``vertical_force_N`` (jack or tyre force), ``wheel_recession_mm``
    (wheel-centre x from design, + rearward), ``track_change_mm`` (tyre contact point, + outward;
    the contact point is ``R`` straight down in the wheel plane), and the K&C tangents of
    :mod:`jaxsusp._kc` (bump steer and camber, wheel and ride rate, anti-dive, anti-lift,
    anti-squat, compliance steer and camber). Rack keys (:data:`RACK_KEYS`): ``rack_travel_mm``,
    ``rack_force_N`` (force of the steering system on the rack, +y),
    ``steering_wheel_angle_deg``, ``torsion_bar_torque_Nm``. Axle keys:
    ``roll_center_height_mm``, ``roll_center_y_mm``, ``roll_rate_Nmm_per_deg``, ``track_mm``
    (between the tyre contact points); a sweep adds steer angles and the Ackermann error.

    An unsteered axle (``model.steered`` false: toe links to the body, no rack) has no
    steering axis: the keys of :data:`jaxsusp._outputs.STEERED_ONLY` (r_k, n_k, p_k,
    i_steer, both steer axes, the steering ratio) are absent, never numbers, and ``"rack"``
    is an empty dict; its elastic axis and every other value are reported.
    """
    if C is None or C.shape[0] == 18:
        Cx = compliance_matrix(model, state, spring_locks=True)
        C = Cx[:18, :18] if C is None else C
    else:
        Cx, C = C, C[:18, :18]
    out = {}
    veh = vehicle(model)
    steered = model.steered
    gain = model.steering.gain() if steered else None
    radii = jnp.stack([loaded_radius(model, i, state.vertical_force[i]) for i in range(2)])
    cps = []
    keys = model_keys(steered, "side")
    for i, side in enumerate(("left", "right")):
        w = model.wheels[i]
        Cs = C if side == "left" else mirrored(C)
        Cxs = Cx if side == "left" else mirrored(Cx)
        wc = state.poses.p[w.carrier]
        wc0 = model.points[w.center_key]
        z0 = wc0[2]
        R = radii[i]
        vals = steering_axis_values(Cs, R, steered)
        s = spin_axis(model, state, i)
        vals["toe_deg"], vals["camber_deg"] = toe_camber(s) * RAD2DEG
        other = model.wheels[1 - i]
        track = jnp.abs(state.poses.p[other.carrier][1] - state.poses.p[w.carrier][1])
        kc = side_kc(Cs, R, radii[1 - i], s, w.tyre_rate, veh, Cxs, track, other.tyre_rate, gain)
        vals.update(kc)
        # A corner without a spring or an anti-roll-bar link has no such motion ratio.
        if damper_lines(model)[i] is None:
            vals["damper_motion_ratio_mm_per_mm"] = jnp.nan
        if arb_links(model)[i] is None:
            vals["arb_link_motion_ratio_mm_per_mm"] = jnp.nan
        vals["wheel_recession_mm"] = (wc[0] - wc0[0]) / MM
        mir = jnp.array([1.0, -1.0, 1.0]) if i else jnp.ones(3)  # to the left-wheel frame
        cp = contact_point(wc * mir, s, R)
        if steered:
            vals.update(steer_axis_values(Cxs, wc * mir, s, R))
        cp0 = contact_point(wc0 * mir, w.spin_axis_design() * mir, w.loaded_radius)
        vals["track_change_mm"] = -(cp[1] - cp0[1]) / MM  # + outward
        cps.append(cp * mir)
        vals["wheel_center_x_mm"] = wc[0] / MM
        vals["wheel_center_y_mm"] = wc[1] / MM
        vals["wheel_center_z_mm"] = wc[2] / MM
        vals["wheel_travel_mm"] = (wc[2] - z0) / MM
        vals["loaded_radius_mm"] = R / MM
        vals["vertical_force_N"] = state.vertical_force[i]
        out[side] = {k: vals[k] for k in keys if not BY_KEY[k].sweep_only}
    wcs = jnp.stack([state.poses.p[w.carrier] for w in model.wheels])
    out["axle"] = axle_kc(C, wcs, radii, tuple(w.tyre_rate for w in model.wheels))
    out["axle"]["track_mm"] = (cps[1][1] - cps[0][1]) / MM
    if not steered:  # no rack (Model.steered): its values are not defined
        out["rack"] = {}
        return {g: out[g] for g in ("left", "right", "rack", "axle")}
    rack = model.rack
    u = state.poses.p[rack, 1] - model.points[model.body_ref[rack]][1]
    st = model.steering
    out["rack"] = {
        "rack_travel_mm": u / MM,
        "rack_force_N": st.rack_force(u, state.phi_sw),
        "steering_wheel_angle_deg": state.phi_sw * RAD2DEG,
        "torsion_bar_torque_Nm": st.torsion_bar_torque(u, state.phi_sw),
    }
    return {g: out[g] for g in ("left", "right", "rack", "axle")}


STRAIGHT = 0.1 * DEG  # rad: below this mean steer, percent Ackermann and the turning circle are NaN


def reference_toe(model: Model, state):
    """(2,) toe angles (rad) of both wheels at `state`: the reference of the steer angles."""
    return jnp.stack([toe_camber(spin_axis(model, state, i))[0] for i in range(2)])


def ackermann(model: Model, cv: dict, ref_toe) -> dict:
    """Steer angles (+ = turning left, from the design toe) and the Ackermann error.

    Ackermann error: inner-wheel steer angle minus the one that would make both wheels' axes
    meet on the rear-axle line, ``cot d_i* = cot d_o - t / L`` for the outer angle ``d_o``
    (``t``: wheel-centre track, ``L``: wheelbase); + when the inner wheel steers more.
    """
    L = vehicle(model)["wheelbase"]
    d_left = -(cv["left"]["toe_deg"] / RAD2DEG - ref_toe[0])
    d_right = cv["right"]["toe_deg"] / RAD2DEG - ref_toe[1]
    t = cv["axle"]["track_mm"] * 1e-3
    turn_left = d_left + d_right >= 0
    d_out = jnp.where(turn_left, d_right, d_left)
    d_in = jnp.where(turn_left, d_left, d_right)
    tan_o = jnp.tan(d_out)
    ideal = jnp.arctan(tan_o / (1.0 - t / L * jnp.abs(tan_o)))
    sign = jnp.where(turn_left, 1.0, -1.0)
    # Percent Ackermann: the toe-out on turns as a share of the ideal one for the outer
    # wheel's angle (0 % parallel wheels, 100 % axes meeting on the rear-axle line); not
    # defined unless both wheels steer the same way and their mean steer exceeds STRAIGHT
    # (NaN there: a toe change in wheel travel or under a load is not a turn).
    turning = (0.5 * jnp.abs(d_in + d_out) > STRAIGHT) & (d_in * d_out > 0)
    safe = jnp.where(turning, ideal - d_out, 1.0)
    pct = jnp.where(turning, (d_in - d_out) / safe * 100.0, jnp.nan)
    # Kerb-to-kerb diameter (MotionView's method 1): turn radius L / tan of the mean steer
    # angle, to the outer front wheel.
    mean = jnp.where(turning, 0.5 * jnp.abs(d_in + d_out), 1.0)
    radius = L / jnp.tan(mean)
    diameter = jnp.where(turning, 2.0 * jnp.sqrt((radius + t / 2.0) ** 2 + L**2), jnp.nan)
    return {
        "steer_angle_left_deg": d_left * RAD2DEG,
        "steer_angle_right_deg": d_right * RAD2DEG,
        "ackermann_error_deg": sign * (d_in - ideal) * RAD2DEG,
        "percent_ackermann_pct": pct,
        "turning_circle_mm": diameter / MM,
    }


def _slope(f, x):
    """d f / d x along the last axis of (..., n) samples, second order on uneven spacing:
    central three-point differences, one-sided ones where a neighbour is missing (the ends,
    or a repeated sample: a padded step); NaN where no three distinct samples are at hand."""
    n = f.shape[-1]
    if n < 3:
        return jnp.full(f.shape, jnp.nan)

    def at(a, k):  # a shifted by k along the last axis, NaN past the ends
        pad = jnp.full(a.shape[:-1] + (abs(k),), jnp.nan)
        if k > 0:
            return jnp.concatenate([a[..., k:], pad], -1)
        return jnp.concatenate([pad, a[..., :k]], -1)

    def three(x0, f0, x1, f1, x2, f2, x):  # derivative at x of the parabola through the three
        ok = (x0 != x1) & (x1 != x2) & (x0 != x2) & jnp.isfinite(x0 + x1 + x2 + f0 + f1 + f2)
        # Safe values where the stencil is not usable, so that no NaN reaches a derivative.
        x0, x1, x2 = (jnp.where(ok, v, w) for v, w in ((x0, 0.0), (x1, 1.0), (x2, 2.0)))
        f0, f1, f2 = (jnp.where(ok, v, 0.0) for v in (f0, f1, f2))
        x = jnp.where(ok, x, 0.0)
        d = (
            f0 * (2 * x - x1 - x2) / ((x0 - x1) * (x0 - x2))
            + f1 * (2 * x - x0 - x2) / ((x1 - x0) * (x1 - x2))
            + f2 * (2 * x - x0 - x1) / ((x2 - x0) * (x2 - x1))
        )
        return jnp.where(ok, d, jnp.nan)

    central = three(at(x, -1), at(f, -1), x, f, at(x, 1), at(f, 1), x)
    back = three(at(x, -2), at(f, -2), at(x, -1), at(f, -1), x, f, x)
    fwd = three(x, f, at(x, 1), at(f, 1), at(x, 2), at(f, 2), x)
    out = jnp.where(jnp.isfinite(central), central, back)
    return jnp.where(jnp.isfinite(out), out, fwd)


def caster_slopes(model: Model, cv: dict, drivers, rolling=None) -> dict:
    """Bump caster and roll caster of each wheel along a sweep: the slopes of ``caster_deg``
    (Adams/Car's steer axis, which moves in the carrier as the bushings' loads change, so
    not a tangent of C) by second-order differences of the steps (:func:`_slope`).

    - ``bump_caster_deg_per_mm``: over that wheel's ``wheel_travel_mm`` at the steps of a
      parallel-travel motion (both wheel heights driven, equal driven increments to a
      neighbouring step);
    - ``roll_caster_deg_per_deg``: over the roll angle that lifts that wheel, ``atan`` of
      the driven heights' difference (the pads, with tyres) over the wheel centres' design
      track (as the roll & vertical force case's input angle is), at
      the steps of a roll: driven increments opposite to within 5 % of their difference
      (opposite travel), or every step of a roll & vertical force case (`rolling`), whose
      common height moves as the springs' and stops' forces change.

    NaN elsewhere. ``cv``: a sweep's values (``(cases, steps)``), ``drivers``: its per-step
    :class:`Drivers`; `rolling`: ``(cases, steps)`` booleans, the steps that are a roll,
    instead of those found from the driven increments (:func:`jaxsusp.run` passes every
    step of a roll & vertical force case). Returns ``{side: {key: (cases, steps)}}``."""
    wt = drivers.wheel_travel  # (cases, steps, 2), mm
    held = jnp.all(drivers.force_mode < 0.5, axis=-1)
    d = jnp.diff(wt, axis=1)
    edge = jnp.zeros(d.shape[:1] + (1,), bool)

    def at_steps(move):  # a step is in the motion when a move to a neighbour is
        return held & (jnp.concatenate([move, edge], 1) | jnp.concatenate([edge, move], 1))

    par = at_steps((jnp.abs(d[..., 0] - d[..., 1]) < 1e-9) & (jnp.abs(d[..., 0]) > 1e-9))
    diff = jnp.abs(d[..., 0] - d[..., 1])
    if rolling is None:
        rolling = at_steps((jnp.abs(d[..., 0] + d[..., 1]) <= 0.05 * diff) & (diff > 1e-9))
    else:
        rolling = held & jnp.broadcast_to(jnp.asarray(rolling, bool), held.shape)
    y = [model.points[w.center_key][1] for w in model.wheels]
    track = jnp.abs(y[1] - y[0]) / MM
    roll = jnp.arctan((wt[..., 0] - wt[..., 1]) / track) * RAD2DEG  # left wheel up
    out = {}
    for side, sign in (("left", 1.0), ("right", -1.0)):
        c = cv[side]["caster_deg"]
        out[side] = {
            "bump_caster_deg_per_mm": jnp.where(
                par, _slope(c, cv[side]["wheel_travel_mm"]), jnp.nan
            ),
            "roll_caster_deg_per_deg": jnp.where(rolling, _slope(c, sign * roll), jnp.nan),
        }
    return out
