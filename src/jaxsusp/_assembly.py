"""The solver's Jacobian assembled from per-element blocks.

Every joint, element, the rack and each wheel contributes to the residual of
:func:`jaxsusp._equilibrium._residual_solve` through a few unknowns only: the increments of
the one or two bodies it joins, its own multipliers, a wheel's vertical force, the held
steering-wheel angle. Each such *piece* is a small function from those local unknowns to its
rows, and its Jacobian block (a bushing's 12 x 12 over its two bodies, a ball joint's
15 x 15 with its three multipliers) is taken by forward mode over its own unknowns. Pieces of
one kind are evaluated together as arrays: one ``jax.linearize`` of the whole group and one
probe per local unknown (12 for a bushing) give every block of the group at once, since an
item's rows depend on its own unknowns only. The blocks are scattered into the global
matrix at indices fixed by the topology.

So a Newton step probes each piece with as many directions as it has unknowns (at most 15),
instead of probing the whole residual with one direction per colour of the global pattern
(28 for the five-link axle), and nothing of size (batch x directions x whole axle) is formed.

The pieces add up to the residual: :func:`assembled` returns both, and
``tests/test_assembly.py`` checks them against ``_residual_solve`` and ``jax.jacfwd`` of it.
Elements and joints of the batched kinds (:data:`jaxsusp._model.BATCHED_ELEMENTS`,
:data:`~jaxsusp._model.BATCHED_JOINTS`) form one group per kind, and so do springs and stops
together and the inline and orientation joints (:data:`~jaxsusp._model.ROW_JOINTS`, one item
per equation); any other (a custom kind) is a group of one, evaluated through its own
``deflection`` and ``force`` (or ``residual``) on the bodies it joins, so a new element type
needs no code here.

The chassis is fixed: an item's end on the chassis reads an unknown that is always zero (the
padding entry of the unknowns) and writes to a row that is dropped.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from . import _indexing as ix
from ._model import (
    BATCHED_ELEMENTS,
    BATCHED_JOINTS,
    CHASSIS,
    ROW_JOINTS,
    Bushing,
    Distance,
    Orientation,
    Poses,
    Spherical,
    TorsionBar,
    _design_length,
    axis_of,
    batch_deflection,
    batch_force,
    batch_residual,
    bushing_frame,
    equation_rows,
    grouped,
    line_forces,
    split_lines,
    torsion_arms,
)
from ._rotation import (
    exp_so3,
    exp_so3_local,
    left_jacobian,
    left_jacobian_inverse,
    left_jacobian_local,
    log_so3,
    skew,
)


class Group(NamedTuple):
    """Items of one kind: ``fn(Y) -> F`` with ``Y`` (items, c) their local unknowns, read
    from the unknowns at ``cols``, and ``F`` (items, r) their contributions to the rows at
    ``rows`` (indices into the padded unknowns and rows). ``block(Y) -> (F, dF/dY)``, where
    given, is the same in closed form, valid where the pose increments in ``Y`` are zero
    (the local coordinates at the poses, :func:`local`)."""

    cols: np.ndarray
    rows: np.ndarray
    fn: Callable
    block: Callable | None = None


def _hess(a, r):
    """Hessian in ``delta`` of ``a . exp(delta) r`` at ``delta = 0``:
    ``(a r^T + r a^T) / 2 - (a . r) I`` (from the second-order term ``delta x (delta x r) / 2``)."""
    ar = jnp.sum(a * r, axis=-1)[..., None, None]
    outer = a[..., :, None] * r[..., None, :]
    return 0.5 * (outer + jnp.swapaxes(outer, -1, -2)) - ar * jnp.eye(3)


def _point_jacobian(r_i, r_j):
    """``d(x_i - x_j)/d(dp_i, delta_i, dp_j, delta_j)`` (items, 3, 12) at zero increments,
    ``x = p + exp(delta) r`` for the levers ``r_i``, ``r_j`` (world)."""
    eye = jnp.broadcast_to(jnp.eye(3), r_i.shape + (3,))
    return jnp.concatenate([eye, -skew(r_i), -eye, skew(r_j)], axis=-1)


def _rotation_hessians(a_i, r_i, a_j, r_j, size):
    """(items, size, size) zeros but for ``_hess(a_i, r_i)`` on ``delta_i`` (columns 3:6)
    and ``-_hess(a_j, r_j)`` on ``delta_j`` (9:12): the Hessian of ``a_i . x_i - a_j . x_j``."""
    H = jnp.zeros(r_i.shape[:1] + (size, size))
    H = H.at[:, 3:6, 3:6].set(_hess(a_i, r_i))
    return H.at[:, 9:12, 9:12].add(-_hess(a_j, r_j))


def _bodies(item, nb: int) -> tuple:
    """The bodies an item joins, chassis included as ``CHASSIS``; all bodies for a kind that
    does not say (a custom element: its blocks are then dense rather than wrong)."""
    if isinstance(item, TorsionBar):
        return (item.left, item.right)
    if isinstance(getattr(item, "i", None), int) and isinstance(getattr(item, "j", None), int):
        return (item.i, item.j)
    return tuple(range(nb))


def layout(model):
    """Offsets of the solver's unknowns and rows: (nq, nj, joint order, first equation of
    each joint in that order)."""
    nb = model.n_bodies
    nq = 6 * nb
    jgroups, jrest = grouped(model.joints, BATCHED_JOINTS)
    order = [j for _, js in jgroups for j in js] + jrest
    first, k = {}, nq
    for j in order:
        first[id(j)] = k
        k += j.size()
    return nq, k - nq, jgroups, jrest, first


def _block_indices(pairs):
    """Global (row, column) of every entry of the blocks of all groups, flat: ``pairs`` are
    each group's (rows, cols), (items, r) and (items, c)."""
    rows = [np.broadcast_to(r[:, :, None], r.shape + c.shape[1:]).ravel() for r, c in pairs]
    cols = [np.broadcast_to(c[:, None, :], r.shape + c.shape[1:]).ravel() for r, c in pairs]
    return np.concatenate(rows), np.concatenate(cols)


