"""Rotation helpers: exponential/log maps of SO(3) and the left Jacobian.

Every function is smooth (with all derivatives finite) at the identity, which is where the
solver evaluates them most: body poses are updated with rotation increments
``R = exp(theta) @ R_ref`` and the compliance matrix is formed at ``theta = 0``.
"""

import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

# Below this squared angle the closed forms are replaced by Taylor series. The series are
# truncated so that their error is below float64 resolution for every angle under the switch.
_SMALL2 = 1e-6


# [v]x = -eps_ijk v_k: one contraction with a constant (a small trace, and batched it is one
# dot) instead of nine scalars assembled into a matrix.
LEVI_CIVITA = np.zeros((3, 3, 3))
for _i, _j, _k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    LEVI_CIVITA[_i, _j, _k], LEVI_CIVITA[_j, _i, _k] = 1.0, -1.0


def skew(v: Float[Array, "... 3"]) -> Float[Array, "... 3 3"]:
    """The matrix ``[v]x`` with ``[v]x @ w == cross(v, w)`` (of each vector in ``v``)."""
    return jnp.einsum("ijk,...k->...ij", -LEVI_CIVITA, v)


def _safe_t2(t2):
    # Double-where trick: the branch not taken must also have finite derivatives.
    return jnp.where(t2 < _SMALL2, 1.0, t2)


def _coeffs(theta):
    """(sin t / t, (1 - cos t) / t^2, (t - sin t) / t^3) with t = |theta|."""
    t2 = jnp.dot(theta, theta)
    s2 = _safe_t2(t2)
    t = jnp.sqrt(s2)
    a_big = jnp.sin(t) / t
    b_big = (1.0 - jnp.cos(t)) / s2
    c_big = (t - jnp.sin(t)) / (s2 * t)
    a_small = 1.0 - t2 / 6.0 + t2 * t2 / 120.0
    b_small = 0.5 - t2 / 24.0 + t2 * t2 / 720.0
    c_small = 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0
    small = t2 < _SMALL2
    return (
        jnp.where(small, a_small, a_big),
        jnp.where(small, b_small, b_big),
        jnp.where(small, c_small, c_big),
    )


def exp_so3(theta: Float[Array, "3"]) -> Float[Array, "3 3"]:
    """Rotation matrix of the rotation vector ``theta`` (rad), Rodrigues' formula."""
    a, b, _ = _coeffs(theta)
    k = skew(theta)
    return jnp.eye(3) + a * k + b * (k @ k)


def left_jacobian(theta: Float[Array, "3"]) -> Float[Array, "3 3"]:
    """``J_l`` with ``omega = J_l(theta) @ dtheta/dt`` for ``R = exp(theta) @ R_ref``.

    A dead moment ``M`` (fixed in the global frame) does the virtual work ``M . J_l dtheta``,
    so its generalized force is ``J_l(theta).T @ M``.
    """
    _, b, c = _coeffs(theta)
    k = skew(theta)
    return jnp.eye(3) + b * k + c * (k @ k)


def exp_so3_local(theta: Float[Array, "3"]) -> Float[Array, "3 3"]:
    """``I + K + K^2 / 2`` (``K = [theta]x``): :func:`exp_so3` and its first and second
    derivatives at ``theta = 0``, for code that is only differentiated there (the solver's
    Jacobian in the local coordinates at a pose); a fraction of its trace."""
    k = skew(theta)
    return jnp.eye(3) + k + 0.5 * (k @ k)


def left_jacobian_local(theta: Float[Array, "3"]) -> Float[Array, "3 3"]:
    """``I + K / 2 + K^2 / 6``: :func:`left_jacobian` and its first and second derivatives at
    ``theta = 0`` (as :func:`exp_so3_local`)."""
    k = skew(theta)
    return jnp.eye(3) + 0.5 * k + (k @ k) / 6.0


def left_jacobian_inverse(theta: Float[Array, "3"]) -> Float[Array, "3 3"]:
    """``J_l(theta)^-1 = I - K/2 + (1/t^2 - (1 + cos t) / (2 t sin t)) K^2``, ``K = [theta]x``
    (valid below ``t = pi``)."""
    t2 = jnp.dot(theta, theta)
    s2 = _safe_t2(t2)
    t = jnp.sqrt(s2)
    big = 1.0 / s2 - (1.0 + jnp.cos(t)) / (2.0 * t * jnp.sin(t))
    small = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
    d = jnp.where(t2 < _SMALL2, small, big)
    k = skew(theta)
    return jnp.eye(3) - 0.5 * k + d * (k @ k)


def log_so3(R: Float[Array, "3 3"]) -> Float[Array, "3"]:
    """Rotation vector of ``R`` (rad); valid for rotation angles below pi/2.

    Elastic elements only ever see small rotations (bushing twist, bar twist), so the
    branch through ``asin`` is enough and keeps every derivative smooth at the identity.
    """
    a = 0.5 * jnp.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s2 = jnp.dot(a, a)  # sin^2(t)
    safe = _safe_t2(s2)
    s = jnp.sqrt(safe)
    ratio_big = jnp.arcsin(jnp.clip(s, 0.0, 1.0)) / s
    # asin(s)/s = 1 + s^2/6 + 3 s^4/40 + ...
    ratio_small = 1.0 + s2 / 6.0 + 3.0 * s2 * s2 / 40.0
    return a * jnp.where(s2 < _SMALL2, ratio_small, ratio_big)
