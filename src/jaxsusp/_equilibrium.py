"""Static equilibrium of the axle, solved with an optimistix root find and differentiated
implicitly with the solver's own factors (:func:`_root`).

The full formulation (every body free, every joint with its multipliers), with its internal
scaling:

- per body, a position increment ``dp`` (m) and a rotation increment ``theta`` (rad,
  global axes), so a pose is ``p = p_ref + dp``, ``R = exp(theta) @ R_ref``;
- per joint equation, a multiplier ``lambda / K0`` (``K0 = 1e5`` N/m), so its reaction
  is ``-J^T lambda``;
- per wheel, the upward vertical force ``F_up / F0`` (``F0 = K0 * 1 m``) at the wheel
  centre: the jack's, or the tyre's when the wheel has a tyre rate;
- the held steering-wheel angle (rad).

Rows of the residual (:func:`_residual_solve`): generalized forces divided by ``F0`` (6 per
body), joint equations (m, angles times 1 m), one vertical driver row per wheel and one
steering driver row. The driver rows choose, by 0/1 weights held as data (so one compiled
solver serves every load case): wheel height (``z_wc - z_0``; with a tyre, the pad height
``z_wc - z_0 + F_up/k_t``) or vertical force; rack travel or steering-wheel angle.

The solver works in reduced coordinates (:mod:`jaxsusp._reduced`): a body hung on a ball
joint has only its rotation as unknown, its position follows from the joint, and the joint
has no multipliers; a body that only turns about, or slides along, an axis fixed to the
chassis (an anti-roll bar half, the rack) or slides along an axis of the body it rides on
(a MacPherson strut's rod) has one unknown and its joints none (the five-link axle: 42
unknowns instead of 100). Its residual
(:func:`_residual_reduced`) is the full one of the model without those joints, the
generalized forces mapped by virtual work; its roots are the full system's, and the
eliminated joints' multipliers are recovered after the solve (``State.lam`` is in the full
order). The full formulation stays as the independent reference of the tests and the
SciPy baseline of the benchmarks.

Convergence is ``max|w f| < 1e-12``: forces within 1e-7 N (or, with rates above 2e7 N/m,
within what float64 resolves of the stiffest element's force, ``k_max * 5e-15 m``, at most
0.1 N: rates above 2e13 N/m do not converge), joints and drivers within 1e-12 m. The line
search weighs the force rows by ``K0 / k_max`` so that a stiff axle's Newton steps are not
rejected (:func:`_row_weights`).

After each solve the increments are folded into the poses (``State.poses``); the next solve
(continuation) starts from there with zero increments. The solver keeps the factors of its
Jacobian at the solution (``_solver.Factors``): a sweep forms the compliance matrix from them
(:func:`jaxsusp._compliance.compliance_from_factors`) and starts the next point's Newton
iteration with them (the tangent predictor), so each operating point costs one Jacobian and
one factorisation per Newton step and nothing more. That Jacobian is assembled from the
elements' and joints' closed-form blocks in the local coordinates at the iterate
(:mod:`jaxsusp._assembly`), block by block in the reduced coordinates
(:func:`reduced_local`).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jaxtyping import Array, Float, Int

from . import _assembly as assembly
from . import _indexing as ix
from . import _reduced as reduced
from . import _solver
from ._config import InputError
from ._inputs import Drivers, Loads
from ._model import (
    BATCHED_ELEMENTS,
    BATCHED_JOINTS,
    Bushing,
    CoilSpring,
    Model,
    Poses,
    Stop,
    TorsionBar,
    batch_deflection,
    batch_force,
    batch_residual,
    extended,
    grouped,
    line_forces,
    line_lengths,
    rest_residuals,
    split_lines,
    strong_floats,
)
from ._precision import require_float64
from ._rotation import exp_so3, left_jacobian
from ._solver import (
    DampedNewton,
    Factors,
    SolverJacobianSolve,
    local_solve,
    solution_factors,
)
from ._units import DEG, MM
from ._xla import jit

K0 = 1e5  # N/m, multiplier scale
F0 = K0 * 1.0  # N, force scale of the residual rows
ATOL = 1e-12


class State(eqx.Module):
    """A converged (or failed) operating point.

    **Attributes:**

    - `poses`: body poses.
    - `lam`: joint multipliers (N; the reaction of joint equation ``g`` is ``-dg/dq^T lam``),
      in the order of :func:`joint_equation_names`.
    - `vertical_force`: (2,) upward force on each wheel centre from the jack or tyre (N).
    - `phi_sw`: held steering-wheel angle (rad).
    - `drivers`, `loads`: what the state was solved for.
    - `result`: optimistix result code (``optx.RESULTS.successful`` when converged).
    - `residual`: max of the scaled residual at the solution, weighed as in the convergence
      test (converged below 1e-12).
    - `steps`: Newton steps taken (each forms and factorises one Jacobian).
    - `chords`: chord steps tried (one residual each, with the factors at hand).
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
    chords: Int[Array, ""]

    @property
    def converged(self):
        return self.result == optx.RESULTS.successful