def assembled(model, ref: Poses, drivers, loads, *, closed_form: bool = False):
    """``fn(y) -> (f, J)``: the solver's residual ``_residual_solve(y, (model, ref, drivers,
    loads))`` and its Jacobian, assembled from the pieces' blocks. With `closed_form`, the
    kinds that have one use their closed-form block: valid only for ``y`` with zero pose
    increments (the local coordinates at ``ref``)."""
    groups, n, m = _groups(model, ref, drivers, loads, local=closed_form)

    # One scatter for all blocks: their entries' rows and columns, fixed by the topology.
    rows, cols = _block_indices([(g.rows, g.cols) for g in groups])
    frows = np.concatenate([g.rows.ravel() for g in groups])

    def fn(y):
        y_ext = jnp.concatenate([y, jnp.zeros((1,), y.dtype)])
        outs, blocks = [], []
        for g in groups:
            Y = ix.rows(y_ext, g.cols)
            if closed_form and g.block is not None:
                out, dF = g.block(Y)
            else:
                c = Y.shape[1]
                out, lin = jax.linearize(g.fn, Y)
                seeds = jnp.broadcast_to(jnp.eye(c, dtype=y.dtype)[:, None, :], (c,) + Y.shape)
                dF = jnp.moveaxis(jax.vmap(lin)(seeds), 0, 2)  # (items, r, c)
            outs.append(out.ravel())
            blocks.append(dF.ravel())
        f = ix.add_at((m + 1,), (frows,), jnp.concatenate(outs))
        J = ix.add_at((m + 1, n + 1), (rows, cols), jnp.concatenate(blocks))
        return f[:m], J[:m, :n]

    return fn


def assembled_reduced(model, poses: Poses, drivers, loads):
    """``jac(rest) -> J``: the solver's Jacobian in reduced coordinates
    (:mod:`jaxsusp._reduced`) in the local coordinates at `poses` (zero increments; ``rest``
    the kept multipliers and the driver unknowns), assembled block by block.

    The pieces are those of the model without the eliminated ball joints, in the full
    layout. Each item's block ``B`` over its full unknowns is mapped by its own rows of
    ``T = d dq / dz``, ``T_item^T B T_item``, to the few reduced unknowns its bodies move with,
    and only those blocks are scattered (with the forces times the positions' second
    derivatives, ``H``, from the assembled full forces). ``poses`` must close the eliminated
    joints (they come from :func:`jaxsusp._reduced.poses`)."""
    from . import _reduced as reduced

    trim = reduced.trimmed(model)
    groups, n, m = _groups(trim, poses, drivers, loads, local=True)
    tree = reduced.tree_of(model)
    nq = 6 * model.n_bodies
    nr = tree.nz + n - nq
    maps = [reduced.reduced_columns(model, n, g.cols) for g in groups]
    rows, cols = _block_indices([(rc, rc) for rc, _ in maps])
    frows = np.concatenate([g.rows.ravel() for g in groups])

    def jac(rest):
        y_ext = jnp.concatenate([jnp.zeros((nq,), rest.dtype), rest, jnp.zeros((1,), rest.dtype)])
        values = reduced.tangent_values(model, poses)
        outs, blocks = [], []
        for g, (_, idx) in zip(groups, maps, strict=True):
            Y = ix.rows(y_ext, g.cols)
            if g.block is not None:
                out, dF = g.block(Y)
            else:
                nc = Y.shape[1]
                out, lin = jax.linearize(g.fn, Y)
                seeds = jnp.broadcast_to(jnp.eye(nc, dtype=Y.dtype)[:, None, :], (nc,) + Y.shape)
                dF = jnp.moveaxis(jax.vmap(lin)(seeds), 0, 2)  # (items, r, c)
            Tg = ix.rows(values, idx)  # (items, c, w)
            outs.append(out.ravel())
            blocks.append(jnp.einsum("kaw,kab,kbv->kwv", Tg, dF, Tg).ravel())
        vals = jnp.concatenate(blocks)
        r, c = rows, cols
        f = ix.add_at((m + 1,), (frows,), jnp.concatenate(outs))
        hess = reduced.hessian_blocks(model, poses, f[:nq])
        if hess is not None:
            r, c = np.concatenate([r, hess[0]]), np.concatenate([c, hess[1]])
            vals = jnp.concatenate([vals, hess[2]])
        J = ix.add_at((nr + 1, nr + 1), (r, c), vals)
        return J[:nr, :nr]

    return jac


