"""Tabulated curves and stop onsets: interpolation, smoothness, extrapolation."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxsusp._curves import Curve, smooth_ramp


def test_spline_reproduces_cubic_free_data_and_knots():
    x = jnp.linspace(-3.0, 4.0, 8)
    y = 2.0 * x - 1.0
    c = Curve(x, y)
    q = jnp.linspace(-5.0, 6.0, 57)
    np.testing.assert_allclose(jax.vmap(c)(q), 2.0 * q - 1.0, rtol=1e-12, atol=1e-12)
    y2 = jnp.sin(x)
    c2 = Curve(x, y2)
    np.testing.assert_allclose(jax.vmap(c2)(x), y2, atol=1e-12)


def test_spline_is_c2_and_odd_data_give_zero_curvature_at_origin():
    xs = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 6.0])
    ys = np.array([0.0, 0.3, 1.5, 4.5, 9.0, 22.0])
    X = np.concatenate([-xs[:0:-1], xs])
    Y = np.concatenate([-ys[:0:-1], ys])
    c = Curve(jnp.asarray(X), jnp.asarray(Y))
    d2 = jax.grad(jax.grad(c))
    assert abs(float(d2(0.0))) < 1e-12
    for knot in X[1:-1]:
        left, right = float(d2(knot - 1e-9)), float(d2(knot + 1e-9))
        assert left == pytest.approx(right, abs=1e-6)
    # Linear continuation beyond the table with the end slope.
    d1 = jax.grad(c)
    assert float(d1(10.0)) == pytest.approx(float(d1(6.0)), rel=1e-12)
    assert float(d2(6.0 + 1e-9)) == pytest.approx(0.0, abs=1e-6)


def test_smooth_ramp_continuity():
    w = 0.5
    f = lambda x: smooth_ramp(x, w)  # noqa: E731
    d1, d2 = jax.grad(f), jax.grad(jax.grad(f))
    for x0 in (-w / 2, w / 2):
        for g in (f, d1, d2):
            assert float(g(x0 - 1e-9)) == pytest.approx(float(g(x0 + 1e-9)), abs=1e-6)
    assert float(f(-1.0)) == 0.0
    assert float(f(2.0)) == pytest.approx(2.0)
    assert float(smooth_ramp(jnp.asarray(0.3), 0.0)) == pytest.approx(0.3)