class EquilibriumError(RuntimeError):
    """The equilibrium solve did not converge."""


# --------------------------------------------------------------------------- layout


def n_joint_eqs(model: Model) -> int:
    return sum(j.size() for j in model.joints)


def joint_equation_names(model: Model) -> list:
    """Joint name of each joint equation, in the order of ``State.lam``."""
    groups, rest = grouped(model.joints, BATCHED_JOINTS)
    order = [j for _, js in groups for j in js] + rest
    return [j.name for j in order for _ in range(j.size())]


def compose(ref: Poses, dq: Float[Array, " nq"]) -> Poses:
    dq = dq.reshape(-1, 6)
    p = ref.p + dq[:, :3]
    R = jax.vmap(exp_so3)(dq[:, 3:]) @ ref.R
    return Poses(p=p, R=R)


def loaded_radius(model: Model, wheel_index: int, vertical_force):
    """Loaded radius (m): the design value, less the tyre deflection with a tyre rate."""
    w = model.wheels[wheel_index]
    if w.tyre_rate is None:
        return w.loaded_radius
    return w.loaded_radius - vertical_force / w.tyre_rate


def geometry(model: Model, ref: Poses, dq: Float[Array, " nq"]):
    """Deflections of the elements (per batched kind, then one by one), joint equations, rack
    travel and wheel-centre heights at the poses ``ref`` moved by ``dq``; and the poses."""
    rack = model.rack
    rack_y0 = model.points[model.body_ref[rack]][1]
    jgroups, jrest = grouped(model.joints, BATCHED_JOINTS)
    egroups, erest = grouped(model.elements, BATCHED_ELEMENTS)
    poses = compose(ref, dq)
    ext = extended(model, poses)
    lines, others = split_lines(erest)
    d = tuple(batch_deflection(k, model, ext, es) for k, es in egroups)
    d += (line_lengths(model, ext, lines),) if lines else ()
    d += tuple(e.deflection(model, poses) for e in others)
    g = tuple(batch_residual(k, model, ext, js) for k, js in jgroups)
    g += (rest_residuals(model, ext, poses, jrest),) if jrest else ()
    u = poses.p[rack, 1] - rack_y0
    zc = jnp.stack([poses.p[w.carrier, 2] for w in model.wheels])
    return (d, g, u, zc), poses


def generalized_forces(
    model: Model,
    ref: Poses,
    dq: Float[Array, " nq"],
    lam: Float[Array, " nj"],
    up: Float[Array, "2"],
    phi_sw: Float[Array, ""],
    loads: Loads,
):
    """Sum of all generalized forces on the bodies (SI) and the joint equations.

    ``up`` (2,) is the upward vertical force on each wheel centre (jack or tyre), a dead
    load here; ``phi_sw`` the steering-wheel angle (rad).
    """
    nb = model.n_bodies
    egroups, erest = grouped(model.elements, BATCHED_ELEMENTS)
    (d, g, u, zc), vjp, poses = jax.vjp(lambda q: geometry(model, ref, q), dq, has_aux=True)
    ng = len(egroups)
    cot_d = tuple(-batch_force(k, es, di) for (k, es), di in zip(egroups, d[:ng]))
    lines, others = split_lines(erest)
    if lines:
        cot_d += (-line_forces(lines, d[ng]),)
        ng += 1
    cot_d += tuple(-e.force(di) for e, di in zip(others, d[ng:]))
    offs = [0]
    for gi in g:
        offs.append(offs[-1] + gi.shape[0])
    cot_g = tuple(-lam[offs[k] : offs[k + 1]] for k in range(len(g)))
    cot_u = model.steering.rack_force(u, phi_sw) + loads.rack_force
    (Q,) = vjp((cot_d, cot_g, cot_u, up))
    Q = Q.reshape(nb, 6)

    for i, w in enumerate(model.wheels):
        R = loaded_radius(model, i, up[i])
        Fcp = loads.contact_force[i]
        F = Fcp + loads.center_force[i]
        lever = jnp.array([0.0, 0.0, -1.0]) * R
        M = loads.center_moment[i] * MM + jnp.cross(lever, Fcp)
        theta = dq.reshape(nb, 6)[w.carrier, 3:]
        Q = Q.at[w.carrier, :3].add(F)
        Q = Q.at[w.carrier, 3:].add(left_jacobian(theta).T @ M)

    g_all = jnp.concatenate(g) if g else jnp.zeros((0,))
    return Q.reshape(-1), g_all, u, zc, poses


