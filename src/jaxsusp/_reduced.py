"""Reduced coordinates: bodies hung on ball joints.

A body joined to another by a ball joint is placed by that joint: its rotation is an
unknown, its position follows from the point it shares with its parent. So a ball joint
costs three unknowns (the child's rotation) instead of nine (the child's translation and
the joint's three multipliers, with three equations). The five-link axle's four links per
corner hang on the wheel carrier this way: 52 unknowns instead of 100.

**The tree.** Built from the topology (static data) once per model structure:

- the wheel carriers and the rack are *roots* (free bodies: rotation and translation), so
  that the compliance matrix reads their coordinates directly;
- from them, every ball joint to a body not yet placed hangs that body on the one it joins
  (breadth first), then any body with a ball joint to the chassis hangs on the chassis;
- the bodies left are roots too, and hang what their ball joints reach.

Ball joints not used by the tree (a closed loop) stay joints with their multipliers, as do
all other joints.

**Unknowns** (the solver's ``y``): the rotation increment ``theta`` of every body (global
axes, ``R = exp(theta) R_ref``), body by body; the translation increment of each root; the
multipliers of the kept joints (``lambda / K0``); the two wheels' vertical forces and the
steering-wheel angle, as in the full layout (:mod:`jaxsusp._equilibrium`).

**Positions.** A hung body's position is a sum along its chain up to a root (or the
chassis): ``p_c = p_root + sum_a s_a R_a (X_a - Xref_a)`` over the chain's bodies ``a``
with signs ``s_a`` and ball points ``X_a`` (design coordinates, ``Xref_a`` the body's
reference point). For one link on a carrier: ``p_c = p_b + R_b (X - Xref_b) - R_c (X -
Xref_c)``. The terms are the *chain entries* ``(c, a, s, X)``.

**Residual.** The generalized forces in these coordinates are the full ones mapped by the
transpose of the map's Jacobian (virtual work): ``f_red = T^T Q(dq(y))``, joint equations
and driver rows as they are. Its zeros are exactly the full system's: the multipliers of
the eliminated ball joints are what the children's forces leave, recovered after the solve
(:func:`eliminated_multipliers`).

**Jacobian.** ``J_red = T^T J T + H``, with ``J`` the full Jacobian of the model without
the eliminated joints and ``H`` the forces times the second derivatives of the positions:
each chain entry gives ``s _hess(F_c, lever)`` on its body's rotation (the position is
linear in translations, and each term depends on one rotation only). Both in closed form
at zero increments, and block by block: each element's and joint's block over the full
increments of its bodies is mapped by its own rows of ``T`` to the reduced unknowns its
bodies move with (a bushing on a link: the link's rotation and the carrier's six), and
only those small blocks are assembled (:func:`jaxsusp._assembly.assembled_reduced`); the
full matrix is never formed.
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np

from ._assembly import _hess
from ._model import CHASSIS, Poses, Spherical
from ._rotation import exp_so3, skew

ROOT = -2


@dataclasses.dataclass(frozen=True)
class Tree:
    """Static layout of the reduced coordinates of one model structure."""

    nb: int
    parent: tuple  # per body: ROOT, CHASSIS or the parent body
    roots: tuple  # the root bodies, in the order of their translation unknowns
    kept: tuple  # indices into model.joints of the joints kept (with multipliers)
    eliminated: tuple  # (joint index, child body, sign +1 if the child is the joint's i)
    entries: tuple  # chain entries (c, a, s, key) of each hung body's position
    base: tuple  # per hung body c: ("root", body) or ("chassis", key); None for roots
    descendants: tuple  # per eliminated joint: the bodies of the child's subtree

    @property
    def n_roots(self) -> int:
        return len(self.roots)

    @property
    def nz(self) -> int:
        """Motion unknowns: rotations of every body, translations of the roots."""
        return 3 * self.nb + 3 * self.n_roots

    def rot(self, b: int) -> list:
        return list(range(3 * b, 3 * b + 3))

    def trans(self, b: int) -> list:
        k = self.roots.index(b)
        return list(range(3 * self.nb + 3 * k, 3 * self.nb + 3 * k + 3))

    def dof(self, b: int) -> list:
        """Indices of a root's (x, y, z, rx, ry, rz) among the unknowns."""
        return self.trans(b) + self.rot(b)


