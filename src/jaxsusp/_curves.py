"""Force-deflection characteristics: C2 tabulated curves and smoothed one-sided onsets."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from . import _indexing as ix


class Curve(eqx.Module):
    """A tabulated characteristic ``y(x)``: natural cubic spline, C2, linear beyond the ends.

    C2 (not just C1) matters here: the compliance matrix is a first derivative of the
    forces, and its sensitivities a second, so a curve with a jump in curvature would put a
    jump into C and into every gradient of a characteristic value. With natural end
    conditions the linear extrapolation joins with matching slope and zero curvature, and
    odd data (such as an EPS boost curve mirrored through zero) give an odd spline with zero
    curvature at the origin. ``x``, ``y`` and the knot curvatures ``M`` (computed from them
    when the curve is made) are differentiable leaves; a curve whose values change is made
    anew (:meth:`scaled`), so ``M`` always belongs to its ``x`` and ``y``.

    **Arguments:**

    - `x`: strictly increasing knots (SI units of the quantity it maps from).
    - `y`: values at the knots (SI).
    """

    x: Float[Array, " n"]
    y: Float[Array, " n"]
    M: Float[Array, " n"]
    C: Float[Array, "n+1 4"]

    def __init__(self, x, y, M=None):
        self.x = jnp.asarray(x)
        self.y = jnp.asarray(y)
        # The knot curvatures and the pieces' polynomial coefficients are computed once, when
        # the curve is made: they are data of the model (differentiable leaves, like x and
        # y), not work of every evaluation.
        self.M = natural_spline_curvatures(self.x, self.y) if M is None else jnp.asarray(M)
        self.C = spline_coefficients(self.x, self.y, self.M)

    def scaled(self, s):
        """The curve with its values times ``s`` (curvatures recomputed from them, so the
        curve equals one made from the scaled values, rounding included)."""
        return Curve(self.x, self.y * s)

    def __call__(self, q):
        return _spline(self.x, self.C, q)


def spline_coefficients(x, y, M):
    """``(n + 1, 4)`` coefficients ``c`` of the spline's pieces in powers of ``q - x_left``:
    the line below the first knot (left end ``x[0]``), the ``n - 1`` cubics between the
    knots, the line beyond the last (left end ``x[-1]``), with end slopes that match the
    cubics' (natural ends: zero curvature there)."""
    h = x[1:] - x[:-1]
    slope = (y[1:] - y[:-1]) / h
    c1 = slope - h * (2.0 * M[:-1] + M[1:]) / 6.0
    inner = jnp.stack([y[:-1], c1, 0.5 * M[:-1], (M[1:] - M[:-1]) / (6.0 * h)], axis=1)
    z = jnp.zeros((), y.dtype)
    s1 = slope[-1] + h[-1] * (M[-2] + 2.0 * M[-1]) / 6.0
    below = jnp.stack([y[0], c1[0], z, z])[None]
    above = jnp.stack([y[-1], s1, z, z])[None]
    return jnp.concatenate([below, inner, above])


def _spline(x, C, q):
    """The spline with knots ``x`` and piece coefficients ``C`` (:func:`spline_coefficients`)
    at ``q``: the piece from a comparison per knot (which vectorises; a binary search is a
    loop per evaluation), then Horner's rule."""
    j = jnp.sum(q >= x, dtype=int)  # 0 below the table, n beyond it
    t = q - x[jnp.maximum(j - 1, 0)]
    c = C[j]
    return c[0] + t * (c[1] + t * (c[2] + t * c[3]))


def evaluate(curves, q):
    """``[c(q_k) for c, q_k in zip(curves, q)]`` as one array (``q``: (m,)), the curves with
    the same number of knots evaluated together (one trace of the spline per knot count,
    not one per curve)."""
    out = jnp.zeros(len(curves), q.dtype)
    sizes = sorted({c.x.shape[0] for c in curves})
    for n in sizes:
        idx = [k for k, c in enumerate(curves) if c.x.shape[0] == n]
        x, C = (jnp.stack([getattr(curves[k], a) for k in idx]) for a in ("x", "C"))
        sel = np.asarray(idx)
        out = ix.set_rows(out, sel, jax.vmap(_spline)(x, C, ix.rows(q, sel)))
    return out


def natural_spline_curvatures(x, y):
    """Knot curvatures of the natural cubic spline through ``(x, y)``: the tridiagonal
    system solved by the Thomas algorithm, unrolled over the (static, few) knots so that it
    is plain arithmetic (differentiable, and no LAPACK call). The system is symmetric and
    strictly diagonally dominant, so no pivoting is needed."""
    n = x.shape[0]
    if n < 3:
        return jnp.zeros_like(y)
    h = x[1:] - x[:-1]
    d = (y[1:] - y[:-1]) / h
    rhs = 6.0 * (d[1:] - d[:-1])
    main = 2.0 * (h[:-1] + h[1:])
    off = h[1:-1]
    m = n - 2
    cp: list = [None] * m
    dp: list = [None] * m
    cp[0] = off[0] / main[0] if m > 1 else None
    dp[0] = rhs[0] / main[0]
    for k in range(1, m):
        den = main[k] - off[k - 1] * cp[k - 1]
        cp[k] = off[k] / den if k < m - 1 else None
        dp[k] = (rhs[k] - off[k - 1] * dp[k - 1]) / den
    inner: list = [None] * m
    inner[m - 1] = dp[m - 1]
    for k in range(m - 2, -1, -1):
        inner[k] = dp[k] - cp[k] * inner[k + 1]
    z = jnp.zeros((), y.dtype)
    return jnp.stack([z, *inner, z])


def smooth_ramp(x, width):
    """``max(x, 0)`` with a C2 blend over ``|x| < width / 2``.

    Inside the blend the slope rises as the smoothstep ``3u^2 - 2u^3`` of
    ``u = (x + width/2) / width``, so value, slope and curvature are continuous at both
    ends. ``width = 0`` gives the sharp ramp. Used for the onset of bump and rebound stops.
    """
    half = 0.5 * width
    safe_w = jnp.where(width > 0, width, 1.0)
    u = jnp.clip((x + half) / safe_w, 0.0, 1.0)
    blend = safe_w * (u**3 - 0.5 * u**4)
    smooth = jnp.where(x <= -half, 0.0, jnp.where(x >= half, x, blend))
    return jnp.where(width > 0, smooth, jnp.maximum(x, 0.0))