def _unpack(model: Model, y):
    nq = 6 * model.n_bodies
    nj = n_joint_eqs(model)
    return y[:nq], y[nq : nq + nj] * K0, y[nq + nj : nq + nj + 2] * F0, y[nq + nj + 2]


def _residual_solve(y, args):
    model, ref, drivers, loads = args
    dq, lam, up, phi = _unpack(model, y)
    Q, g, u, zc, _ = generalized_forces(model, ref, dq, lam, up, phi, loads)
    rows = [Q / F0, g]
    for i, w in enumerate(model.wheels):
        height = zc[i] - model.points[w.center_key][2]
        if w.tyre_rate is not None:
            height = height + up[i] / w.tyre_rate  # the tyre's pad
        fm = drivers.force_mode[i]
        row = (1.0 - fm) * (height - drivers.wheel_travel[i] * MM) + fm * (
            (up[i] - drivers.wheel_force[i]) / F0
        )
        rows.append(jnp.stack([row]))
    sm = drivers.steer_mode
    rows.append(
        jnp.stack([sm * (u - drivers.steer * MM) + (1.0 - sm) * (phi - drivers.steer * DEG)])
    )
    return jnp.concatenate(rows)


def residual_released(model: Model, state: State, y):
    """Residual with the drivers released and their reactions held as dead loads.

    ``y = [dq, lam / K0]`` around ``state.poses``; the vertical forces and the
    steering-wheel angle are held at the state's values. The compliance matrix is defined by
    the Jacobian of this function at ``y = [0, state.lam / K0]``.
    """
    nq = 6 * model.n_bodies
    Q, g, *_ = generalized_forces(
        model, state.poses, y[:nq], y[nq:] * K0, state.vertical_force, state.phi_sw, state.loads
    )
    return jnp.concatenate([Q / F0, g])


def residual_released_reduced(model: Model, state: State, y):
    """:func:`residual_released` in the solver's reduced coordinates: ``y = [z, lam_kept /
    K0]`` around ``state.poses`` (the compliance matrix's tangent is its Jacobian at
    ``y = [0, lam_kept / K0]``)."""
    nz = reduced.tree_of(model).nz
    dq, vjp = jax.vjp(lambda z: reduced.increments(model, state.poses, z), y[:nz])
    at = eqx.tree_at(lambda s: s.poses, state, reduced.anchored(model, state.poses))
    f = residual_released(reduced.trimmed(model), at, jnp.concatenate([dq, y[nz:]]))
    nq = dq.shape[0]
    (fz,) = vjp(f[:nq])
    return jnp.concatenate([fz, f[nq:]])


def _initial_guess(model: Model, init: State | None):
    """The full layout's unknowns at `init` (zero increments), or at design."""
    nq = 6 * model.n_bodies
    if init is None:
        return jnp.zeros(nq + n_joint_eqs(model) + 3)
    return jnp.concatenate(
        [jnp.zeros(nq), init.lam / K0, init.vertical_force / F0, jnp.reshape(init.phi_sw, (1,))]
    )


# --------------------------------------------------------------------------- the solver's
# unknowns: reduced coordinates (:mod:`jaxsusp._reduced`)


def _equation_order(joints) -> list:
    """Indices into `joints` in the order of their equations (batched kinds first)."""
    groups, rest = grouped(joints, BATCHED_JOINTS)
    pos = {id(j): k for k, j in enumerate(joints)}
    return [pos[id(j)] for j in [j for _, js in groups for j in js] + rest]


def _equation_index(model: Model):
    """``(kept, eliminated)``: the full joint-equation indices (``State.lam``) of the trimmed
    model's equations, in its order, and of each eliminated ball joint's three."""
    tree = reduced.tree_of(model)
    joints = model.joints
    first = _first_equations(joints)
    kept_joints = [joints[n] for n in tree.kept]
    kept = [
        first[tree.kept[n]] + e
        for n in _equation_order(kept_joints)
        for e in range(kept_joints[n].size())
    ]
    elim = [[first[n] + e for e in range(3)] for n, _, _ in tree.eliminated]
    return np.asarray(kept, int), np.asarray(elim, int).reshape(-1, 3)