def local(model, poses: Poses, drivers, loads):
    """``J(rest)``: the solver's Jacobian in the local coordinates at `poses` (zero pose
    increments; ``rest`` the multipliers and driver unknowns, ``y[6 nb:]``), assembled from
    the closed-form blocks where a kind has one."""
    fn = assembled(model, poses, drivers, loads, closed_form=True)
    nq = 6 * model.n_bodies

    def jac(rest):
        return fn(jnp.concatenate([jnp.zeros((nq,), rest.dtype), rest]))[1]

    return jac


def _groups(model, ref: Poses, drivers, loads, local: bool = False):
    """The pieces of the residual (:class:`Group`). With `local` their functions are only
    valid, with their first and second derivatives, at zero pose increments (rotations by
    :func:`~jaxsusp._rotation.exp_so3_local`): what the Jacobian in the local coordinates at
    `ref` needs, with a smaller trace."""
    from ._equilibrium import F0, K0, loaded_radius
    from ._units import DEG, MM

    expm = exp_so3_local if local else exp_so3
    jac_l = left_jacobian_local if local else left_jacobian

    nb = model.n_bodies
    nq, nj, jgroups, jrest, first = layout(model)
    n = m = nq + nj + 3
    pad = n  # the padding unknown (always 0) and the dropped row
    up0, steer0 = nq + nj, nq + nj + 2

    p_ext = jnp.concatenate([ref.p, jnp.zeros((1, 3))])
    R_ext = jnp.concatenate([ref.R, jnp.eye(3)[None]])
    X_ext = jnp.stack([model.points[k] for k in model.body_ref] + [jnp.zeros(3)])

    def q_index(b):
        return [pad] * 6 if b == CHASSIS else list(range(6 * b, 6 * b + 6))

    def poses_of(bodies, Yq):
        """Per-item poses of ``bodies`` (items, 2) from their increments ``Yq`` (items, 2, 6),
        as the ``ext`` of :mod:`jaxsusp._model`'s batched kinds: every item's first body,
        then every item's second (the chassis, -1, reads its fixed pose)."""
        idx = np.asarray(bodies).T.reshape(-1)
        dq = jnp.swapaxes(Yq, 0, 1).reshape(-1, 6)
        p = ix.rows(p_ext, idx) + dq[:, :3]
        R = jax.vmap(expm)(dq[:, 3:]) @ ix.rows(R_ext, idx)
        return p, R, ix.rows(X_ext, idx)

    def levers(ends, keys_i, keys_j):
        """Current positions ``x`` and levers ``r = x - p`` (world) of the points ``keys_i``
        on each item's first body and ``keys_j`` on its second; and the second's pose."""
        I = np.asarray([e[0] for e in ends])
        J = np.asarray([e[1] for e in ends])
        Xi = jnp.stack([model.points[k] for k in keys_i])
        Xj = jnp.stack([model.points[k] for k in keys_j])
        r_i = jnp.einsum("kab,kb->ka", ix.rows(R_ext, I), Xi - ix.rows(X_ext, I))
        r_j = jnp.einsum("kab,kb->ka", ix.rows(R_ext, J), Xj - ix.rows(X_ext, J))
        return (
            ix.rows(p_ext, I) + r_i,
            r_i,
            ix.rows(p_ext, J) + r_j,
            r_j,
            ix.rows(p_ext, J),
            ix.rows(R_ext, J),
            ix.rows(R_ext, I),
        )

    groups = []

    def add(cols, rows, fn, block=None):
        groups.append(Group(np.asarray(cols, int), np.asarray(rows, int), fn, block))

    def pair_cols(items):
        return [q_index(it.i) + q_index(it.j) for it in items]

    # Bushings (and any other batched element kind): forces on their two bodies.
    egroups, erest = grouped(model.elements, BATCHED_ELEMENTS)
    for kind, es in egroups:
        k = len(es)
        pair = (np.arange(k), k + np.arange(k))
        ends = [_bodies(e, nb) for e in es]

        def fn(Y, kind=kind, es=es, pair=pair, ends=ends):
            def defl(Y):
                ext = poses_of(ends, Y.reshape(-1, 2, 6))
                return batch_deflection(kind, model, ext, es, bodies=pair)

            d, vjp = jax.vjp(defl, Y)
            (Q,) = vjp(-batch_force(kind, es, d))
            return Q / F0

        block = None
        if kind is Bushing:
            geo = levers(ends, *[[e.key for e in es]] * 2)
            block = functools.partial(_bushing_block, model, es, geo)
        elif kind is TorsionBar:
            I, J = (np.asarray(b) for b in zip(*ends))
            block = functools.partial(
                _torsion_block, model, es, ix.rows(R_ext, I), ix.rows(R_ext, J)
            )
        cols = [q_index(i) + q_index(j) for i, j in ends]
        add(cols, cols, fn, block)

    # Ball joints and distance links: reactions on their bodies, and their equations.
    for kind, js in jgroups:
        k = len(js)
        s = js[0].size()
        pair = (np.arange(k), k + np.arange(k))
        ends = [(j.i, j.j) for j in js]

        def joint_fn(Y, kind=kind, js=js, pair=pair, s=s, ends=ends):
            def gap(Yq):
                ext = poses_of(ends, Yq.reshape(-1, 2, 6))
                return batch_residual(kind, model, ext, js, bodies=pair).reshape(-1, s)

            g, vjp = jax.vjp(gap, Y[:, :12])
            (Q,) = vjp(-Y[:, 12:] * K0)
            return jnp.concatenate([Q / F0, g], axis=1)

        if kind is Spherical:
            block = functools.partial(_ball_block, levers(ends, *[[j.key for j in js]] * 2))
        elif kind is Distance:
            geo = levers(ends, [j.key_i for j in js], [j.key_j for j in js])
            L0 = jnp.stack([_design_length(model, j.key_i, j.key_j) for j in js])
            block = functools.partial(_distance_block, geo, L0)
        else:
            block = None
        q = pair_cols(js)
        eq = [list(range(first[id(j)], first[id(j)] + s)) for j in js]
        cols = [a + b for a, b in zip(q, eq)]
        add(cols, cols, joint_fn, block)

    # Inline and orientation joints: one item per equation, evaluated together per kind.
    rest = []
    for kind in ROW_JOINTS:
        js = [j for j in jrest if type(j) is kind]
        if not js:
            continue
        rows_k = equation_rows(kind, model, js)
        m_k = len(rows_k.i)
        pair = (np.arange(m_k), m_k + np.arange(m_k))
        ends = list(zip(rows_k.i, rows_k.j))

        def fn(Y, kind=kind, js=js, pair=pair, ends=ends):
            def gap(Yq):
                ext = poses_of(ends, Yq.reshape(-1, 2, 6))
                return batch_residual(kind, model, ext, js, bodies=pair)

            g, vjp = jax.vjp(gap, Y[:, :12])
            (Q,) = vjp(-Y[:, 12] * K0)
            return jnp.concatenate([Q / F0, g[:, None]], axis=1)

        I = np.asarray(rows_k.i)
        J = np.asarray(rows_k.j)
        b_w = jnp.einsum("kab,kb->ka", ix.rows(R_ext, J), rows_k.b)
        if kind is Orientation:
            a_w = jnp.einsum("kab,kb->ka", ix.rows(R_ext, I), rows_k.a)
            block = functools.partial(_orientation_block, a_w, b_w)
        else:
            geo = levers(ends, list(rows_k.keys), list(rows_k.keys))
            block = functools.partial(_inline_block, geo, b_w)
        q = [q_index(i) + q_index(j) for i, j in ends]
        eq = [first[id(j)] + k for j in js for k in range(j.size())]
        add([c + [e] for c, e in zip(q, eq)], [c + [e] for c, e in zip(q, eq)], fn, block)
    rest = [j for j in jrest if type(j) not in ROW_JOINTS]

    # Springs and stops: forces along the line between two points.
    lines, erest = split_lines(erest)
    if lines:
        ends = [(e.i, e.j) for e in lines]
        geo = levers(ends, [e.key_i for e in lines], [e.key_j for e in lines])
        law = functools.partial(line_forces, lines)

        def line_fn(Y):
            p, R, X = poses_of(ends, Y.reshape(-1, 2, 6))
            k = len(lines)
            Xi = jnp.stack([model.points[e.key_i] for e in lines])
            Xj = jnp.stack([model.points[e.key_j] for e in lines])

            def length(Y):
                p, R, X = poses_of(ends, Y.reshape(-1, 2, 6))
                xi = p[:k] + jnp.einsum("kab,kb->ka", R[:k], Xi - X[:k])
                xj = p[k:] + jnp.einsum("kab,kb->ka", R[k:], Xj - X[k:])
                return jnp.linalg.norm(xi - xj, axis=-1)

            L, vjp = jax.vjp(length, Y)
            (Q,) = vjp(-law(L))
            return Q / F0

        cols = pair_cols(lines)
        add(cols, cols, line_fn, functools.partial(_line_block, law, geo))

    # Everything else, one by one, through its own deflection/force or residual.
    def single(item, is_joint):
        bodies = [b for b in _bodies(item, nb) if b != CHASSIS]
        s = item.size() if is_joint else 0
        idx = jnp.asarray(bodies, int)

        def fn(Y):
            def geo(Yq):
                dq = Yq.reshape(len(bodies), 6)
                p = ref.p.at[idx].set(ref.p[idx] + dq[:, :3])
                R = ref.R.at[idx].set(jax.vmap(expm)(dq[:, 3:]) @ ref.R[idx])
                poses = Poses(p=p, R=R)
                return item.residual(model, poses) if is_joint else item.deflection(model, poses)

            nql = 6 * len(bodies)
            d, vjp = jax.vjp(geo, Y[0, :nql])
            cot = -Y[0, nql:] * K0 if is_joint else -item.force(d)
            (Q,) = vjp(cot)
            parts = [Q / F0] + ([d] if is_joint else [])
            return jnp.concatenate(parts)[None]

        cols = [c for b in bodies for c in q_index(b)]
        if is_joint:
            cols += list(range(first[id(item)], first[id(item)] + s))
        add([cols], [cols], fn)

    for e in erest:
        single(e, False)
    for j in rest:
        single(j, True)

    # The rack: column stiffness and assist, the applied rack force, the steering driver.
    rack = model.rack
    rack_y0 = model.points[model.body_ref[rack]][1]
    st = model.steering

    def rack_fn(Y):
        dq, phi = Y[0, :6], Y[0, 6]
        u = ref.p[rack, 1] + dq[1] - rack_y0
        F = st.rack_force(u, phi) + loads.rack_force
        sm = drivers.steer_mode
        row = sm * (u - drivers.steer * MM) + (1.0 - sm) * (phi - drivers.steer * DEG)
        Q = jnp.zeros(6).at[1].set(F)
        return jnp.concatenate([Q / F0, row[None]])[None]

    add([q_index(rack) + [steer0]], [q_index(rack) + [steer0]], rack_fn)

    # Each wheel: jack or tyre force, the applied loads, the height or force driver.
    for i, w in enumerate(model.wheels):

        def wheel_fn(Y, i=i, w=w):
            dq, up = Y[0, :6], Y[0, 6] * F0
            R = loaded_radius(model, i, up)
            Fcp = loads.contact_force[i]
            F = Fcp + loads.center_force[i] + jnp.array([0.0, 0.0, 1.0]) * up
            lever = jnp.array([0.0, 0.0, -1.0]) * R
            M = loads.center_moment[i] * MM + jnp.cross(lever, Fcp)
            Q = jnp.concatenate([F, jac_l(dq[3:]).T @ M])
            height = ref.p[w.carrier, 2] + dq[2] - model.points[w.center_key][2]
            if w.tyre_rate is not None:
                height = height + up / w.tyre_rate
            fm = drivers.force_mode[i]
            row = (1.0 - fm) * (height - drivers.wheel_travel[i] * MM) + fm * (
                (up - drivers.wheel_force[i]) / F0
            )
            return jnp.concatenate([Q / F0, row[None]])[None]

        idx = q_index(w.carrier) + [up0 + i]
        add([idx], [idx], wheel_fn)

    return groups, n, m


