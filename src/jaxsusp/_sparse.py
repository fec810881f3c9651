"""Sparse Jacobians of the equilibrium residual by column colouring.

Every joint and element couples at most two bodies, so the residual's Jacobian is sparse
(about 8 % of the entries of the five-link axle's 100 x 100 are structurally non-zero).
Columns that never share a non-zero row can be probed by one forward-mode direction together:
``jax.jvp`` along the sum of their unit vectors gives all of them at once, and the known
pattern sorts the result back into place. The five-link axle's 100 columns need 28 directions
instead of 100, and the Jacobian is exact (no finite differences), so the Newton step and the
compliance matrix are unchanged to rounding.

The pattern is read off the topology (which bodies each element and joint joins, and what
kind of joint it is), not off the force laws or a numerical probe, so an element that
happens to be inactive at one point (a bump stop out of contact) still has its entries.
``tests/test_sparse.py`` checks it against ``jax.jacfwd``.

The solver no longer uses it: its Jacobian is assembled from per-element closed-form blocks
(:mod:`jaxsusp._assembly`): for the five-link axle batched, 130 instead of 590 us per point
and 8x fewer floating-point operations. It stays as the independent second method the
tests and benchmarks compare with.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ._model import BATCHED_JOINTS, CHASSIS, Orientation, Spherical, TorsionBar, grouped


def _bodies(item, nb: int) -> tuple:
    """The bodies (not the chassis) an element or joint joins; all of them for a kind that
    does not say (a custom element), so that its pattern is dense rather than wrong."""
    if isinstance(item, TorsionBar):
        ids = (item.left, item.right)
    elif isinstance(getattr(item, "i", None), int) and isinstance(getattr(item, "j", None), int):
        ids = (item.i, item.j)
    else:
        return tuple(range(nb))
    return tuple(sorted({b for b in ids if b != CHASSIS}))


def _joint_rows(joint) -> np.ndarray:
    """``(equations, 6)``: which of a body's coordinates each joint equation moves.

    A ball joint's equation ``c`` is the ``c`` component of the gap between the two bodies'
    copies of the point: their ``c`` translation and their rotations. An orientation lock
    reads rotations only. Anything else (distance, inline, a new kind) is taken as full.
    """
    m = np.ones((joint.size(), 6), bool)
    if isinstance(joint, Spherical):
        m[:, :3] = np.eye(3, dtype=bool)
    elif isinstance(joint, Orientation):
        m[:, :3] = False
    return m


def residual_pattern(model, *, drivers: bool = True) -> np.ndarray:
    """Structural non-zeros of the residual's Jacobian, ``(m, n)`` bool.

    With ``drivers`` the layout is the solver's (``_residual_solve``): columns ``dq`` (6 per
    body), ``lam`` (per joint equation), the two vertical forces and the steering-wheel angle;
    rows the generalized forces, the joint equations and the three driver rows. Without, it
    is the released residual's (columns ``dq, lam``; rows forces and joints).

    The generalized forces are ``Q = -D^T f(d) - G^T lam + loads`` with the deflections
    ``d(q)`` and joint equations ``g(q)``, so ``dQ/dq = -D^T (df/dd) D - sum f_a d2 d_a /dq2
    - sum lam_k d2 g_k / dq2 + ...``: every element couples all coordinates of the bodies it
    joins, whatever its force law does (a bump stop out of contact keeps its entries), and so
    does every joint but the ball joint, whose equation is separable; a joint's equations and
    multipliers follow :func:`_joint_rows`. Only the topology is read, so this works on a
    traced model too.
    """
    nb = model.n_bodies
    nq = 6 * nb
    groups, rest = grouped(model.joints, BATCHED_JOINTS)
    joints = [j for _, js in groups for j in js] + rest  # the order of the multipliers
    nj = sum(j.size() for j in joints)
    n = nq + nj + (3 if drivers else 0)
    P = np.zeros((n, n), bool)

    def q(b):
        return slice(6 * b, 6 * b + 6)

    def couple(bodies):
        for a in bodies:
            for b in bodies:
                P[q(a), q(b)] = True

    for e in model.elements:
        couple(_bodies(e, nb))
    row = nq
    for j in joints:
        bs = _bodies(j, nb)
        if isinstance(j, Spherical):
            # ``lam . g`` with ``g = x_i(q_i) - x_j(q_j)`` is separable: no coupling between
            # the bodies, only each body's own rotations (the lever turns).
            for b in bs:
                r = slice(6 * b + 3, 6 * b + 6)
                P[r, r] = True
        else:
            couple(bs)
        k = slice(row, row + j.size())
        for b in bs:
            P[k, q(b)] = _joint_rows(j)  # the equations move with the bodies
            P[q(b), k] = _joint_rows(j).T  # the multipliers load them
        row += j.size()
    couple((model.rack,))  # the column stiffness and assist on the rack travel
    for w in model.wheels:
        couple((w.carrier,))  # the moment of the contact force turns with the carrier
    if drivers:
        up, steer = nq + nj, nq + nj + 2
        for i, w in enumerate(model.wheels):
            P[q(w.carrier), up + i] = True  # the jack or tyre force, the loaded radius
            P[up + i, 6 * w.carrier + 2] = True  # the height driver reads the carrier's z
            P[up + i, up + i] = True  # force mode, or the tyre's pad
        P[q(model.rack), steer] = True  # the column torque on the rack
        P[steer, 6 * model.rack + 1] = True  # rack travel
        P[steer, steer] = True
    return P


def colouring(P: np.ndarray) -> np.ndarray:
    """Greedy colouring of the columns (largest first): same colour, no shared row."""
    n = P.shape[1]
    colour = -np.ones(n, int)
    share = (P.T.astype(np.int32) @ P.astype(np.int32)) > 0  # columns sharing a row
    for c in np.argsort(-P.sum(axis=0), kind="stable"):
        used = set(colour[share[c] & (colour >= 0)].tolist())
        k = 0
        while k in used:
            k += 1
        colour[c] = k
    return colour


def sparse_jacobian(f, P: np.ndarray):
    """``J(y)`` of ``f`` with the structural pattern ``P``: one ``jvp`` per colour."""
    colour = colouring(P)
    seeds = np.zeros((colour.max() + 1, P.shape[1]))
    seeds[colour, np.arange(P.shape[1])] = 1.0

    def jac(y):
        _, JS = jax.vmap(lambda s: jax.jvp(f, (y,), (s,)))(jnp.asarray(seeds, y.dtype))
        return jnp.where(P, JS.T[:, colour], 0.0)  # JS: (colours, m)

    return jac


def n_colours(model) -> int:
    return int(colouring(residual_pattern(model)).max() + 1)