def _first_equations(joints) -> dict:
    """Per joint index, its first equation in the full order (``State.lam``)."""
    first, k = {}, 0
    for n in _equation_order(joints):
        first[n] = k
        k += joints[n].size()
    return first


def _constraint_index(model: Model):
    """The full joint-equation indices (``State.lam``) of the joints the one-unknown bodies
    make identically true (:attr:`jaxsusp._reduced.Tree.constrained`), in that order."""
    joints = model.joints
    first = _first_equations(joints)
    tree = reduced.tree_of(model)
    return np.asarray(
        [first[n] + e for n in tree.constrained for e in range(joints[n].size())], int
    )


def n_unknowns(model: Model) -> int:
    """The solver's unknowns: reduced motions, kept multipliers, three driver unknowns."""
    return reduced.tree_of(model).nz + n_joint_eqs(reduced.trimmed(model)) + 3


def _unpack_reduced(model: Model, y):
    nz = reduced.tree_of(model).nz
    nj = n_joint_eqs(reduced.trimmed(model))
    return y[:nz], y[nz : nz + nj] * K0, y[nz + nj : nz + nj + 2] * F0, y[nz + nj + 2]


def _initial_reduced(model: Model, init: State | None):
    """The solver's unknowns at `init` (zero increments), or at design."""
    if init is None:
        return jnp.zeros(n_unknowns(model))
    kept, _ = _equation_index(model)
    nz = reduced.tree_of(model).nz
    return jnp.concatenate(
        [
            jnp.zeros(nz, init.lam.dtype),
            ix.rows(init.lam, kept) / K0,
            init.vertical_force / F0,
            jnp.reshape(init.phi_sw, (1,)),
        ]
    )


def _residual_reduced(y, args):
    """The solver's residual in reduced coordinates: the full residual of the trimmed model
    (:func:`_residual_solve`) at the bodies' increments, its generalized forces mapped by
    the transpose of the increments' Jacobian (virtual work)."""
    model, ref, drivers, loads = args
    nz = reduced.tree_of(model).nz
    dq, vjp = jax.vjp(lambda z: reduced.increments(model, ref, z), y[:nz])
    args = (reduced.trimmed(model), reduced.anchored(model, ref), drivers, loads)
    f = _residual_solve(jnp.concatenate([dq, y[nz:]]), args)
    nq = dq.shape[0]
    (fz,) = vjp(f[:nq])
    return jnp.concatenate([fz, f[nq:]])


def _full_multipliers(model: Model, poses: Poses, lam_kept, up, phi, loads: Loads):
    """``State.lam`` (N, full order): the kept joints' multipliers, and the eliminated ball
    joints' from the forces on their children at the solution."""
    trim = reduced.trimmed(model)
    nq = 6 * model.n_bodies
    Q, *_ = generalized_forces(trim, poses, jnp.zeros(nq), lam_kept, up, phi, loads)
    kept, elim = _equation_index(model)
    lam = ix.set_rows(jnp.zeros(n_joint_eqs(model), lam_kept.dtype), kept, lam_kept)
    lam_balls = reduced.eliminated_multipliers(model, Q)
    if elim.shape[0]:
        lam = ix.set_rows(lam, elim.reshape(-1), lam_balls.reshape(-1))
    cons = _constraint_index(model)
    if cons.shape[0]:
        lam = ix.set_rows(lam, cons, reduced.constraint_multipliers(model, poses, Q, lam_balls))
    return lam


def complete_multipliers(model: Model, state: State) -> State:
    """`state` with the eliminated ball joints' multipliers recovered from the forces at its
    poses (a state solved with ``multipliers=False``)."""
    kept, _ = _equation_index(model)
    kept_lam = ix.rows(state.lam, kept)
    lam = _full_multipliers(
        model, state.poses, kept_lam, state.vertical_force, state.phi_sw, state.loads
    )
    return eqx.tree_at(lambda s: s.lam, state, lam)


def reduced_local(model: Model, poses: Poses, drivers: Drivers, loads: Loads, rest):
    """The solver's Jacobian in the local coordinates at `poses` (zero increments; ``rest``
    the kept multipliers and driver unknowns), assembled from the trimmed model's blocks
    mapped to the reduced unknowns (:func:`jaxsusp._assembly.assembled_reduced`)."""
    return assembly.assembled_reduced(model, poses, drivers, loads)(rest)


