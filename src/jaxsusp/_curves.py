"""Force-deflection characteristics: C2 tabulated curves and smoothed one-sided onsets."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float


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

    def __init__(self, x, y, M=None):
        self.x = jnp.asarray(x)
        self.y = jnp.asarray(y)
        # The knot curvatures are computed once, when the curve is made: they are data of
        # the model (differentiable leaves, like x and y), not work of every evaluation.
        self.M = natural_spline_curvatures(self.x, self.y) if M is None else jnp.asarray(M)

    def scaled(self, s):
        """The curve with its values times ``s`` (curvatures recomputed from them, so the
        curve equals one made from the scaled values, rounding included)."""
        return Curve(self.x, self.y * s)

    def second_derivatives(self):
        """Knot curvatures of the natural spline (computed when the curve was made)."""
        return self.M

    def __call__(self, q):
        return _spline(self.x, self.y, self.M, q)


def _spline(x, y, M, q):
    """The natural cubic spline with knots ``x``, values ``y`` and curvatures ``M`` at
    ``q``, linear beyond the ends (:class:`Curve`)."""
    n = x.shape[0]
    # The interval: the number of inner knots at or below q (a comparison per knot,
    # which vectorises; a binary search is a loop per evaluation).
    i = jnp.sum(q >= x[1:-1], dtype=int) if n > 2 else jnp.zeros((), int)
    x0, x1 = x[i], x[i + 1]
    h = x1 - x0
    a, b = x1 - q, q - x0
    inside = (
        M[i] * a**3 / (6 * h)
        + M[i + 1] * b**3 / (6 * h)
        + (y[i] / h - M[i] * h / 6) * a
        + (y[i + 1] / h - M[i + 1] * h / 6) * b
    )
    h0, h1 = x[1] - x[0], x[-1] - x[-2]
    s0 = (y[1] - y[0]) / h0 - h0 * M[1] / 6
    s1 = (y[-1] - y[-2]) / h1 + h1 * M[-2] / 6
    below = y[0] + s0 * (q - x[0])
    above = y[-1] + s1 * (q - x[-1])
    return jnp.where(q < x[0], below, jnp.where(q > x[-1], above, inside))


def evaluate(curves, q):
    """``[c(q_k) for c, q_k in zip(curves, q)]`` as one array (``q``: (m,)), the curves with
    the same number of knots evaluated together (one trace of the spline per knot count,
    not one per curve)."""
    out = jnp.zeros(len(curves), q.dtype)
    sizes = sorted({c.x.shape[0] for c in curves})
    for n in sizes:
        idx = [k for k, c in enumerate(curves) if c.x.shape[0] == n]
        x, y, M = (jnp.stack([getattr(curves[k], a) for k in idx]) for a in ("x", "y", "M"))
        sel = np.asarray(idx)
        out = out.at[sel].set(jax.vmap(_spline)(x, y, M, q[sel]))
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
    cp, dp = [None] * m, [None] * m
    cp[0] = off[0] / main[0] if m > 1 else None
    dp[0] = rhs[0] / main[0]
    for k in range(1, m):
        den = main[k] - off[k - 1] * cp[k - 1]
        cp[k] = off[k] / den if k < m - 1 else None
        dp[k] = (rhs[k] - off[k - 1] * dp[k - 1]) / den
    inner = [None] * m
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
