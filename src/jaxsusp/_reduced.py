"""Reduced coordinates: bodies hung on ball joints, hinges and sliders.

A body joined to another by a ball joint is placed by that joint: its rotation is an
unknown, its position follows from the point it shares with its parent. So a ball joint
costs three unknowns (the child's rotation) instead of nine (the child's translation and
the joint's three multipliers, with three equations). A body that can only turn about an
axis fixed to the chassis, or only slide along one, or only slide along an axis of the
body it rides on, has one unknown. The five-link axle's four links per corner hang on the
wheel carrier, and its rack slides in its housing: 42 unknowns instead of 100 (double
wishbone 34 instead of 88, MacPherson 30 instead of 92).

**The tree.** Built from the topology (static data) once per model structure:

- the wheel carriers and the rack are *roots* (translation unknowns of their own), so that
  the compliance matrix reads their coordinates directly;
- from them, every ball joint to a body not yet placed hangs that body on the one it joins
  (breadth first), then any body with a ball joint to the chassis hangs on the chassis;
- the bodies left are roots too, and hang what their ball joints reach.

Ball joints not used by the tree (a closed loop) stay joints with their multipliers, as do
all other joints but these two:

- a **hinge**: a body hung on the chassis by a ball joint with a revolute joint to the
  chassis as well (an anti-roll bar half). It turns about the revolute axis ``a`` (fixed
  to the chassis, so the same in every pose it reaches): ``R = exp(a phi)`` from design,
  one unknown ``phi``, and the revolute joint's two equations hold identically;
- a **slider**: a root other than a wheel carrier with an inline joint and a fixed
  orientation joint to the chassis (a rack in its housing). It does not turn and sits at
  ``X + a s``, its reference point moved along the inline joint's axis: one unknown ``s``,
  and the five equations of the two joints hold identically;
- a **prismatic** body: a root other than a carrier or the rack, that nothing hangs on,
  with an inline and a fixed orientation joint to a free root ``o`` (a MacPherson strut's
  rod in the wheel carrier's tube). It turns with ``o`` (``theta = theta_o``) and sits at
  ``p = p_o + R_o (X - X_o + a s)``, ``X - X_o`` the design offset of the two reference
  points and ``a`` the inline axis (fixed to ``o``): one unknown ``s``. Its position's second
  derivatives: ``_hess(F, p - p_o)`` on ``theta_o`` as for a chain entry, and ``a_w x F``
  (``a_w = R_o a``) between ``theta_o`` and ``s``.

The solver's unknown is the increment of ``phi`` or ``s`` from the reference poses, but
the pose is written from the model's data (design points and axes, the angle or travel at
the reference read from those poses): a solve along a sweep holds its reference poses for
the derivative, and the bodies must then follow a change of the model as their joints do
(:func:`rotations`). Their joints carry no multipliers in the solve;
:func:`constraint_multipliers` recovers them after it, as :func:`eliminated_multipliers`
does the ball joints'.

**Unknowns** (the solver's ``y``): the rotation increments ``theta`` (global axes, ``R =
exp(theta) R_ref``) of the free bodies, three each, body by body (what the solver's local
coordinates act on, :mod:`jaxsusp._solver`); the hinges' angles; the translation increments
of the roots (three, or a slider's one); the multipliers of the kept joints (``lambda /
K0``); the two wheels' vertical forces and the steering-wheel angle, as in the full layout
(:mod:`jaxsusp._equilibrium`). A hinge's angle and a slider's travel are additive: the
local coordinate at any pose is the increment of the unknown itself.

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
linear in translations, and each term depends on one rotation only; a hinge's rotation is
linear in its angle, so its entry is ``a^T H a``, and a slider's is none). Both in closed form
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

from . import _indexing as ix
from ._assembly import _hess
from ._linalg import small_solve
from ._model import CHASSIS, Inline, Orientation, Poses, Spherical, axis_of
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
    # One-unknown bodies (module doc): per body "free", "hinge", "slider" or "prismatic"; their
    # (body, joints) in `axial`, the joint whose axis they move along first.
    mode: tuple = ()
    axial: tuple = ()  # ((body, (joint indices...)), ...): hinges, sliders, prismatic bodies
    rot_cols: tuple = ()  # per body: the unknowns of its rotation (3, 1 or none)
    trans_cols: tuple = ()  # per body: the unknowns of its translation (roots: 3 or 1;
    # a prismatic body: its slide)
    follows: tuple = ()  # per body: the body a prismatic body slides on, else None

    @property
    def free(self) -> tuple:
        """The bodies with three rotation unknowns (the first ``3 n_free`` unknowns)."""
        return tuple(b for b in range(self.nb) if self.mode[b] == "free")

    @property
    def n_free(self) -> int:
        return len(self.free)

    @property
    def constrained(self) -> tuple:
        """The joints the one-unknown bodies make identically true (no multipliers)."""
        return tuple(k for _, ks in self.axial for k in ks)

    @property
    def nz(self) -> int:
        """Motion unknowns: rotations of the bodies, translations of the roots."""
        return sum(len(c) for c in self.rot_cols) + sum(len(c) for c in self.trans_cols)

    def rot(self, b: int) -> list:
        return list(self.rot_cols[b])

    def trans(self, b: int) -> list:
        return list(self.trans_cols[b])

    def axis_index(self, b: int) -> int:
        """Index of a one-unknown body among :attr:`axial` (its axis in :func:`axes`)."""
        return [a for a, _ in self.axial].index(b)


def _signature(model):
    def sig(j):
        if type(j) is Spherical:
            tag = "ball"
        elif type(j) is Inline:
            tag = "inline"
        elif type(j) is Orientation and j.kind in ("fixed", "revolute"):
            tag = j.kind
        else:
            tag = "other"
        return (tag, getattr(j, "i", None), getattr(j, "j", None), getattr(j, "key", None))

    joints = tuple(sig(j) for j in model.joints)
    carriers = tuple(w.carrier for w in model.wheels)
    return model.n_bodies, joints, carriers, model.rack


def tree_of(model) -> Tree:
    return _tree(_signature(model))


@functools.cache
def _tree(sig) -> Tree:
    nb, joints, carriers, rack = sig
    balls = [(k, i, j, key) for k, (tag, i, j, key) in enumerate(joints) if tag == "ball"]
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

    # One-unknown bodies: a hinge turns about a revolute joint's axis to the chassis, on a
    # ball joint to the chassis; a slider (a root, not a wheel carrier) moves along an
    # inline joint's axis to the chassis with a fixed orientation joint to it.
    def between(tag, b, o):
        """The joints of kind `tag` not used yet that join bodies `b` and `o`."""
        return [
            k
            for k, (t, i, j, _) in enumerate(joints)
            if t == tag and k not in used and {i, j} == {b, o}
        ]

    def to_chassis(tag, b):
        return between(tag, b, CHASSIS)

    mode = ["free"] * nb
    hinges, sliders = [], []
    for b in range(nb):
        if parent[b] == CHASSIS and to_chassis("revolute", b):
            k = to_chassis("revolute", b)[0]
            hinges.append((b, (k,)))
            used.add(k)
            mode[b] = "hinge"
        elif (
            parent[b] == ROOT
            and b not in carriers
            and to_chassis("inline", b)
            and to_chassis("fixed", b)
        ):
            ks = (to_chassis("inline", b)[0], to_chassis("fixed", b)[0])
            sliders.append((b, ks))
            used.update(ks)
            mode[b] = "slider"

    # A prismatic body: a root (not a carrier or the rack) that slides along an inline
    # joint's axis on a free root, with a fixed orientation joint to it too (a MacPherson
    # strut's rod in the tube of the wheel carrier), and that nothing hangs on.
    leaned_on = {parent[c] for c in range(nb)} | {e[1] for e in entries}
    leaned_on |= {bs[1] for bs in base if bs is not None and bs[0] == "root"}
    follows: list = [None] * nb
    prismatic = []
    for b in range(nb):
        if mode[b] != "free" or parent[b] != ROOT or b in carriers or b == rack:
            continue
        if b in leaned_on:
            continue
        for o in range(nb):
            if o == b or mode[o] != "free" or parent[o] != ROOT or follows[o] is not None:
                continue
            if between("inline", b, o) and between("fixed", b, o):
                ks = (between("inline", b, o)[0], between("fixed", b, o)[0])
                prismatic.append((b, ks))
                used.update(ks)
                mode[b] = "prismatic"
                follows[b] = o
                break
    for b, _ in prismatic:
        parent[b] = follows[b]
    roots = tuple(b for b in range(nb) if parent[b] == ROOT)

    rot_cols: list = [()] * nb
    n = 0
    for b in range(nb):
        if mode[b] == "free":
            rot_cols[b] = (n, n + 1, n + 2)
            n += 3
    for b, _ in hinges:
        rot_cols[b] = (n,)
        n += 1
    trans_cols: list = [()] * nb
    for b in roots:
        w = 1 if mode[b] == "slider" else 3
        trans_cols[b] = tuple(range(n, n + w))
        n += w
    for b, _ in prismatic:
        trans_cols[b] = (n,)
        n += 1

    kept = tuple(k for k in range(len(joints)) if k not in used)
    return Tree(
        nb,
        tuple(parent),
        roots,
        kept,
        eliminated,
        entries,
        tuple(base),
        descendants,
        tuple(mode),
        tuple(hinges + sliders + prismatic),
        tuple(rot_cols),
        tuple(trans_cols),
        tuple(follows),
    )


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
    return jnp.einsum("kab,kb->ka", ix.rows(R, a), X - Xref)


def axes(model, tree: Tree):
    """Design axes (len(axial), 3) of the one-unknown bodies: the axis of the revolute or
    inline joint each turns or slides along. A hinge's and a slider's are fixed to the
    chassis (world axes at every pose); a prismatic body's is fixed to the body it slides
    on (world axis ``R_o a``)."""
    if not tree.axial:
        return jnp.zeros((0, 3))
    return jnp.stack([axis_of(model, model.joints[ks[0]].axis) for _, ks in tree.axial])


def _angle_about(R, a):
    """The angle of a rotation ``R = exp(a phi)`` about the unit axis ``a``."""
    w = jnp.stack([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2.0
    return jnp.arctan2(jnp.dot(a, w), (jnp.trace(R) - 1.0) / 2.0)


def _hinges(tree: Tree) -> list:
    return [b for b, _ in tree.axial if tree.mode[b] == "hinge"]


def rotations(model, tree: Tree, z, ref: Poses, ax=None):
    """The bodies' rotation increments ``theta`` (nb, 3) at the motion unknowns ``z`` such
    that ``R = exp(theta) R0`` with ``R0`` the rotations of :func:`anchored` ``ref``: three
    unknowns of a free body from its reference; of a hinge, ``a (phi_ref + phi)`` from the
    design orientation (the identity), ``phi_ref`` its angle at the reference; a prismatic
    body turns with the body it slides on; a slider does not turn.

    A hinge's rotation is written from the design orientation with the axis of the model
    (and its angle at the reference read about that axis), so that a change of the model
    moves it as it moves the joint: about the new axis. From its reference rotation,
    ``exp(a phi) R_ref``, it would turn about the new axis from an orientation that the new
    model's revolute joint no longer allows, and the derivative of the equilibrium with
    respect to the model, taken with the reference held, would be wrong."""
    nb = tree.nb
    parts = [z[: 3 * tree.n_free].reshape(-1, 3)]
    hinges = _hinges(tree)
    if hinges:
        ax = axes(model, tree) if ax is None else ax
        a = ax[: len(hinges)]
        phi = ix.rows(z, [tree.rot_cols[b][0] for b in hinges])
        phi0 = jax.vmap(_angle_about)(ix.rows(ref.R, hinges), a)
        parts.append(a * (phi0 + phi)[:, None])
    parts.append(jnp.zeros((1, 3), z.dtype))
    stacked = jnp.concatenate(parts)
    pos = {b: k for k, b in enumerate(tree.free)}
    pos.update({b: tree.n_free + k for k, b in enumerate(hinges)})
    pos.update({b: pos[o] for b, o in enumerate(tree.follows) if o is not None})
    zero = tree.n_free + len(hinges)
    return ix.rows(stacked, [pos.get(b, zero) for b in range(nb)])


def anchored(model, ref: Poses) -> Poses:
    """``ref`` with the hinges' rotations at design (the identity): what the increments of
    :func:`increments` are composed with (``R = exp(theta) R0``, :func:`rotations`)."""
    tree = tree_of(model)
    hinges = _hinges(tree)
    if not hinges:
        return ref
    eye = jnp.broadcast_to(jnp.eye(3, dtype=ref.R.dtype), (len(hinges), 3, 3))
    return Poses(p=ref.p, R=ix.set_rows(ref.R, hinges, eye))


def _translations(model, tree: Tree, z, ref: Poses, ax=None):
    """The roots' positions (roots, 3) at ``z``: the reference moved by three unknowns, or a
    slider's reference point (design) moved by ``a (s_ref + s)`` along its axis, ``s_ref``
    its travel at the reference (written from the model's data, as :func:`rotations` writes
    a hinge's rotation)."""
    out = []
    for b in tree.roots:
        cols = np.asarray(tree.trans_cols[b], int)
        if tree.mode[b] == "slider":
            ax = axes(model, tree) if ax is None else ax
            a = ax[tree.axis_index(b)]
            X = model.points[model.body_ref[b]]
            out.append(X + a * (jnp.dot(a, ref.p[b] - X) + z[cols[0]]))
        else:
            out.append(ref.p[b] + ix.rows(z, cols))
    return jnp.stack(out)


def poses(model, ref: Poses, z) -> Poses:
    """Poses at the motion unknowns ``z`` (``tree.nz``) from ``ref``: rotations
    ``exp(theta) R0`` (:func:`rotations`), roots moved by their translations, hung bodies
    placed by their chains, prismatic bodies on the bodies they slide on."""
    tree = tree_of(model)
    nb = tree.nb
    ax = axes(model, tree)
    theta = rotations(model, tree, z, ref, ax)
    R = jax.vmap(exp_so3)(theta) @ anchored(model, ref).R
    roots = np.asarray(tree.roots, int)
    p = ix.set_rows(ref.p, roots, _translations(model, tree, z, ref, ax))
    if tree.entries:
        c, a, s, _ = _entry_arrays(model, tree)
        contrib = s[:, None] * _levers(model, tree, R)
        hung = np.asarray([b for b in range(nb) if tree.base[b] is not None], int)
        start = []
        for b in hung:
            kind, what = tree.base[b]
            start.append(p[what] if kind == "root" else model.points[what])
        sums = ix.add_at((nb, 3), (c,), contrib)
        p = ix.set_rows(p, hung, jnp.stack(start) + ix.rows(sums, hung))
    for b, o in enumerate(tree.follows):
        if o is not None:
            # p_b = p_o + R_o (X_b - X_o + a (s_ref + s)): the design offset of the two
            # reference points and the slide along the axis fixed to o (its design
            # direction), s_ref the slide at the reference (from the model's data, as for
            # a slider).
            a = ax[tree.axis_index(b)]
            d = model.points[model.body_ref[b]] - model.points[model.body_ref[o]]
            s_ref = jnp.dot(a, ref.R[o].T @ (ref.p[b] - ref.p[o]) - d)
            slide = a * (s_ref + z[tree.trans_cols[b][0]])
            p = p.at[b].set(p[o] + R[o] @ (d + slide))
    return Poses(p=p, R=R)


def increments(model, ref: Poses, z):
    """The full layout's body increments ``dq`` (6 per body: ``p - p_ref``, ``theta``) at
    the reduced motion unknowns ``z``, to be composed with :func:`anchored` ``ref`` (the
    poses are ``compose(anchored(model, ref), dq)``)."""
    tree = tree_of(model)
    P = poses(model, ref, z)
    theta = rotations(model, tree, z, ref)
    return jnp.concatenate([P.p - ref.p, theta], axis=1).reshape(-1)


@functools.cache
def _pairs(tree: Tree):
    """The distinct (hung body, chain body) pairs of the chain entries, and each entry's
    pair: a pair's block of ``T`` sums its entries' levers."""
    pairs = list(dict.fromkeys((c, a) for c, a, _, _ in tree.entries))
    return tuple(pairs), np.asarray([pairs.index((c, a)) for c, a, _, _ in tree.entries], int)


@functools.cache
def _hinge_pairs(tree: Tree) -> tuple:
    """The pairs (:func:`_pairs`) whose chain body is a hinge: their block times its axis."""
    pairs, _ = _pairs(tree)
    return tuple(k for k, (_, a) in enumerate(pairs) if tree.mode[a] == "hinge")


def _prismatic(tree: Tree) -> tuple:
    """The prismatic bodies and the bodies they slide on."""
    return tuple((b, o) for b, o in enumerate(tree.follows) if o is not None)


def _value_offsets(tree: Tree) -> tuple:
    """Where :func:`tangent_values` keeps the axes, the hinge pairs' columns and the
    prismatic bodies' lever blocks and world axes."""
    pairs, _ = _pairs(tree)
    ax0 = 2 + 9 * len(pairs)
    hp0 = ax0 + 3 * len(tree.axial)
    return ax0, hp0, hp0 + 3 * len(_hinge_pairs(tree))


@functools.cache
def _column_map(tree: Tree, n: int) -> tuple:
    """For each index ``a`` of the full layout (``6 nb`` body increments, then the ``n - 6
    nb`` multipliers and driver unknowns; ``n`` the padding), the reduced unknowns its
    increment moves with and where each coefficient is in :func:`tangent_values`: 1 (index
    1: rotations, root translations, the multipliers and drivers), a component of a hinge's
    or slider's axis, or an entry of a pair's block ``-[lever]x`` (the rotation of a chain
    body moves a hung body; for a hinge, that block times its axis)."""
    nb, nz = tree.nb, tree.nz
    nq = 6 * nb
    pairs, _ = _pairs(tree)
    ax0, hp0, pr0 = _value_offsets(tree)
    hp = {k: m for m, k in enumerate(_hinge_pairs(tree))}
    pr = {b: m for m, (b, _) in enumerate(_prismatic(tree))}

    def translation(b, slot):
        if tree.mode[b] == "slider":
            return [(tree.trans_cols[b][0], ax0 + 3 * tree.axis_index(b) + slot)]
        return [(tree.trans_cols[b][slot], 1)]

    out = []
    for a in range(n + 1):
        terms = []
        if a < nq:
            b, slot = divmod(a, 6)
            if tree.mode[b] == "prismatic":
                # It turns with the body it slides on; its position moves with that body's
                # translation and rotation (block -[p_b - p_o]x) and by its slide (axis).
                o = tree.follows[b]
                if slot >= 3:
                    terms.append((tree.rot_cols[o][slot - 3], 1))
                else:
                    k0 = pr0 + 12 * pr[b]
                    terms += translation(o, slot)
                    terms += [(tree.rot_cols[o][j], k0 + 3 * slot + j) for j in range(3)]
                    terms.append((tree.trans_cols[b][0], k0 + 9 + slot))
            elif slot >= 3:
                if tree.mode[b] == "free":
                    terms.append((tree.rot_cols[b][slot - 3], 1))
                elif tree.mode[b] == "hinge":
                    k = ax0 + 3 * tree.axis_index(b) + slot - 3
                    terms.append((tree.rot_cols[b][0], k))
            elif tree.parent[b] == ROOT:
                terms += translation(b, slot)
            else:
                kind, what = tree.base[b]
                if kind == "root":
                    terms += translation(what, slot)
                for k, (c, ch) in enumerate(pairs):
                    if c != b:
                        continue
                    if tree.mode[ch] == "free":
                        cols = tree.rot_cols[ch]
                        terms += [(cols[j], 2 + 9 * k + 3 * slot + j) for j in range(3)]
                    elif tree.mode[ch] == "hinge":
                        terms.append((tree.rot_cols[ch][0], hp0 + 3 * hp[k] + slot))
        elif a < n:
            terms.append((nz + a - nq, 1))
        out.append(tuple(terms))
    return tuple(out)


def tangent_values(model, P: Poses):
    """The coefficients of ``T = d dq / d z`` at zero increments about the poses ``P``:
    ``[0, 1, blocks, axes, hinge columns]``: a pair ``(c, a)``'s block ``-[sum s lever]x``
    (the rotation ``theta_a`` moves ``p_c`` by ``s theta_a x lever`` for each of its chain
    entries), the hinges' and sliders' axes, and for a pair whose chain body is a hinge its
    block times the hinge's axis."""
    tree = tree_of(model)
    parts = [jnp.asarray([0.0, 1.0], P.p.dtype)]
    blocks = None
    if tree.entries:
        pairs, pair_of = _pairs(tree)
        _, _, s, _ = _entry_arrays(model, tree)
        lev = ix.add_at((len(pairs), 3), (pair_of,), s[:, None] * _levers(model, tree, P.R))
        blocks = -skew(lev)
        parts.append(blocks.reshape(-1))
    if tree.axial:
        ax = axes(model, tree)
        parts.append(ax.reshape(-1))
        hp = _hinge_pairs(tree)
        if hp:
            assert blocks is not None  # hinge pairs are chain entries
            pairs, _ = _pairs(tree)
            idx = np.asarray(hp, int)
            a_of = np.asarray([tree.axis_index(pairs[k][1]) for k in hp], int)
            parts.append(
                jnp.einsum("kij,kj->ki", ix.rows(blocks, idx), ix.rows(ax, a_of)).reshape(-1)
            )
        for b, o in _prismatic(tree):
            parts.append((-skew(P.p[b] - P.p[o])).reshape(-1))
            parts.append(P.R[o] @ ax[tree.axis_index(b)])
    return jnp.concatenate(parts)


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
    ``s _hess(F_c, lever)`` (3 x 3) on the rotation of ``a`` (of a hinge, ``a^T H a`` on its
    angle; a slider does not turn). Returns (rows, cols, values) of the entries, ``None``
    without hung bodies."""
    tree = tree_of(model)
    rows, cols, vals = [], [], []
    prism = _prismatic(tree)
    if prism:
        # p_b = p_o + exp(theta_o) (lever + a s): _hess(F_b, p_b - p_o) on theta_o, and
        # F_b . (e_j x a) = (a x F_b)_j between theta_o and the slide s.
        ax = axes(model, tree)
        Fq = Q.reshape(-1, 6)[:, :3]
        for b, o in prism:
            rc = np.asarray(tree.rot_cols[o], int)
            sc = tree.trans_cols[b][0]
            r, cc = np.broadcast_arrays(rc[:, None], rc[None, :])
            rows += [r.ravel(), rc, np.full(3, sc)]
            cols += [cc.ravel(), np.full(3, sc), rc]
            cross = jnp.cross(P.R[o] @ ax[tree.axis_index(b)], Fq[b])
            vals += [_hess(Fq[b][None], (P.p[b] - P.p[o])[None])[0].reshape(-1), cross, cross]
    if not tree.entries:
        if not rows:
            return None
        return np.concatenate(rows), np.concatenate(cols), jnp.concatenate(vals)
    c, a, s, _ = _entry_arrays(model, tree)
    F = Q.reshape(-1, 6)[c, :3]
    blocks = s[:, None, None] * _hess(F, _levers(model, tree, P.R))
    free = np.asarray([k for k, b in enumerate(a) if tree.mode[b] == "free"], int)
    if free.size:
        rc = np.asarray([tree.rot_cols[b] for b in a[free]], int)
        r, cc = np.broadcast_arrays(rc[:, :, None], rc[:, None, :])
        rows.append(r.ravel())
        cols.append(cc.ravel())
        vals.append(blocks[free].reshape(-1))
    hinge = np.asarray([k for k, b in enumerate(a) if tree.mode[b] == "hinge"], int)
    if hinge.size:
        ax = axes(model, tree)[np.asarray([tree.axis_index(int(b)) for b in a[hinge]], int)]
        rc = np.asarray([tree.rot_cols[b][0] for b in a[hinge]], int)
        rows.append(rc)
        cols.append(rc)
        vals.append(jnp.einsum("ki,kij,kj->k", ax, blocks[hinge], ax))
    if not rows:
        return None
    return np.concatenate(rows), np.concatenate(cols), jnp.concatenate(vals)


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


def constraint_multipliers(model, P: Poses, Q, lam_balls):
    """Multipliers (N) of the joints the one-unknown bodies make identically true
    (:attr:`Tree.constrained`, in that order, each joint's equations in its own order),
    from the trimmed model's generalized forces ``Q`` (6 nb, N) at a solution at the poses
    ``P`` and the eliminated ball joints' multipliers ``lam_balls`` (eliminated, 3).

    Each such body is held by its own joints alone: the forces on it (``Q`` with the
    reactions of the eliminated ball joints on it) are what those joints carry,
    ``G^T lambda = Q_b - G_ball^T lambda_ball`` over its six coordinates, ``G`` the joints'
    equations differentiated by its increments. A hinge's revolute joint takes its moment
    about the hinge's axis-normal directions (the ball joint its force); a slider's or a
    prismatic body's joints take all but the force along its axis."""
    from ._equilibrium import compose

    tree = tree_of(model)
    nb = tree.nb
    out = []
    for b, ks in tree.axial:
        balls = [(n, e[0]) for n, e in enumerate(tree.eliminated) if b in _ends(model, e[0])]

        def g(x, b=b, ks=ks, balls=balls):
            dq = jnp.zeros((nb, 6), x.dtype).at[b].set(x)
            moved = compose(P, dq.reshape(-1))
            gb = [model.joints[k].residual(model, moved) for _, k in balls]
            gc = [model.joints[k].residual(model, moved) for k in ks]
            return (jnp.concatenate(gb) if gb else jnp.zeros((0,), x.dtype)), jnp.concatenate(gc)

        Gb, Gc = jax.jacfwd(g)(jnp.zeros(6, Q.dtype))
        rhs = Q.reshape(nb, 6)[b]
        if balls:
            lb = jnp.concatenate([lam_balls[n] for n, _ in balls])
            rhs = rhs - Gb.T @ lb
        # Least squares (the body's free direction carries no force at a solution).
        out.append(small_solve(Gc @ Gc.T, Gc @ rhs))
    if not out:
        return jnp.zeros((0,), Q.dtype)
    return jnp.concatenate(out)


def _ends(model, k: int) -> tuple:
    j = model.joints[k]
    return (j.i, j.j)