def _ball_block(geo, Y):
    """Ball joints: ``g = x_i - x_j``; rows ``Q_i, Q_j, g``, columns ``q_i, q_j, lam``."""
    from ._equilibrium import F0, K0

    x_i, r_i, x_j, r_j = geo[:4]
    lam = Y[:, 12:] * K0
    G = _point_jacobian(r_i, r_j)  # (k, 3, 12)
    Q = -jnp.einsum("kcq,kc->kq", G, lam)
    B = jnp.zeros(Y.shape[:1] + (15, 15))
    B = B.at[:, :12, :12].set(-_rotation_hessians(lam, r_i, lam, r_j, 12) / F0)
    B = B.at[:, :12, 12:].set(-jnp.swapaxes(G, 1, 2) * (K0 / F0))
    B = B.at[:, 12:, :12].set(G)
    return jnp.concatenate([Q / F0, x_i - x_j], axis=1), B


def _distance_block(geo, L0, Y):
    """Distance links: ``g = (|x_i - x_j|^2 - L0^2) / (2 L0)``."""
    from ._equilibrium import K0

    x_i, r_i, x_j, r_j = geo[:4]
    lam = Y[:, 12] * K0
    D = _point_jacobian(r_i, r_j)
    d = x_i - x_j
    n = d / L0[:, None]
    G = jnp.einsum("kc,kcq->kq", n, D)
    g = (jnp.sum(d * d, axis=-1) - L0**2) / (2.0 * L0)
    H = jnp.einsum("kcq,kcr->kqr", D, D) / L0[:, None, None]
    H = H + _rotation_hessians(n, r_i, n, r_j, 12)
    return _joint_row_block(G, H, lam, g)