def _signature(model):
    def sig(j):
        return (
            type(j) is Spherical,
            getattr(j, "i", None),
            getattr(j, "j", None),
            getattr(j, "key", None),
        )

    joints = tuple(sig(j) for j in model.joints)
    carriers = tuple(w.carrier for w in model.wheels)
    return model.n_bodies, joints, carriers, model.rack


def tree_of(model) -> Tree:
    return _tree(_signature(model))


@functools.cache
def _tree(sig) -> Tree:
    nb, joints, carriers, rack = sig
    balls = [(k, i, j, key) for k, (is_ball, i, j, key) in enumerate(joints) if is_ball]
    parent: list = [None] * nb
    via: dict = {}  # child -> (joint index, sign, key)
    used: set = set()

    def expand(queue):
        queue = list(queue)
        while queue:
            b = queue.pop(0)
            for k, i, j, key in balls:
                if k in used or b not in (i, j):
                    continue
                other, sign = (j, -1) if i == b else (i, 1)
                if other == CHASSIS or other == b or parent[other] is not None:
                    continue
                parent[other] = b
                via[other] = (k, sign, key)
                used.add(k)
                queue.append(other)

    first = [b for b in dict.fromkeys(list(carriers) + [rack]) if 0 <= b < nb]
    for b in first:
        parent[b] = ROOT
    expand(first)
    for k, i, j, key in balls:
        if k in used or CHASSIS not in (i, j):
            continue
        other, sign = (j, -1) if i == CHASSIS else (i, 1)
        if other == CHASSIS or parent[other] is not None:
            continue
        parent[other] = CHASSIS
        via[other] = (k, sign, key)
        used.add(k)
        expand([other])
    for b in range(nb):
        if parent[b] is None:
            parent[b] = ROOT
            expand([b])

    roots = tuple(b for b in range(nb) if parent[b] == ROOT)

    # Chain entries and bases, parents before children.
    chain: dict = {}
    base: list = [None] * nb

    def build(c):
        if c in chain or parent[c] == ROOT:
            return chain.get(c, [])
        b = parent[c]
        _, _, key = via[c]
        if b == CHASSIS:
            chain[c] = [(c, c, -1, key)]
            base[c] = ("chassis", key)
        else:
            build(b)
            up = [(c, a, s, k) for (_, a, s, k) in chain.get(b, [])]
            chain[c] = up + [(c, b, 1, key), (c, c, -1, key)]
            base[c] = base[b] if parent[b] != ROOT else ("root", b)
        return chain[c]

    for c in range(nb):
        build(c)
    entries = tuple(e for c in range(nb) for e in chain.get(c, []))

    children: dict = {}
    for c in range(nb):
        if parent[c] not in (ROOT, CHASSIS):
            children.setdefault(parent[c], []).append(c)

    def subtree(c):
        out = [c]
        for d in children.get(c, []):
            out += subtree(d)
        return out

    eliminated = tuple((via[c][0], c, via[c][1]) for c in range(nb) if c in via)
    descendants = tuple(tuple(subtree(c)) for _, c, _ in eliminated)
    kept = tuple(k for k in range(len(joints)) if k not in used)
    return Tree(nb, tuple(parent), roots, kept, eliminated, entries, tuple(base), descendants)


def trimmed(model):
    """The model without the joints the tree eliminates (same bodies and elements)."""
    tree = tree_of(model)
    if len(tree.kept) == len(model.joints):
        return model
    return dataclasses.replace(model, joints=tuple(model.joints[k] for k in tree.kept))


