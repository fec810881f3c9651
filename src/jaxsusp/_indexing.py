"""Row selection and row updates at static (NumPy) indices, without scatters over index arrays.

``x[idx]``, ``x.at[idx].set(v)`` and ``x.at[idx].add(v)`` with an index array are a gather
and scatters; the derivative of a gather is a scatter-add. XLA:CPU compiles every scatter
into a loop of its own (a ``while`` with its own body and condition), so that the five-link
sweep's program held about 75 such loops, mostly from the derivatives of point and pose
selections inside the Newton step. Here the indices are static, so every operation is a
gather (which XLA fuses into the kernels around it), and the derivative of a selection is a
product with a constant 0/1 selection matrix (a dot; its transpose another dot). Where that
matrix would be a large constant (above ``_DOT_ENTRIES`` entries: the assembled Jacobian's
and force vector's updates) the derivative is that of the indexing replaced (a selection's
a gather, an update's the scatter, whose transpose is a gather): such scatters appear only
in derivatives, never in a sweep without one.

The values are those of the indexing they replace, bitwise: a selection is the same gather,
an update a gather from the rows and the updates side by side, and an accumulation adds the
updates of a row in the order of `idx`, as a scatter-add does. The derivatives are exact
too (products with ones and zeros), with the sums of a repeated index in another order.
Floating-point arrays only (the leading axis is the one indexed)."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np


def _as_index(idx, n: int) -> tuple:
    """`idx` flattened, a negative index counted from the end (as NumPy counts it)."""
    flat = np.asarray(idx, dtype=np.int64).reshape(-1)
    if flat.size and (flat.min() < -n or flat.max() >= n):
        raise IndexError(f"index out of range for {n} rows: {flat.tolist()}")
    return tuple(int(i) for i in flat % n) if n else tuple(int(i) for i in flat)


@functools.lru_cache(maxsize=4096)
def _selection(idx: tuple, n: int) -> np.ndarray:
    S = np.zeros((len(idx), n))
    S[np.arange(len(idx)), np.asarray(idx, dtype=np.int64)] = 1.0
    return S


def _gather(x, idx: tuple):
    return x[np.asarray(idx, dtype=np.int64)]


@functools.partial(jax.custom_jvp, nondiff_argnums=(1,))
def _take(x, idx: tuple):
    return _gather(x, idx)


# Above this many entries (128 kB) the selection matrix would make the program large (it is a
# constant of the program): the derivative is then the gather itself (its transpose a
# scatter-add, one loop).
_DOT_ENTRIES = 1 << 14


@_take.defjvp
def _take_jvp(idx, primals, tangents):
    (x,), (dx,) = primals, tangents
    if len(idx) * x.shape[0] > _DOT_ENTRIES:
        return _take(x, idx), _gather(dx, idx)
    S = jnp.asarray(_selection(idx, x.shape[0]), dx.dtype)
    return _take(x, idx), jnp.tensordot(S, dx, axes=1)


def rows(x, idx, axis: int = 0):
    """``x[idx]`` for a static index array `idx` (any shape), along the leading axis of `x`
    or along `axis` (``np.take(x, idx, axis)``)."""
    if axis:
        return jnp.moveaxis(
            rows(jnp.moveaxis(x, axis, 0), idx),
            tuple(range(np.ndim(idx))),
            tuple(range(axis, axis + np.ndim(idx))),
        )
    shape = np.shape(idx)
    if not jnp.issubdtype(x.dtype, jnp.inexact):  # no derivative: the plain gather
        return x[np.asarray(idx, dtype=np.int64)]
    out = _take(x, _as_index(idx, x.shape[0]))
    return out.reshape(shape + x.shape[1:])


def _set_impl(x, idx: tuple, v, take):
    n = x.shape[0]
    src = list(range(n))
    for k, i in enumerate(idx):
        src[i] = n + k
    return take(jnp.concatenate([x, v]), tuple(src))


def _levels(n: int, idx: tuple):
    """The rows `idx` touches, and per level the update each of them adds (``len(idx)``: a
    zero row), so that level by level every row gets its updates in the order of `idx`."""
    hits: list[list[int]] = [[] for _ in range(n)]
    for k, i in enumerate(idx):
        hits[i].append(k)
    touched = tuple(i for i in range(n) if hits[i])
    depth = max((len(hits[i]) for i in touched), default=0)
    m = len(idx)
    pick = tuple(hits[i][k] if k < len(hits[i]) else m for k in range(depth) for i in touched)
    return touched, depth, pick


def _add_impl(x, idx: tuple, v, take):
    touched, depth, pick = _levels(x.shape[0], idx)
    if not touched:
        return x
    vz = jnp.concatenate([v, jnp.zeros((1,) + x.shape[1:], x.dtype)])  # the zero row
    parts = take(vz, pick).reshape((depth, len(touched)) + x.shape[1:])  # one gather
    out = take(x, touched)
    for k in range(depth):
        out = out + parts[k]
    return _set_impl(x, touched, out, take)


# Large updates (the assembled Jacobian's) are gathers too, but their derivatives are the
# scatters they replace: a scatter's derivative is a gather, so the reverse pass of a
# gradient gathers instead of scattering into a 0/1 matrix too large to be a constant.
@functools.partial(jax.custom_jvp, nondiff_argnums=(2,))
def _set_large(x, v, idx: tuple):
    return _set_impl(x, idx, v, _gather)


@_set_large.defjvp
def _set_large_jvp(idx, primals, tangents):
    (x, v), (dx, dv) = primals, tangents
    at = dx.at[np.asarray(idx, dtype=np.int64)]
    return _set_large(x, v, idx), at.set(dv, unique_indices=True)


@functools.partial(jax.custom_jvp, nondiff_argnums=(2,))
def _add_large(x, v, idx: tuple):
    return _add_impl(x, idx, v, _gather)


@_add_large.defjvp
def _add_large_jvp(idx, primals, tangents):
    (x, v), (dx, dv) = primals, tangents
    return _add_large(x, v, idx), dx.at[np.asarray(idx, dtype=np.int64)].add(dv)


def set_rows(x, idx, v):
    """``x.at[idx].set(v)`` for static, distinct `idx` (`v`: ``(len(idx),) + x.shape[1:]``)."""
    idx = _as_index(idx, x.shape[0])
    if len(set(idx)) != len(idx):
        raise ValueError("set_rows needs distinct indices")
    n = x.shape[0]
    v = jnp.broadcast_to(jnp.asarray(v, x.dtype), (len(idx),) + x.shape[1:])
    if n * (n + len(idx)) > _DOT_ENTRIES:
        return _set_large(x, v, idx)
    return _set_impl(x, idx, v, _take)


def add_rows(x, idx, v):
    """``x.at[idx].add(v)`` for static `idx` (repeats allowed; a row's updates are added in
    the order of `idx`, as a scatter-add adds them)."""
    idx = _as_index(idx, x.shape[0])
    n, m = x.shape[0], len(idx)
    v = jnp.broadcast_to(jnp.asarray(v, x.dtype), (m,) + x.shape[1:])
    touched, _, pick = _levels(n, idx)
    if max(n * (n + len(touched)), len(pick) * (m + 1), len(touched) * n) > _DOT_ENTRIES:
        return _add_large(x, v, idx)
    return _add_impl(x, idx, v, _take)


def add_at(shape: tuple, idx, v):
    """``jnp.zeros(shape).at[idx].add(v)`` for a tuple `idx` of static index arrays (one per
    leading axis of `shape`, as in ``.at[rows, cols]``): :func:`add_rows` on the flattened
    array."""
    lead = shape[: len(idx)]
    flat = np.ravel_multi_index(tuple(np.asarray(i, dtype=np.int64) for i in idx), lead)
    v = jnp.asarray(v)
    z = jnp.zeros((int(np.prod(lead)),) + tuple(shape[len(idx) :]), v.dtype)
    return add_rows(z, flat, v).reshape(shape)


def set_at(x, idx, v):
    """``x.at[idx].set(v)`` for a tuple `idx` of static index arrays over the leading axes of
    `x` (distinct positions): :func:`set_rows` on the flattened array."""
    lead = x.shape[: len(idx)]
    flat = np.ravel_multi_index(tuple(np.asarray(i, dtype=np.int64) for i in idx), lead)
    rest = x.shape[len(idx) :]
    out = set_rows(x.reshape((-1,) + rest), flat, jnp.reshape(v, (-1,) + rest) if np.ndim(v) else v)
    return out.reshape(x.shape)