def _torsion_block(model, bars, R_l, R_r, Y):
    """Anti-roll bars: ``d = theta_l - theta_r``, each half's angle
    ``theta = atan2(s, c)`` about the bar's axis ``a`` (:func:`~jaxsusp._model.torsion_angle`)
    with ``s = (a x u0) . u``, ``c = u0 . u``, linear in the arm ``u = exp(delta) R u0``:
    their gradients and Hessians in the body's turn ``delta`` are those of a point on it
    (``_hess``), composed with atan2's."""
    from ._equilibrium import F0

    a, u0 = torsion_arms(model, bars)
    k = Y.shape[0]

    def half(u0, R):
        w = jnp.einsum("kij,kj->ki", R, u0)  # the arm now
        p = jnp.cross(a, u0)
        s, c = jnp.sum(p * w, axis=-1), jnp.sum(u0 * w, axis=-1)
        gs, gc = jnp.cross(w, p), jnp.cross(w, u0)
        r2 = s * s + c * c
        ts, tc = c / r2, -s / r2
        tss, tsc = -2.0 * s * c / r2**2, (s * s - c * c) / r2**2
        g = ts[:, None] * gs + tc[:, None] * gc

        def outer(u, v):
            return u[:, :, None] * v[:, None, :]

        H = ts[:, None, None] * _hess(p, w) + tc[:, None, None] * _hess(u0, w)
        H = H + tss[:, None, None] * (outer(gs, gs) - outer(gc, gc))
        H = H + tsc[:, None, None] * (outer(gs, gc) + outer(gc, gs))
        return jnp.arctan2(s, c), g, H

    t_l, g_l, H_l = half(u0[:, 0], R_l)
    t_r, g_r, H_r = half(u0[:, 1], R_r)
    f, df = jax.jvp(lambda d: batch_force(TorsionBar, bars, d), (t_l - t_r,), (jnp.ones(k),))
    o = jnp.zeros((k, 3))
    D = jnp.concatenate([o, g_l, o, -g_r], axis=1)  # (k, 12)
    H = jnp.zeros((k, 12, 12)).at[:, 3:6, 3:6].set(H_l).at[:, 9:12, 9:12].set(-H_r)
    Q = -D * f[:, None]
    K = -df[:, None, None] * D[:, :, None] * D[:, None, :] - f[:, None, None] * H
    return Q / F0, K / F0