def max_rate(model: Model):
    """The axle's largest rate (N/m): of its bushings (translational, and rotational in
    N*m/rad over 1 m^2; a curve's largest slope between its knots), springs, stops, tyres
    and anti-roll bar; at least ``K0``."""
    rates = [jnp.asarray(K0)]

    def slope(c):
        return jnp.max(jnp.abs(jnp.diff(c.y) / jnp.diff(c.x)))

    for e in model.elements:
        if isinstance(e, Bushing):
            rates += [jnp.max(e.k), jnp.max(e.kt)]
            rates += [slope(c) for c in e.curves if c is not None]
        elif isinstance(e, (CoilSpring, Stop)):
            if e.rate is not None:
                rates.append(jnp.asarray(e.rate))
            if e.curve is not None:
                rates.append(slope(e.curve))
        elif isinstance(e, TorsionBar) and e.rate is not None:
            rates.append(jnp.asarray(e.rate))
    for w in model.wheels:
        if w.tyre_rate is not None:
            rates.append(jnp.asarray(w.tyre_rate))
    k = jnp.max(jnp.stack([jnp.abs(jnp.asarray(r, float)) for r in rates]))
    return jax.lax.stop_gradient(k)


RESOLVED_MOTION = 5e-15  # m: what float64 resolves of a position (about 20 ulp at 1 m)
LOOSEST_FORCE = 1e-6  # x F0 = 0.1 N: the force tolerance is never looser than this
RESOLVABLE_RATE = LOOSEST_FORCE * F0 / RESOLVED_MOTION  # 2e13 N/m


def _row_weights(model: Model):
    """Solver row weights, for the merit and for the convergence test.

    - Merit: the force rows by ``K0 / k_max`` (at most 1), so that a force residual counts as
      the motion it causes in the stiffest element. Without it, the line search of a stiff
      axle rejects good Newton steps because the force rows dominate ``|f|^2`` (the HMMWV
      bushing axle took 11 steps per point, and did not converge with its rates x10).
    - Convergence: forces to ``ATOL * F0`` (1e-7 N) as long as float64 resolves that; with
      rates above ``ATOL * F0 / RESOLVED_MOTION`` (2e7 N/m) to ``k_max * RESOLVED_MOTION``,
      what float64 resolves of the forces of the stiffest element; but never looser than
      0.1 N (``LOOSEST_FORCE * F0``). Rates above ``RESOLVABLE_RATE`` (2e13 N/m) are more
      than float64 resolves next to the axle's other rates (the softer elements' stiffness
      is lost in the stiff one's rounding): such a solve stops before its first Newton step
      as not converged, and :func:`diagnose` says why.
    """
    nq = reduced.tree_of(model).nz
    n = n_unknowns(model)
    k = max_rate(model)
    merit = jnp.ones(n).at[:nq].set(K0 / k)
    floor = k * RESOLVED_MOTION / (ATOL * F0)
    floor = jnp.clip(floor, 1.0, LOOSEST_FORCE / ATOL)
    tol = jnp.ones(n).at[:nq].set(1.0 / floor)
    return merit, tol


def local_jacobian(model: Model, state: State):
    """The solver's Jacobian (rows and columns of ``_residual_reduced``) in the local
    coordinates at ``state`` (increments from its poses, kept multipliers, driver
    unknowns)."""
    y0 = _initial_reduced(model, state)
    nz = reduced.tree_of(model).nz
    return reduced_local(model, state.poses, state.drivers, state.loads, y0[nz:])


def solve_jacobian(model: Model, ref: Poses, drivers: Drivers, loads: Loads):
    """``J(y)`` for the Newton steps: the Jacobian in the local coordinates at the iterate's
    poses, assembled from closed-form blocks and reduced (:func:`reduced_local`); the
    solver turns it into the solve's coordinates (``DampedNewton(local=True)``)."""
    nz = reduced.tree_of(model).nz

    def jac(y):
        return reduced_local(model, reduced.poses(model, ref, y[:nz]), drivers, loads, y[nz:])

    return jac


def _newton_jacobian(y, args):
    """:func:`solve_jacobian` at ``y`` for the solver's ``args`` (a module-level function, so
    that the solver, static data of the implicit adjoint, holds no traced values)."""
    model, ref, drivers, loads = args
    return solve_jacobian(model, ref, drivers, loads)(y)