def _entry_arrays(model, tree: Tree):
    c = np.asarray([e[0] for e in tree.entries], int)
    a = np.asarray([e[1] for e in tree.entries], int)
    s = np.asarray([e[2] for e in tree.entries], float)
    keys = [e[3] for e in tree.entries]
    return c, a, s, keys


def _levers(model, tree: Tree, R):
    """World levers ``R_a (X - Xref_a)`` of the chain entries (entries, 3)."""
    c, a, s, keys = _entry_arrays(model, tree)
    if not keys:
        return jnp.zeros((0, 3))
    X = jnp.stack([model.points[k] for k in keys])
    Xref = jnp.stack([model.points[model.body_ref[b]] for b in a])
    return jnp.einsum("kab,kb->ka", R[a], X - Xref)


def poses(model, ref: Poses, z) -> Poses:
    """Poses at the motion unknowns ``z`` (``tree.nz``) from ``ref``: rotations
    ``exp(theta) R_ref`` of every body, roots moved by their translations, hung bodies
    placed by their chains."""
    tree = tree_of(model)
    nb = tree.nb
    theta = z[: 3 * nb].reshape(nb, 3)
    R = jax.vmap(exp_so3)(theta) @ ref.R
    roots = np.asarray(tree.roots, int)
    p = ref.p.at[roots].add(z[3 * nb : tree.nz].reshape(-1, 3))
    if not tree.entries:
        return Poses(p=p, R=R)
    c, a, s, _ = _entry_arrays(model, tree)
    contrib = s[:, None] * _levers(model, tree, R)
    hung = np.asarray([b for b in range(nb) if tree.base[b] is not None], int)
    start = []
    for b in hung:
        kind, what = tree.base[b]
        start.append(p[what] if kind == "root" else model.points[what])
    sums = jnp.zeros((nb, 3), p.dtype).at[c].add(contrib)
    return Poses(p=p.at[hung].set(jnp.stack(start) + sums[hung]), R=R)


def increments(model, ref: Poses, z):
    """The full layout's body increments ``dq`` (6 per body: ``p - p_ref``, ``theta``) at
    the reduced motion unknowns ``z``."""
    nb = tree_of(model).nb
    P = poses(model, ref, z)
    return jnp.concatenate([P.p - ref.p, z[: 3 * nb].reshape(nb, 3)], axis=1).reshape(-1)


@functools.cache
def _pairs(tree: Tree):
    """The distinct (hung body, chain body) pairs of the chain entries, and each entry's
    pair: a pair's block of ``T`` sums its entries' levers."""
    pairs = list(dict.fromkeys((c, a) for c, a, _, _ in tree.entries))
    return tuple(pairs), np.asarray([pairs.index((c, a)) for c, a, _, _ in tree.entries], int)


@functools.cache
def _column_map(tree: Tree, n: int) -> tuple:
    """For each index ``a`` of the full layout (``6 nb`` body increments, then the ``n - 6
    nb`` multipliers and driver unknowns; ``n`` the padding), the reduced unknowns its
    increment moves with and where each coefficient is in :func:`tangent_values`: 1 (index
    1: rotations, root translations, the multipliers and drivers), or an entry of a pair's
    block ``-[lever]x`` (the rotation of a chain body moves a hung body)."""
    nb, nz = tree.nb, tree.nz
    nq = 6 * nb
    pairs, _ = _pairs(tree)
    out = []
    for a in range(n + 1):
        terms = []
        if a < nq:
            b, slot = divmod(a, 6)
            if slot >= 3:
                terms.append((3 * b + slot - 3, 1))
            elif tree.parent[b] == ROOT:
                terms.append((tree.trans(b)[slot], 1))
            else:
                kind, what = tree.base[b]
                if kind == "root":
                    terms.append((tree.trans(what)[slot], 1))
                for k, (c, ch) in enumerate(pairs):
                    if c == b:
                        terms += [(3 * ch + j, 2 + 9 * k + 3 * slot + j) for j in range(3)]
        elif a < n:
            terms.append((nz + a - nq, 1))
        out.append(tuple(terms))
    return tuple(out)


