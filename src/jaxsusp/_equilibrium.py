"""Static equilibrium of the axle, solved with optimistix and its implicit adjoint.

Unknowns (the solver's vector ``y``), with their internal scaling:

- per body, a position increment ``dp`` (m) and a rotation increment ``theta`` (rad,
  global axes), so a pose is ``p = p_ref + dp``, ``R = exp(theta) @ R_ref``;
- per joint equation, a multiplier ``lambda / K0`` (``K0 = 1e5`` N/m), so its reaction
  is ``-J^T lambda``;
- per wheel without a tyre, the jack force ``F_up / F0`` (``F0 = K0 * 1 m``) that holds
  the wheel centre at the prescribed height;
- with rack travel prescribed, the steering-wheel angle (rad) that produces it.

Rows of the residual: generalized forces divided by ``F0`` (6 per body), joint equations
(m, angles times 1 m), the wheel-centre height drivers and the rack-travel driver (m).
Convergence is ``max|f| < 1e-10``: forces within 1e-5 N, joints and drivers within 1e-10 m.

After each solve the increments are folded into the poses (``State.poses``); the next solve
(continuation) and the compliance matrix start from there with zero increments.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import optimistix as optx
from jaxtyping import Array, Float, Int

from ._model import Model, Poses
from ._rotation import exp_so3, left_jacobian
from ._solver import DampedNewton

K0 = 1e5  # N/m, multiplier scale
F0 = K0 * 1.0  # N, force scale of the residual rows
ATOL = 1e-10
MM = 1e-3
DEG = jnp.pi / 180.0


class Loads(eqx.Module):
    """Applied loads, per wheel in the global (Adams) frame; user units.

    **Arguments:**

    - `contact_force`: (2, 3) force at the contact patch (N), left row first. A dead load,
      transferred to the wheel centre as the same force plus the moment of the lever
      ``-R e_z`` (``R``: loaded radius at the operating point). Braking on the left wheel
      is ``contact_force[0, 0] > 0`` (x points rearward).
    - `center_force`: (2, 3) force at the wheel centre (N).
    - `center_moment`: (2, 3) moment about the global axes at the wheel centre (N*mm).
    - `rack_force`: force on the rack toward +y (N).
    """

    contact_force: Float[Array, "2 3"]
    center_force: Float[Array, "2 3"]
    center_moment: Float[Array, "2 3"]
    rack_force: Float[Array, ""]

    def __init__(self, contact_force=None, center_force=None, center_moment=None, rack_force=0.0):
        z = jnp.zeros((2, 3))
        self.contact_force = z if contact_force is None else jnp.asarray(contact_force, float)
        self.center_force = z if center_force is None else jnp.asarray(center_force, float)
        self.center_moment = z if center_moment is None else jnp.asarray(center_moment, float)
        self.rack_force = jnp.asarray(rack_force, float)


class Drivers(eqx.Module):
    """Prescribed motions (user units).

    ``wheel_travel`` (mm, + bump) moves each wheel centre, or each tyre's ground pad when the
    wheel has a tyre rate. With ``wheel_force`` (2,) (N, upward) the wheels are instead free
    vertically and carry that force at the wheel centre (``wheel_travel`` is then ignored).
    ``steer`` is the rack travel (mm, + toward +y) when ``steer_by`` is ``"rack"``, or the
    held steering-wheel angle (deg) when it is ``"wheel"``.
    """

    wheel_travel: Float[Array, "2"]
    steer: Float[Array, ""]
    steer_by: str = eqx.field(static=True, default="rack")
    wheel_force: Float[Array, "2"] | None = None


class State(eqx.Module):
    """A converged (or failed) operating point.

    **Attributes:**

    - `poses`: body poses.
    - `lam`: joint multipliers (N; the reaction of joint equation ``g`` is ``-dg/dq^T lam``).
    - `vertical_force`: (2,) upward force on each wheel centre from the jack or tyre (N).
    - `phi_sw`: held steering-wheel angle (rad).
    - `drivers`, `loads`: what the state was solved for.
    - `result`: optimistix result code (``optx.RESULTS.successful`` when converged).
    - `residual`: max of the scaled residual at the solution.
    - `steps`: Newton steps taken.
    """

    poses: Poses
    lam: Float[Array, " nj"]
    vertical_force: Float[Array, "2"]
    phi_sw: Float[Array, ""]
    drivers: Drivers
    loads: Loads
    result: optx.RESULTS
    residual: Float[Array, ""]
    steps: Int[Array, ""]

    @property
    def converged(self):
        return self.result == optx.RESULTS.successful


class EquilibriumError(RuntimeError):
    """The equilibrium solve did not converge."""


# --------------------------------------------------------------------------- layout


def n_joint_eqs(model: Model) -> int:
    return sum(j.size() for j in model.joints)


def jack_sides(model: Model, drivers: Drivers | None = None) -> tuple:
    """Wheels whose centre height is a driver (no tyre, no prescribed vertical force)."""
    if drivers is not None and drivers.wheel_force is not None:
        return ()
    return tuple(i for i, w in enumerate(model.wheels) if w.tyre_rate is None)


def compose(ref: Poses, dq) -> Poses:
    dq = dq.reshape(-1, 6)
    p = ref.p + dq[:, :3]
    R = jax.vmap(exp_so3)(dq[:, 3:]) @ ref.R
    return Poses(p=p, R=R)


def loaded_radius(model: Model, wheel_index: int, z_wc, travel_m, force=None):
    """Loaded radius (m): fixed without a tyre; wheel centre above the pad with one.

    With a prescribed vertical ``force`` (N) the tyre deflects by ``force / tyre_rate``.
    """
    w = model.wheels[wheel_index]
    if w.tyre_rate is None:
        return w.loaded_radius
    if force is not None:
        return w.loaded_radius - force / w.tyre_rate
    z0 = model.points[w.center_key][2]
    z_pad = z0 - w.loaded_radius + travel_m
    return z_wc - z_pad


def generalized_forces(
    model: Model,
    ref: Poses,
    dq,
    lam,
    jack_up,
    phi_sw,
    drivers: Drivers,
    loads: Loads,
    release: bool,
):
    """Sum of all generalized forces on the bodies (SI) and the joint equations.

    ``jack_up`` (2,) holds the upward jack force per wheel (ignored for wheels with a tyre,
    whose force follows from the tyre deflection, and when ``drivers.wheel_force`` is set).
    With ``release`` every vertical force is ``jack_up`` and the loaded radius is frozen at
    ``ref`` (drivers released and held as dead loads).
    """
    nb = model.n_bodies
    rack = model.rack
    rack_y0 = model.points[model.body_ref[rack]][1]
    travel = drivers.wheel_travel * MM

    def geometry(dq):
        poses = compose(ref, dq)
        d = tuple(e.deflection(model, poses) for e in model.elements)
        g = tuple(j.residual(model, poses) for j in model.joints)
        u = poses.p[rack, 1] - rack_y0
        zc = jnp.stack([poses.p[w.carrier, 2] for w in model.wheels])
        return (d, g, u, zc), poses

    (d, g, u, zc), vjp, poses = jax.vjp(geometry, dq, has_aux=True)
    ref_z = jnp.stack([ref.p[w.carrier, 2] for w in model.wheels])

    force_mode = drivers.wheel_force is not None
    up = []
    for i, w in enumerate(model.wheels):
        if force_mode and not release:
            up.append(drivers.wheel_force[i])
        elif w.tyre_rate is None or release:
            # The jack (an unknown), or any vertical force held as a dead load.
            up.append(jack_up[i])
        else:
            z0 = model.points[w.center_key][2]
            zeval = ref_z[i] if release else zc[i]
            up.append(w.tyre_rate * (z0 + travel[i] - zeval))
    up = jnp.stack(up)

    cot_d = tuple(-e.force(di) for e, di in zip(model.elements, d))
    sizes = [j.size() for j in model.joints]
    offs = [0]
    for s in sizes:
        offs.append(offs[-1] + s)
    cot_g = tuple(-lam[offs[k] : offs[k + 1]] for k in range(len(sizes)))
    f_steer = model.steering.rack_force(u, phi_sw)
    cot_u = f_steer + loads.rack_force
    (Q,) = vjp((cot_d, cot_g, cot_u, up))
    Q = Q.reshape(nb, 6)

    for i, w in enumerate(model.wheels):
        zeval = ref_z[i] if release else zc[i]
        R = loaded_radius(
            model, i, zeval, travel[i], force=drivers.wheel_force[i] if force_mode else None
        )
        Fcp = loads.contact_force[i]
        F = Fcp + loads.center_force[i]
        lever = jnp.array([0.0, 0.0, -1.0]) * R
        M = loads.center_moment[i] * MM + jnp.cross(lever, Fcp)
        theta = dq.reshape(nb, 6)[w.carrier, 3:]
        Q = Q.at[w.carrier, :3].add(F)
        Q = Q.at[w.carrier, 3:].add(left_jacobian(theta).T @ M)

    g_all = jnp.concatenate(g) if g else jnp.zeros((0,))
    return Q.reshape(-1), g_all, u, zc, up, f_steer, poses


def _unpack_solve(model: Model, y, drivers: Drivers):
    steer_by = drivers.steer_by
    nq = 6 * model.n_bodies
    nj = n_joint_eqs(model)
    js = jack_sides(model, drivers)
    dq = y[:nq]
    lam = y[nq : nq + nj] * K0
    jack = jnp.zeros(2)
    for k, s in enumerate(js):
        jack = jack.at[s].set(y[nq + nj + k] * F0)
    phi = y[nq + nj + len(js)] if steer_by == "rack" else None
    return dq, lam, jack, phi


def _residual_solve(y, args):
    model, ref, drivers, loads = args
    dq, lam, jack, phi = _unpack_solve(model, y, drivers)
    if phi is None:
        phi = drivers.steer * DEG
    Q, g, u, zc, _, _, _ = generalized_forces(
        model, ref, dq, lam, jack, phi, drivers, loads, release=False
    )
    rows = [Q / F0, g]
    for s in jack_sides(model, drivers):
        z0 = model.points[model.wheels[s].center_key][2]
        rows.append(jnp.stack([zc[s] - (z0 + drivers.wheel_travel[s] * MM)]))
    if drivers.steer_by == "rack":
        rows.append(jnp.stack([u - drivers.steer * MM]))
    return jnp.concatenate(rows)


def residual_released(model: Model, state: State, y):
    """Residual with the drivers released and their reactions held as dead loads.

    ``y = [dq, lam / K0]`` around ``state.poses``; this is the function whose Jacobian at
    ``y = [0, state.lam / K0]`` defines the compliance matrix.
    """
    nq = 6 * model.n_bodies
    dq = y[:nq]
    lam = y[nq:] * K0
    Q, g, *_ = generalized_forces(
        model,
        state.poses,
        dq,
        lam,
        state.vertical_force,
        state.phi_sw,
        state.drivers,
        state.loads,
        release=True,
    )
    return jnp.concatenate([Q / F0, g])


def _initial_guess(model: Model, init: State | None, drivers: Drivers):
    steer_by = drivers.steer_by
    nq = 6 * model.n_bodies
    nj = n_joint_eqs(model)
    js = jack_sides(model, drivers)
    parts = [jnp.zeros(nq)]
    if init is None:
        parts.append(jnp.zeros(nj))
        parts.append(jnp.zeros(len(js)))
        if steer_by == "rack":
            parts.append(jnp.zeros(1))
    else:
        parts.append(init.lam / K0)
        parts.append(jnp.stack([init.vertical_force[s] / F0 for s in js]) if js else jnp.zeros(0))
        if steer_by == "rack":
            parts.append(jnp.reshape(init.phi_sw, (1,)))
    return jnp.concatenate(parts)


@eqx.filter_jit
def _solve(model, drivers, loads, init, max_steps):
    ref = model.design_poses() if init is None else init.poses
    y0 = _initial_guess(model, init, drivers)
    sol = optx.root_find(
        _residual_solve,
        DampedNewton(atol=ATOL),
        y0,
        args=(model, ref, drivers, loads),
        adjoint=optx.ImplicitAdjoint(),
        max_steps=max_steps,
        throw=False,
    )
    y = sol.value
    dq, lam, jack, phi = _unpack_solve(model, y, drivers)
    if phi is None:
        phi = drivers.steer * DEG
    Q, g, u, zc, up, _, poses = generalized_forces(
        model, ref, dq, lam, jack, phi, drivers, loads, release=False
    )
    res = jnp.max(jnp.abs(_residual_solve(y, (model, ref, drivers, loads))))
    result = optx.RESULTS.where(
        jnp.isfinite(res) & (res < 10 * ATOL), sol.result, optx.RESULTS.nonlinear_divergence
    )
    return State(
        poses=poses,
        lam=lam,
        vertical_force=up,
        phi_sw=jnp.asarray(phi),
        drivers=drivers,
        loads=loads,
        result=result,
        residual=res,
        steps=sol.stats["num_steps"],
    )


def _is_traced(x) -> bool:
    return isinstance(x, jax.core.Tracer)


def solve(
    model: Model,
    wheel_travel=(0.0, 0.0),
    rack_travel=0.0,
    *,
    steering_wheel_angle=None,
    wheel_load=None,
    loads: Loads | None = None,
    init: State | None = None,
    max_steps: int = 64,
    throw: bool = True,
) -> State:
    """Static equilibrium at one operating point.

    **Arguments:**

    - `model`: the axle, from :func:`jaxsusp.load`.
    - `wheel_travel`: (left, right) wheel-centre travel from design (mm, + bump); with a
      tyre rate it is the travel of the tyre's ground pad.
    - `rack_travel`: rack travel from design (mm, + toward +y). The steering-wheel angle
      that gives it under the loads is solved for and then held.
    - `steering_wheel_angle`: (deg) if given, the steering wheel is held at this angle
      instead and `rack_travel` is ignored; + turns the rack toward +y.
    - `wheel_load`: (left, right) upward vertical force on the wheel centres (N). If given,
      the wheels are free vertically under this force instead of held at `wheel_travel`.
    - `loads`: :class:`Loads` (default none).
    - `init`: a previous :class:`State` to start from (continuation).
    - `throw`: raise :class:`EquilibriumError` when the solve fails (outside ``jit``), or
      an ``eqx.error_if`` error inside ``jit``. With ``throw=False`` check
      ``state.result`` / ``state.converged`` instead, e.g. under ``vmap``.

    **Returns:** a :class:`State`.
    """
    if loads is None:
        loads = Loads()
    by_rack = steering_wheel_angle is None
    drivers = Drivers(
        wheel_travel=jnp.asarray(wheel_travel, float),
        steer=jnp.asarray(rack_travel if by_rack else steering_wheel_angle, float),
        steer_by="rack" if by_rack else "wheel",
        wheel_force=None if wheel_load is None else jnp.asarray(wheel_load, float),
    )
    state = _solve(model, drivers, loads, init, max_steps)
    if throw:
        if _is_traced(state.residual):
            state = eqx.error_if(
                state, ~state.converged, "jaxsusp: equilibrium did not converge"
            )
        elif not bool(state.converged):
            raise EquilibriumError(failure_message(state))
    return state


def failure_message(state: State) -> str:
    wt = [float(v) for v in state.drivers.wheel_travel]
    st = float(state.drivers.steer)
    what = "rack travel" if state.drivers.steer_by == "rack" else "steering-wheel angle"
    unit = "mm" if state.drivers.steer_by == "rack" else "deg"
    return (
        f"equilibrium did not converge at wheel travel ({wt[0]:g}, {wt[1]:g}) mm, "
        f"{what} {st:g} {unit}: max scaled residual {float(state.residual):.3g} after "
        f"{int(state.steps)} Newton steps ({optx.RESULTS[state.result] or 'diverged'}). "
        "The axle may not assemble here (a link at a dead point or out of reach)."
    )