@jit
def _solve_factored(model, drivers, loads, init, factors, max_steps, multipliers=True, fresh=None):
    """The equilibrium from `init` (or design), and the factors of the solver's Jacobian at
    it in its local coordinates. `factors`: a previous solution's, for the first step (the
    tangent predictor along a continuation), or ``None``; `fresh` (a traced flag): where
    true, `factors` are placeholders (:func:`blank_factors`) and the solve forms its own
    first (the first row of a scan). Without `multipliers` the
    eliminated ball joints' entries of ``State.lam`` are left at zero, for
    :func:`complete_multipliers` to fill in later (a sweep does it for all its rows at once,
    after the continuation)."""
    # The equilibrium does not depend on the poses the solve starts from (they only
    # parametrise the increments), so its derivative is taken with them held: exact at a
    # solution, and a sweep's reverse pass then carries no poses' cotangent from one
    # operating point back to the one before (gradients equal to 2e-12 relative).
    ref = model.design_poses() if init is None else jax.lax.stop_gradient(init.poses)
    y0 = _initial_reduced(model, init)
    _, tol_w = _row_weights(model)
    y, fac, newton = _root((model, ref, drivers, loads), y0, factors, fresh, max_steps=max_steps)
    z, lam_kept, up, phi = _unpack_reduced(model, y)
    poses = reduced.poses(model, ref, z)
    # The solver's last residual (at the returned y, weighed as in the convergence test),
    # without evaluating the residual again.
    res = jnp.max(jnp.abs(newton.f * tol_w))
    result = optx.RESULTS.where(
        jnp.isfinite(res) & (res < 10 * ATOL), newton.result, optx.RESULTS.nonlinear_divergence
    )
    if multipliers:
        lam = _full_multipliers(model, poses, lam_kept, up, phi, loads)
    else:
        kept, _ = _equation_index(model)
        lam = ix.set_rows(jnp.zeros(n_joint_eqs(model), lam_kept.dtype), kept, lam_kept)
    state = State(
        poses=poses,
        lam=lam,
        vertical_force=up,
        phi_sw=phi,
        drivers=drivers,
        loads=loads,
        result=result,
        residual=res,
        steps=newton.newton,
        chords=newton.chords,
    )
    return state, solution_factors(fac, y, reduced.tree_of(model).n_free)


class _Outcome(eqx.Module):
    """What a root find reports besides its root and factors."""

    f: Array  # the last residual
    result: optx.RESULTS
    newton: Array  # Newton steps
    chords: Array


def no_grad(tree):
    """`tree` with a ``stop_gradient`` on every floating-point array (other leaves as they
    are)."""
    return jax.tree_util.tree_map(
        lambda x: jax.lax.stop_gradient(x) if eqx.is_inexact_array(x) else x, tree
    )


def _root(args, y0, factors, fresh, *, max_steps):
    """The root of :func:`_residual_reduced` (``args = (model, ref, drivers, loads)``) by
    :class:`~jaxsusp._solver.DampedNewton` from `y0`, the factors of its Jacobian there (in
    the solve's coordinates) and an :class:`_Outcome`. Differentiated implicitly with those
    factors (:func:`_implicit`).

    The iterations run on inputs without derivatives, and the root gets its derivative from
    :func:`_implicit` (a custom JVP of the identity): a derivative of the whole solve then
    linearises the solver's loop as it was traced, without tracing it again. (As a custom
    JVP of the whole solve, its rule ran the solve once more: in a sweep's gradient, the
    Newton loop traced twice.)"""
    held_args, held_y0, held_factors = no_grad((args, y0, factors))
    y, fac, outcome = _iterate(held_args, held_y0, held_factors, fresh, max_steps)
    return _implicit(y, fac, args), fac, outcome


def _iterate(args, y0, factors, fresh, max_steps):
    model = args[0]
    merit_w, tol_w = _row_weights(model)
    sol: optx.Solution = optx.root_find(
        _residual_reduced,
        DampedNewton(
            n_bodies=reduced.tree_of(model).n_free,
            rotations_first=True,
            n_motion=reduced.tree_of(model).nz,
            atol=ATOL,
            jacobian=_newton_jacobian,
            weights=merit_w,
            tol_weights=tol_w,
            refuse=max_rate(model) > RESOLVABLE_RATE,
            local=True,
            plain=model.plain,
        ),
        y0,
        args=args,
        options=None if factors is None else {"factors": factors, "fresh": fresh},
        # Never differentiated: `_implicit` is the derivative.
        adjoint=optx.ImplicitAdjoint(linear_solver=SolverJacobianSolve()),
        max_steps=max_steps,
        throw=False,
    )
    st = sol.state
    return sol.value, st.factors, _Outcome(st.f, sol.result, st.newton, st.chords)


