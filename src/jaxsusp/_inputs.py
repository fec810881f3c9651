"""What an operating point is solved for: prescribed motions (:class:`Drivers`) and applied
loads (:class:`Loads`), both data (user units), so that one compiled solve serves every load
case. A light module: load cases are built from these without importing the solver."""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float


class Loads(eqx.Module):
    """Applied loads, per wheel in the global (Adams) frame; user units.

    **Arguments:**

    - `contact_force`: (2, 3) force at the contact patch (N), left row first. A dead load,
      transferred to the wheel centre as the same force plus the moment of the lever
      ``-R e_z`` (``R``: loaded radius at the operating point). Braking on the left wheel
      is ``contact_force[0, 0] > 0`` (x points rearward).
    - `center_force`: (2, 3) force at the wheel centre (N).
    - `center_moment`: (2, 3) moment about the global axes at the wheel centre (N*mm).
    - `rack_force`: force on the rack toward +y (N).
    """

    contact_force: Float[Array, "2 3"]
    center_force: Float[Array, "2 3"]
    center_moment: Float[Array, "2 3"]
    rack_force: Float[Array, ""]

    def __init__(self, contact_force=None, center_force=None, center_moment=None, rack_force=0.0):
        z = jnp.zeros((2, 3))
        self.contact_force = z if contact_force is None else jnp.asarray(contact_force, float)
        self.center_force = z if center_force is None else jnp.asarray(center_force, float)
        self.center_moment = z if center_moment is None else jnp.asarray(center_moment, float)
        self.rack_force = jnp.asarray(rack_force, float)


class Drivers(eqx.Module):
    """Prescribed motions and forces (user units), all data, so one compiled solve fits all.

    - ``wheel_travel`` (2,) mm, + bump: wheel-centre travel, or the tyre pad's when the wheel
      has a tyre rate. Used where ``force_mode`` is 0.
    - ``wheel_force`` (2,) N, upward at the wheel centre. Used where ``force_mode`` is 1 (the
      wheel is then free vertically under this force).
    - ``steer``: rack travel (mm, + toward +y) where ``steer_mode`` is 1, or the held
      steering-wheel angle (deg) where it is 0.
    """

    wheel_travel: Float[Array, "2"]
    steer: Float[Array, ""]
    wheel_force: Float[Array, "2"]
    force_mode: Float[Array, "2"]
    steer_mode: Float[Array, ""]

    def __init__(
        self, wheel_travel=(0.0, 0.0), steer=0.0, *, wheel_force=None, steering_wheel=False
    ):
        self.wheel_travel = jnp.asarray(wheel_travel, float)
        self.steer = jnp.asarray(steer, float)
        self.force_mode = jnp.zeros(2) if wheel_force is None else jnp.ones(2)
        self.wheel_force = jnp.zeros(2) if wheel_force is None else jnp.asarray(wheel_force, float)
        self.steer_mode = jnp.asarray(0.0 if steering_wheel else 1.0)