def _orientation_block(a, b, Y):
    """Orientation joints, one item per equation: ``g = (R_i a) . (R_j b)`` with the turns
    ``exp(delta)`` of both bodies (``a``, ``b``: world, at the poses). First order
    ``delta_i . (a x b) - delta_j . (a x b)``; second order ``_hess`` on each body's own turn
    and ``(delta_i x a) . (delta_j x b)`` between them."""
    from ._equilibrium import K0

    lam = Y[:, 12] * K0
    k = Y.shape[0]
    c = jnp.cross(a, b)
    o = jnp.zeros((k, 3))
    G = jnp.concatenate([o, c, o, -c], axis=1)  # (k, 12)
    ab = -skew(a) @ skew(b)  # d2 g / d delta_i d delta_j
    H = jnp.zeros((k, 12, 12))
    H = H.at[:, 3:6, 3:6].set(_hess(b, a)).at[:, 9:12, 9:12].set(_hess(a, b))
    H = H.at[:, 3:6, 9:12].set(ab).at[:, 9:12, 3:6].set(jnp.swapaxes(ab, 1, 2))
    return _joint_row_block(G, H, lam, jnp.sum(a * b, axis=-1))


def _inline_block(geo, b, Y):
    """Inline joints, one item per equation: ``g = (x_i - x_j) . (R_j b)``, which is
    ``(x_i - p_j) . (R_j b) - r_j . b`` (a turn of body j keeps ``r_j . b``): first order
    ``b . D`` but on ``delta_j``, ``b x (x_i - p_j)``; second order ``_hess`` of ``b`` with
    ``r_i`` and of ``x_i - p_j`` with ``b``, and the turn of ``b`` against the moves of
    ``x_i - p_j``."""
    from ._equilibrium import K0

    x_i, r_i, x_j, r_j, p_j = geo[:5]
    lam = Y[:, 12] * K0
    e = x_i - p_j
    D = _point_jacobian(r_i, r_j)
    G = jnp.einsum("kc,kcq->kq", b, D).at[:, 9:12].set(jnp.cross(b, e))
    bx = skew(b)
    H = jnp.zeros(Y.shape[:1] + (12, 12))
    H = H.at[:, 3:6, 3:6].set(_hess(b, r_i)).at[:, 9:12, 9:12].set(_hess(e, b))
    H = H.at[:, 0:3, 9:12].set(-bx).at[:, 9:12, 0:3].set(bx)
    H = H.at[:, 6:9, 9:12].set(bx).at[:, 9:12, 6:9].set(-bx)
    rb = -skew(r_i) @ bx
    H = H.at[:, 3:6, 9:12].set(rb).at[:, 9:12, 3:6].set(jnp.swapaxes(rb, 1, 2))
    return _joint_row_block(G, H, lam, jnp.sum((x_i - x_j) * b, axis=-1))


