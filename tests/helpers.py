"""Shared test helpers: references computed independently of the code under test."""

import jax.numpy as jnp

from jaxsusp._rotation import log_so3


def wheel_displacement(state_a, state_b, body):
    """[translation (m); small rotation (rad, global)] of a body from state a to b."""
    dp = state_b.poses.p[body] - state_a.poses.p[body]
    dr = log_so3(state_b.poses.R[body] @ state_a.poses.R[body].T)
    return jnp.concatenate([dp, dr])