@eqx.filter_custom_jvp
def _implicit(y, factors, args):
    """`y`, the root of ``_residual_reduced(., args)``, with its implicit derivative."""
    del factors, args
    return y


@_implicit.def_jvp
def _implicit_jvp(primals, tangents):
    """Implicit differentiation of the root ``f(y*, args) = 0``: ``dy* = -(df/dy)^-1
    (df/dargs . t)``, with ``(df/dy)^-1`` from the solver's own factors of its last Jacobian
    (:func:`jaxsusp._solver.local_solve`; the one the compliance matrix uses), so no
    Jacobian or factorisation is formed for the derivative. Linear in the tangents, so
    reverse mode transposes it (the factors' solve transposed). The root does not depend on
    where the solve started, nor on the factors (`y`'s and `factors`' tangents, zero from
    :func:`_root`, are not used). Exact to first order: differentiated again, the rule holds
    the root and the factors constant, so a second derivative through a solve is not exact
    (Limitations)."""
    y, factors, args = primals
    fac = jax.lax.stop_gradient(factors)
    _, df = eqx.filter_jvp(lambda a: _residual_reduced(y, a), (args,), (tangents[2],))
    return y, (None if df is None else -local_solve(fac, df))


def design_state(model: Model) -> State:
    """The unsolved design configuration as a starting point (what ``init=None`` starts at)."""
    return State(
        poses=model.design_poses(),
        lam=jnp.zeros(n_joint_eqs(model)),
        vertical_force=jnp.zeros(2),
        phi_sw=jnp.zeros(()),
        drivers=Drivers(),
        loads=Loads(),
        result=optx.RESULTS.successful,  # type: ignore[arg-type]  # (an equinox enumeration)
        residual=jnp.zeros(()),
        steps=jnp.zeros((), int),
        chords=jnp.zeros((), int),
    )


def blank_factors(model: Model) -> Factors:
    """Placeholder factors of the solver's Jacobian (the carry of a scan before its first
    solve, which forms its own: ``_solve_factored(..., fresh=True)``)."""
    dtype = jnp.result_type(float)
    return _solver.blank_factors(
        n_unknowns(model), reduced.tree_of(model).n_free, dtype, True, model.plain
    )


def _solve(model, drivers, loads, init, max_steps):
    # No `init` starts at the design state, given as `init` (the same start, bitwise the same
    # state): a solve from design and one continued from a state are one compiled program.
    start = _design_start(model) if init is None else init
    return _solve_factored(model, drivers, loads, start, None, max_steps)[0]


@jit
def _design_start(model: Model) -> State:
    """:func:`design_state`, compiled (one small program per model structure, 0.1 s): 0.3 ms a
    call on the five-link against 1.5 ms op by op. Its leaves are JAX arrays, as in a solved
    state (the result code of :func:`design_state` itself is a NumPy one)."""
    return design_state(model)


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
    require_float64()
    _check_arguments(model, loads, init)
    if not model.steered:
        _check_unsteered(rack_travel, steering_wheel_angle, loads)
    if loads is None:
        loads = Loads()
    by_rack = steering_wheel_angle is None
    drivers = Drivers(
        wheel_travel,
        rack_travel if by_rack else steering_wheel_angle,
        wheel_force=wheel_load,
        steering_wheel=not by_rack,
    )
    # One set of array types for every model of a structure (a weakly typed rate would
    # compile the solve anew).
    state = _solve(strong_floats(model), drivers, loads, init, max_steps)
    if throw:
        if _is_traced(state.residual):
            state = eqx.error_if(state, ~state.converged, "jaxsusp: equilibrium did not converge")
        elif not bool(state.converged):
            raise EquilibriumError(failure_message(state) + "; " + diagnose(model, state))
    return state


def check_model(who: str, model) -> None:
    """An :class:`InputError` naming `who` unless `model` is a :class:`Model`."""
    if not isinstance(model, Model):
        hint = " (load it first: model = jaxsusp.load(path))" if isinstance(model, str) else ""
        raise InputError(
            f"{who}: model: expected a jaxsusp.Model, got {type(model).__name__}{hint}"
        )