def _joint_row_block(G, H, lam, g):
    """Rows ``Q_i, Q_j, g`` and their 13 x 13 block over ``q_i, q_j, lam`` of joint
    equations of one row each, from the equations' gradients ``G`` (k, 12) and Hessians
    ``H`` (k, 12, 12) and the multipliers ``lam`` (N)."""
    from ._equilibrium import F0, K0

    B = jnp.zeros(G.shape[:1] + (13, 13))
    B = B.at[:, :12, :12].set(-lam[:, None, None] * H / F0)
    B = B.at[:, :12, 12].set(-G * (K0 / F0))
    B = B.at[:, 12, :12].set(G)
    Q = -G * lam[:, None]
    return jnp.concatenate([Q / F0, g[:, None]], axis=1), B


def _line_block(law, geo, Y):
    """Springs and stops: ``dV/dL = law(L)`` with ``L = |x_i - x_j|``."""
    from ._equilibrium import F0

    x_i, r_i, x_j, r_j = geo[:4]
    D = _point_jacobian(r_i, r_j)
    d = x_i - x_j
    L = jnp.linalg.norm(d, axis=-1)
    u = d / L[:, None]
    phi, dphi = jax.jvp(law, (L,), (jnp.ones_like(L),))
    gL = jnp.einsum("kc,kcq->kq", u, D)
    P = (jnp.eye(3) - u[:, :, None] * u[:, None, :]) / L[:, None, None]
    H = jnp.einsum("kcq,kcd,kdr->kqr", D, P, D) + _rotation_hessians(u, r_i, u, r_j, 12)
    B = -(dphi[:, None, None] * gL[:, :, None] * gL[:, None, :] + phi[:, None, None] * H)
    return -gL * phi[:, None] / F0, B / F0


def _log_hessian(phi, Jinv, m):
    """Hessian in ``w`` at 0 of ``m . log(exp(w) S)`` with ``phi = log(S)``, ``Jinv`` the
    inverse left Jacobian there. ``d log(exp(w) S) / dw = J_l^-1(psi(w)) J_l(w)``; its
    derivative at 0 along ``e_j`` is the derivative of ``J_l^-1`` along
    ``g_j = J_l^-1(phi) e_j`` (forward mode over that closed form) plus
    ``J_l^-1(phi) [e_j]x / 2``."""
    D = jax.vmap(lambda v: jax.jvp(left_jacobian_inverse, (phi,), (v,))[1])(Jinv.T)
    T = jnp.einsum("a,jai->ij", m, D) + 0.5 * skew(Jinv.T @ m)
    return 0.5 * (T + T.T)


