"""Dense linear solves, through LAPACK or in plain JAX.

On the CPU, jaxlib runs a batched LU or triangular solve (``vmap`` of a solve) as a LAPACK
custom call that splits the batch over XLA's intra-op thread pool from a thread of that same
pool and waits for the pieces. With several CPU devices executing at once (a sharded batch),
every pool thread can end up waiting so, and the process hangs (seen with jax 0.10.2 on 2
cores and 2 or 4 devices). So the solver's factorisation (:func:`factor`) is one LAPACK LU
per matrix in a loop, and its solves (:func:`factor_solve`) are forward and back substitution
in plain JAX (``lax.fori_loop``): the solver's sweeps can be sharded over several CPU devices,
one per core. Every small system elsewhere (the characteristic values' 2 x 2 and 3 x 3
solves, the locked spring lengths of the steer axis) goes through :func:`solve`, which
eliminates it in plain JAX, never through ``jnp.linalg.solve``: batched over a sweep's steps
and a `vmap`'s designs, that is one LAPACK LU of the whole batch, and a `vmap` over 1024
five-link designs hung on it (2026-12-24; ``tests/test_solver.py`` checks that none is
lowered). With ``plain=True`` (a model's ``linalg = "plain"``, passed by the callers) the
factorisation too is Gaussian elimination with partial pivoting written in JAX (no custom call
at all, and the same arithmetic whatever the device count), as are the larger systems of
:func:`solve`; otherwise those use the same mapped LU and substitution as the solver.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def lu_factor(A):
    """(LU, perm): ``A[perm] = L @ U``, L unit lower (below the diagonal of LU), U upper."""
    n = A.shape[-1]
    idx = jnp.arange(n)

    def body(k, carry):
        a, perm = carry
        col = jnp.where(idx >= k, jnp.abs(a[:, k]), -1.0)
        p = jnp.argmax(col)
        rk, rp = a[k], a[p]
        a = a.at[k].set(rp).at[p].set(rk)
        pk, pp = perm[k], perm[p]
        perm = perm.at[k].set(pp).at[p].set(pk)
        below = idx > k
        lcol = jnp.where(below, a[:, k] / a[k, k], 0.0)
        a = a - jnp.outer(lcol, jnp.where(idx > k, a[k], 0.0))
        a = a.at[:, k].set(jnp.where(below, lcol, a[:, k]))
        return a, perm

    return jax.lax.fori_loop(0, n, body, (A, idx))


def lu_solve(lu, perm, b):
    """Solve ``A x = b`` from :func:`lu_factor`; `b` is (n,) or (n, m)."""
    n = lu.shape[-1]
    idx = jnp.arange(n)
    x = b[perm]

    def fwd(i, x):
        row = jnp.where(idx < i, lu[i], 0.0)
        return x.at[i].add(-(row @ x))

    def bwd(j, x):
        i = n - 1 - j
        row = jnp.where(idx > i, lu[i], 0.0)
        return x.at[i].set((x[i] - row @ x) / lu[i, i])

    x = jax.lax.fori_loop(0, n, fwd, x)
    return jax.lax.fori_loop(0, n, bwd, x)


def lu_solve_transposed(lu, perm, b):
    """Solve ``A^T x = b`` from :func:`lu_factor` (``A^T = U^T L^T P``); `b`: (n,) or (n, m)."""
    n = lu.shape[-1]
    idx = jnp.arange(n)

    def fwd(i, z):  # U^T z = b: U^T is lower triangular
        col = jnp.where(idx < i, lu[:, i], 0.0)
        return z.at[i].set((z[i] - col @ z) / lu[i, i])

    def bwd(j, w):  # L^T w = z: unit upper triangular
        i = n - 1 - j
        col = jnp.where(idx > i, lu[:, i], 0.0)
        return w.at[i].add(-(col @ w))

    w = jax.lax.fori_loop(0, n, bwd, jax.lax.fori_loop(0, n, fwd, b))
    return jnp.zeros_like(w).at[perm].set(w)


def small_solve(A, b):
    """``A x = b`` for a small static size (`b`: (n,) or (n, m)): Gaussian elimination with
    partial pivoting unrolled over the entries (static indices). The pivot is the first row of
    largest magnitude, as ``argmax`` finds it, and the rows are exchanged by selects, so that
    every operation is elementwise: a batch of these solves (a sweep's steps, a `vmap`'s
    designs) is a few fused kernels, with no gather, no scatter and no reduction."""
    n = A.shape[-1]
    x = b[:, None] if b.ndim == 1 else b
    a = [[A[i, j] for j in range(n)] for i in range(n)]
    r = [x[i] for i in range(n)]
    for k in range(n - 1):
        p, best = jnp.asarray(k), jnp.abs(a[k][k])
        for i in range(k + 1, n):
            bigger = jnp.abs(a[i][k]) > best
            p, best = jnp.where(bigger, i, p), jnp.where(bigger, jnp.abs(a[i][k]), best)
        # Exchange rows k and p: row k takes row p's entries, row p row k's.
        new_k, new_r = a[k], r[k]
        for i in range(k + 1, n):
            here = p == i
            new_k = [jnp.where(here, u, v) for u, v in zip(a[i], new_k)]
            new_r = jnp.where(here, r[i], new_r)
            a[i] = [jnp.where(here, u, v) for u, v in zip(a[k], a[i])]
            r[i] = jnp.where(here, r[k], r[i])
        a[k], r[k] = new_k, new_r
        for i in range(k + 1, n):
            lk = a[i][k] / a[k][k]
            for j in range(k + 1, n):
                a[i][j] = a[i][j] + -lk * a[k][j]
            r[i] = r[i] + -lk * r[k]
    out: list = [None] * n
    for i in range(n - 1, -1, -1):
        if i == n - 1:
            out[i] = r[i] / a[i][i]
            continue
        dot = a[i][i + 1] * out[i + 1]
        for j in range(i + 2, n):
            dot = dot + a[i][j] * out[j]
        out[i] = (r[i] - dot) / a[i][i]
    stacked = jnp.stack(out)
    return stacked[:, 0] if b.ndim == 1 else stacked


def solve(A, b, plain: bool = False):
    """``A x = b`` (`b`: (n,) or (n, m)), differentiable in ``A`` and ``b``. Systems of up
    to 8 unknowns (e.g. the compliance matrix's 3 x 3 driver block) are solved by
    :func:`small_solve`; larger ones from :func:`factor`'s LU (LAPACK, one matrix at a time
    under ``vmap``) by :func:`factor_solve`'s substitution, with the derivative of the solve
    (``jax.lax.custom_linear_solve``, as ``jnp.linalg.solve`` does it) from the same
    factors. So no batched LAPACK call splits over the thread pool (module doc), and a
    batch of these solves can be split over several CPU devices. With `plain`: elimination
    in plain JAX, differentiated through."""
    if A.shape[-1] <= 8:
        return small_solve(A, b)
    if plain:
        lu, perm = lu_factor(A)
        return lu_solve(lu, perm, b)
    factors = factor(A)
    return jax.lax.custom_linear_solve(
        lambda x: A @ x,
        b,
        solve=lambda _, x: factor_solve(factors, x),
        transpose_solve=lambda _, x: factor_solve(factors, x, transpose=True),
    )


@jax.custom_batching.custom_vmap
def _lapack_lu(A):
    lu, piv = jax.scipy.linalg.lu_factor(A)
    return lu, jax.lax.linalg.lu_pivots_to_permutation(piv, A.shape[-1])


@_lapack_lu.def_vmap
def _lapack_lu_vmap(axis_size, in_batched, A):
    # Batched, jaxlib's LAPACK LU splits the batch over XLA's intra-op thread pool from a
    # thread of that pool and waits for the pieces; two such LUs running at once (XLA runs
    # independent operations concurrently) can leave every pool thread waiting, and the
    # process hangs (seen on one CPU device under `vmap` over 1024 designs, as on several
    # devices). One LU per matrix in a loop is as fast (measured: 63 against 72 us per
    # 100 x 100 matrix at 64 designs, 106 against 96 at 1024) and never splits.
    (batched,) = in_batched
    if not batched:
        return _lapack_lu(A), (False, False)
    return jax.lax.map(_lapack_lu, A), (True, True)


def factor(A, plain: bool = False):
    """LU factors ``(LU, perm)`` of ``A`` for :func:`factor_solve` (LAPACK, one matrix at a
    time under ``vmap``, its pivots as a permutation; or plain JAX with `plain`).
    Not differentiable (the factors are the solver's; their users stop gradients)."""
    A = jax.lax.stop_gradient(A)
    if plain:
        return lu_factor(A)
    return _lapack_lu(A)


def factor_solve(factors, b, transpose: bool = False, plain: bool | None = None):
    """``A^-1 b`` (or ``A^-T b``) from :func:`factor` (`b`: (n,) or (n, m)), by substitution
    in plain JAX whichever mode made the factors (both give ``(LU, perm)``; a batched LAPACK
    triangular solve would split over the thread pool, see the module doc). `plain` is
    accepted for the factors' record of their mode; the arithmetic does not depend on it."""
    del plain
    lu, perm = factors
    return (lu_solve_transposed if transpose else lu_solve)(lu, perm, b)


def plain_model(model):
    """`model` with its solves in plain JAX (``linalg = "plain"``, static data: a model of
    either mode compiles separately)."""
    import dataclasses

    return dataclasses.replace(model, linalg="plain")