def _check_arguments(model, loads, init) -> None:
    """An :class:`InputError` for a `model`, `loads` or `init` of the wrong type: the error
    of :func:`solve` where it is called, not a shape error from deep inside the solver."""
    check_model("jaxsusp.solve", model)
    if loads is not None and not isinstance(loads, Loads):
        raise InputError(
            f"jaxsusp.solve: loads: expected a jaxsusp.Loads, got {type(loads).__name__} "
            "(e.g. jaxsusp.Loads(contact_force=[[0, 0, 3000], [0, 0, 3000]]))"
        )
    if init is not None and not isinstance(init, State):
        raise InputError(
            f"jaxsusp.solve: init: expected a jaxsusp.State (what an earlier solve returned), "
            f"got {type(init).__name__}"
        )


def _check_unsteered(rack_travel, steering_wheel_angle, loads) -> None:
    """An :class:`InputError` for a steering input given to an unsteered axle (no rack,
    :attr:`Model.steered`): it would only move the placeholder rack. Traced values pass."""
    for name, v in (
        ("rack_travel", rack_travel),
        ("steering_wheel_angle", steering_wheel_angle),
        ("loads.rack_force", None if loads is None else loads.rack_force),
    ):
        if v is None or _is_traced(v):
            continue
        if np.any(np.asarray(v) != 0.0):
            raise InputError(
                f"jaxsusp.solve: {name}: an unsteered axle (toe links to the body) has no rack; "
                f"got {np.asarray(v).tolist()!r} (leave it at 0)"
            )


def failure_message(state: State) -> str:
    d = state.drivers
    wt = [float(v) for v in d.wheel_travel]
    wf = [float(v) for v in d.wheel_force]
    st = float(d.steer)
    by_rack = float(d.steer_mode) > 0.5
    what = "rack travel" if by_rack else "steering-wheel angle"
    unit = "mm" if by_rack else "deg"
    where = (
        f"wheel load ({wf[0]:g}, {wf[1]:g}) N"
        if float(d.force_mode[0]) > 0.5
        else f"wheel travel ({wt[0]:g}, {wt[1]:g}) mm"
    )
    outcome: str = optx.RESULTS[state.result]  # type: ignore  # (an equinox enumeration)
    return (
        f"equilibrium did not converge at {where}, "
        f"{what} {st:g} {unit}: max scaled residual {float(state.residual):.3g} after "
        f"{int(state.steps)} Newton steps ({outcome or 'diverged'})"
    )


def diagnose(model: Model, state: State) -> str:
    """Where a failed state is worst: the most violated joint (the axle may not assemble
    there), or the worst force balance (with the axle's largest rate where float64 cannot
    resolve it). :func:`jaxsusp._plausibility.explain_failure` tells the two causes apart
    for an elastic axle in a load case."""
    from ._model import Distance, Inline, Spherical

    nq = 6 * model.n_bodies
    Q, g, *_ = generalized_forces(
        model,
        state.poses,
        jnp.zeros(nq),
        state.lam,
        state.vertical_force,
        state.phi_sw,
        state.loads,
    )
    g = jnp.abs(g)
    if not bool(jnp.all(jnp.isfinite(g))):
        return "the Newton iteration diverged (a singular configuration)"
    if g.shape[0] and float(jnp.max(g)) > 1e-6:
        k = int(jnp.argmax(g))
        name = joint_equation_names(model)[k]
        joint = next(j for j in model.joints if j.name == name)
        keys: tuple[str, ...]
        if isinstance(joint, Distance):
            keys = (joint.key_i, joint.key_j)
        elif isinstance(joint, (Spherical, Inline)):
            keys = (joint.key,)
        else:
            keys = ()
        side = {"L": "left", "R": "right"}.get(name.split(".")[0], "")
        pts = ", ".join(k.split(".", 1)[-1] for k in keys)
        return (
            f"largest joint violation {float(g[k]) * 1e3:.3g} mm at the {side} "
            f"'{name.split('.', 1)[-1]}' joint"
            + (f" (hardpoints {pts})" if pts else "")
            + ": the axle may not assemble here (a link at a dead point or out of reach)"
        )
    f = jnp.abs(Q.reshape(-1, 6)).max(axis=1)
    b = int(jnp.argmax(f))
    msg = f"largest force imbalance {float(f[b]):.3g} N on body '{model.body_names[b]}'"
    rate = float(max_rate(model))
    if rate > RESOLVABLE_RATE:
        msg += (
            f"; the axle's largest rate, {rate:.3g} N/m, is more than float64 resolves next to "
            f"its other elements (rates up to {RESOLVABLE_RATE:.0e} N/m converge): use a "
            "joint instead of so stiff a bushing"
        )
    return msg