def _bushing_block(model, es, geo, Y):
    """Bushings: deflections ``t = A (x_i - x_j)`` with ``A = B^T R_j^T`` and
    ``rho = B^T log(R_j^T R_i)`` (``B``: the bushing frame in body j's), forces ``f(d)``;
    ``Q = -D^T f``, and its Jacobian ``-D^T f' D`` less the forces times the deflections'
    Hessians. A turn ``delta_i``, ``delta_j`` of the bodies turns ``R_j^T R_i`` into
    ``exp(w) R_j^T R_i`` with ``w = R_j^T (delta_i - delta_j - delta_j x delta_i / 2)`` to
    second order (Baker-Campbell-Hausdorff); the first derivative of
    ``w -> log(exp(w) S)`` at 0 is the inverse left Jacobian at ``log(S)``, the second
    :func:`_log_hessian`."""
    from ._equilibrium import F0

    x_i, r_i, x_j, r_j, p_j, R_j, R_i = geo
    k = Y.shape[0]
    Bf = bushing_frame(
        jnp.stack([axis_of(model, e.axis) for e in es]),
        jnp.stack([axis_of(model, e.x_ref) for e in es]),
    )
    A = jnp.einsum("kai,kla->kil", Bf, R_j)  # B^T R_j^T
    dx = x_i - x_j
    t = jnp.einsum("kil,kl->ki", A, dx)
    S = jnp.einsum("kai,kaj->kij", R_j, R_i)  # R_j^T R_i
    phi0 = jax.vmap(log_so3)(S)
    # d log(exp(w) S) / dw at 0 is the inverse left Jacobian at log(S).
    Jg = jax.vmap(left_jacobian_inverse)(phi0)  # (k, 3, 3)
    rho = jnp.einsum("kai,ka->ki", Bf, phi0)
    d = jnp.concatenate([t, rho], axis=1)
    f, df = jax.jvp(lambda d: batch_force(Bushing, es, d), (d,), (jnp.ones_like(d),))
    o = jnp.zeros((k, 3, 3))
    Dt = jnp.einsum("kil,klq->kiq", A, _point_jacobian(r_i, x_i - p_j))
    RjT = jnp.swapaxes(R_j, 1, 2)
    W = jnp.concatenate([o, RjT, o, -RjT], axis=-1)  # dw/dq (k, 3, 12)
    Dr = jnp.einsum("kai,kab,kbq->kiq", Bf, Jg, W)
    D = jnp.concatenate([Dt, Dr], axis=1)  # (k, 6, 12)
    Q = -jnp.einsum("kaq,ka->kq", D, f)
    K = -jnp.einsum("kaq,ka,kar->kqr", D, df, D)
    # Translational forces times the Hessian of t.
    a = jnp.einsum("kil,ki->kl", A, f[:, :3])  # A^T f_t (world)
    ax = skew(a)
    # delta_i: H(a, r_i); delta_j: H(a, x_i - p_j) (the lever from body j's reference)
    H = _rotation_hessians(a, r_i, -a, x_i - p_j, 12)
    H = H.at[:, 0:3, 9:12].add(-ax).at[:, 9:12, 0:3].add(ax)
    H = H.at[:, 6:9, 9:12].add(ax).at[:, 9:12, 6:9].add(-ax)
    rx = skew(r_i)
    H = H.at[:, 3:6, 9:12].add(-rx @ ax).at[:, 9:12, 3:6].add(-ax @ rx)
    # Rotational forces (moments) times the Hessian of rho.
    m = jnp.einsum("kai,ki->ka", Bf, f[:, 3:])  # B f_r
    Hg = jax.vmap(_log_hessian)(phi0, Jg, m)
    W6 = jnp.concatenate([RjT, -RjT], axis=-1)  # (k, 3, 6) over (delta_i, delta_j)
    Hr = jnp.einsum("kai,kab,kbj->kij", W6, Hg, W6)
    u = jnp.einsum("kab,kb->ka", R_j, jnp.einsum("kba,kb->ka", Jg, m))  # R_j Jg^T m
    ux = 0.5 * skew(u)
    Hr = Hr.at[:, 3:6, 0:3].add(ux).at[:, 0:3, 3:6].add(-ux)
    for i in (0, 3):  # Hr's rows and columns over (delta_i, delta_j): H's 3:6 and 9:12
        for j in (0, 3):
            H = H.at[:, 3 + 2 * i : 6 + 2 * i, 3 + 2 * j : 6 + 2 * j].add(
                Hr[:, i : i + 3, j : j + 3]
            )
    return Q / F0, (K - H) / F0
