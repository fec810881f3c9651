"""Force-deflection characteristics: C1 tabulated curves and smoothed one-sided onsets."""

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float


class Curve(eqx.Module):
    """A tabulated characteristic ``y(x)``, C1 by cubic Hermite interpolation.

    Slopes at the knots are the weighted three-point (non-uniform Catmull-Rom) estimates;
    beyond the table the curve continues linearly with the end slopes. Both ``x`` and ``y``
    are differentiable leaves.

    **Arguments:**

    - `x`: strictly increasing knots (SI units of the quantity it maps from).
    - `y`: values at the knots (SI).
    """

    x: Float[Array, " n"]
    y: Float[Array, " n"]

    def slopes(self):
        x, y = self.x, self.y
        d = (y[1:] - y[:-1]) / (x[1:] - x[:-1])
        h = x[1:] - x[:-1]
        interior = (h[1:] * d[:-1] + h[:-1] * d[1:]) / (h[1:] + h[:-1])
        return jnp.concatenate([d[:1], interior, d[-1:]])

    def __call__(self, q):
        x, y = self.x, self.y
        m = self.slopes()
        n = x.shape[0]
        i = jnp.clip(jnp.searchsorted(x, q, side="right") - 1, 0, n - 2)
        x0, x1 = x[i], x[i + 1]
        h = x1 - x0
        t = (q - x0) / h
        t2, t3 = t * t, t * t * t
        h00 = 2 * t3 - 3 * t2 + 1
        h10 = t3 - 2 * t2 + t
        h01 = -2 * t3 + 3 * t2
        h11 = t3 - t2
        inside = h00 * y[i] + h10 * h * m[i] + h01 * y[i + 1] + h11 * h * m[i + 1]
        below = y[0] + m[0] * (q - x[0])
        above = y[-1] + m[-1] * (q - x[-1])
        return jnp.where(q < x[0], below, jnp.where(q > x[-1], above, inside))


def smooth_ramp(x, width):
    """``max(x, 0)`` with a C1 quadratic blend over ``|x| < width / 2``.

    ``width = 0`` gives the sharp ramp. Used for the onset of bump and rebound stops.
    """
    half = 0.5 * width
    safe_w = jnp.where(width > 0, width, 1.0)
    blend = (x + half) ** 2 / (2.0 * safe_w)
    smooth = jnp.where(x <= -half, 0.0, jnp.where(x >= half, x, blend))
    return jnp.where(width > 0, smooth, jnp.maximum(x, 0.0))
