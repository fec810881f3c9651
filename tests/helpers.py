"""Shared test helpers: references computed independently of the code under test."""

import warnings
from pathlib import Path

import jax.numpy as jnp

import jaxsusp
from jaxsusp._rotation import log_so3


def wheel_displacement(state_a, state_b, body):
    """[translation (m); small rotation (rad, global)] of a body from state a to b."""
    dp = state_b.poses.p[body] - state_a.poses.p[body]
    dr = log_so3(state_b.poses.R[body] @ state_a.poses.R[body].T)
    return jnp.concatenate([dp, dr])


ROOT = Path(__file__).resolve().parents[1]


def load_named(name):
    """A shipped config (``*.toml`` under ``configs/``) or a Chrono file under
    ``data/chrono/`` (its import warnings silenced), by file name."""
    if name.endswith(".toml"):
        return jaxsusp.load(ROOT / "configs" / name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return jaxsusp.load(ROOT / "data" / "chrono" / name)