def tangent_values(model, P: Poses):
    """The coefficients of ``T = d dq / d z`` at zero increments about the poses ``P``:
    ``[0, 1, blocks]``, a pair ``(c, a)``'s block ``-[sum s lever]x`` (the rotation
    ``theta_a`` moves ``p_c`` by ``s theta_a x lever`` for each of its chain entries)."""
    tree = tree_of(model)
    head = jnp.asarray([0.0, 1.0], P.p.dtype)
    if not tree.entries:
        return head
    pairs, pair_of = _pairs(tree)
    _, _, s, _ = _entry_arrays(model, tree)
    lev = (
        jnp.zeros((len(pairs), 3), P.p.dtype)
        .at[pair_of]
        .add(s[:, None] * _levers(model, tree, P.R))
    )
    return jnp.concatenate([head, (-skew(lev)).reshape(-1)])


def reduced_columns(model, n: int, cols: np.ndarray):
    """For items with full-layout unknowns ``cols`` (items, c): their reduced unknowns
    ``rcols`` (items, w; padded with the reduced padding index) and the index
    ``idx`` (items, c, w) of each coefficient of ``T`` in :func:`tangent_values`, so that
    ``T_item = values[idx]`` maps an item's full block to its reduced one."""
    tree = tree_of(model)
    cmap = _column_map(tree, n)
    pad = tree.nz + n - 6 * tree.nb
    reach = [sorted({w for a in row for w, _ in cmap[a]}) for row in cols]
    width = max(1, max(len(r) for r in reach))
    rcols = np.full((len(cols), width), pad, int)
    idx = np.zeros(cols.shape + (width,), int)
    for k, (row, r) in enumerate(zip(cols, reach, strict=True)):
        rcols[k, : len(r)] = r
        where = {w: m for m, w in enumerate(r)}
        for a_pos, a in enumerate(row):
            for w, v in cmap[a]:
                idx[k, a_pos, where[w]] = v
    return rcols, idx


def hessian_blocks(model, P: Poses, Q):
    """``sum_c Q_c . d2 p_c / dz2`` at zero increments about ``P`` for the full generalized
    forces ``Q`` (6 nb), as blocks: each chain entry ``(c, a, s)`` gives
    ``s _hess(F_c, lever)`` (3 x 3) on the rotation of ``a``. Returns (rows, cols, values)
    of the entries, ``None`` without hung bodies."""
    tree = tree_of(model)
    if not tree.entries:
        return None
    c, a, s, _ = _entry_arrays(model, tree)
    F = Q.reshape(-1, 6)[c, :3]
    blocks = s[:, None, None] * _hess(F, _levers(model, tree, P.R))
    rows = (3 * a)[:, None, None] + np.arange(3)[None, :, None]
    cols = (3 * a)[:, None, None] + np.arange(3)[None, None, :]
    rows, cols = np.broadcast_arrays(rows, cols)
    return rows.ravel(), cols.ravel(), blocks.reshape(-1)


def eliminated_multipliers(model, Q):
    """Multipliers (N) of the eliminated ball joints from the full generalized forces ``Q``
    (6 nb, N) of the trimmed model at a solution: the joint carries what its child's subtree
    is loaded with, ``lambda = s sum F`` (``s`` +1 where the child is the joint's ``i``:
    the reaction on ``i`` is ``-lambda``)."""
    tree = tree_of(model)
    F = Q.reshape(-1, 6)[:, :3]
    if not tree.eliminated:
        return jnp.zeros((0, 3), Q.dtype)
    M = np.zeros((len(tree.eliminated), tree.nb))
    for n, bodies in enumerate(tree.descendants):
        M[n, list(bodies)] = 1.0
    s = np.asarray([e[2] for e in tree.eliminated], float)
    return s[:, None] * (jnp.asarray(M, Q.dtype) @ F)
