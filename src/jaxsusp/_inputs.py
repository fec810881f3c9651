"""What an operating point is solved for: prescribed motions (:class:`Drivers`) and applied
loads (:class:`Loads`), both data (user units), so that one compiled solve serves every load
case. A light module: load cases are built from these without importing the solver."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from ._config import InputError, shown


def _holds_jax(value) -> bool:
    """A JAX array (or tracer), or a list or tuple with one somewhere inside."""
    if isinstance(value, jax.Array):
        return True
    return isinstance(value, (list, tuple)) and any(_holds_jax(v) for v in value)


def _array(owner: str, name: str, value, tail: tuple, what: str):
    """`value` as a float array whose shape ends in `tail` (leading axes: a batch, e.g. the
    steps of a sweep), or an :class:`InputError` naming `owner`, `name` and `what` was
    expected. Shapes are checked always (static, under jit and vmap too); values are checked
    to be finite only for Python and NumPy inputs (never a JAX array, traced or not)."""
    if not isinstance(value, jax.Array) and _holds_jax(value):
        try:  # e.g. (w, w) of two traced numbers under vmap: stacked, shape only
            value = jnp.asarray(value)
        except (TypeError, ValueError):
            raise InputError(f"{owner}: {name}: expected {what}, got {shown(value)}") from None
    if isinstance(value, jax.Array):  # a JAX array or a tracer: its shape is all we look at
        shape = tuple(value.shape)
        if not jnp.issubdtype(value.dtype, jnp.number) or jnp.issubdtype(
            value.dtype, jnp.complexfloating
        ):
            raise InputError(f"{owner}: {name}: expected real numbers, got dtype {value.dtype}")
    else:
        try:
            a = np.asarray(value)
        except (TypeError, ValueError):  # ragged lists
            raise InputError(f"{owner}: {name}: expected {what}, got {shown(value)}") from None
        if a.dtype.kind not in "iuf" or a.dtype == np.bool_:
            raise InputError(f"{owner}: {name}: expected {what}, got {shown(value)}")
        shape = a.shape
        if shape[len(shape) - len(tail) :] == tail and not np.all(np.isfinite(a)):
            raise InputError(f"{owner}: {name}: expected finite numbers, got {shown(value)}")
    if len(shape) < len(tail) or shape[len(shape) - len(tail) :] != tail:
        raise InputError(f"{owner}: {name}: expected {what}, got shape {shape}")
    return jnp.asarray(value, float), shape[: len(shape) - len(tail)]


def _batch(owner: str, names: tuple, shapes: tuple) -> tuple:
    """The common leading (batch) shape of the arguments, or an :class:`InputError`."""
    try:
        return np.broadcast_shapes(*shapes)
    except ValueError:
        got = ", ".join(f"{n} {s}" for n, s in zip(names, shapes))
        raise InputError(
            f"{owner}: the arguments' leading (batch) axes do not match: {got}"
        ) from None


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

    Each array may have leading batch axes (e.g. a sweep's step axis: ``(n, 2, 3)`` and
    ``(n,)``); their leading axes must broadcast together. A wrong shape, or a NaN or an
    infinity in a Python or NumPy input, raises :class:`jaxsusp.InputError` naming the
    argument.
    """

    contact_force: Float[Array, "2 3"]
    center_force: Float[Array, "2 3"]
    center_moment: Float[Array, "2 3"]
    rack_force: Float[Array, ""]

    def __init__(self, contact_force=None, center_force=None, center_moment=None, rack_force=0.0):
        z = jnp.zeros((2, 3))
        pair = "a (2, 3) array: (x, y, z) of the left wheel, then of the right"
        names, batches, arrays = [], [], {}
        for name, value, unit in (
            ("contact_force", contact_force, "N"),
            ("center_force", center_force, "N"),
            ("center_moment", center_moment, "N*mm"),
        ):
            if value is None:
                arrays[name] = z
                continue
            arrays[name], b = _array("jaxsusp.Loads", name, value, (2, 3), f"{pair} ({unit})")
            names.append(name)
            batches.append(b)
        rack, b = _array("jaxsusp.Loads", "rack_force", rack_force, (), "a number (N)")
        batch = _batch("jaxsusp.Loads", tuple(names), tuple(batches))
        if len(b) > len(batch):
            raise InputError(
                f"jaxsusp.Loads: rack_force: expected a number (N), or one per row of the "
                f"forces' leading axes {batch}, got shape {b}"
            )
        _batch("jaxsusp.Loads", (*names, "rack_force"), (*batches, b))
        self.contact_force = arrays["contact_force"]
        self.center_force = arrays["center_force"]
        self.center_moment = arrays["center_moment"]
        self.rack_force = rack


class Drivers(eqx.Module):
    """Prescribed motions and forces (user units), all data, so one compiled solve fits all.

    - ``wheel_travel`` (2,) mm, + bump: wheel-centre travel, or the tyre pad's when the wheel
      has a tyre rate. Used where ``force_mode`` is 0.
    - ``wheel_force`` (2,) N, upward at the wheel centre. Used where ``force_mode`` is 1 (the
      wheel is then free vertically under this force).
    - ``steer``: rack travel (mm, + toward +y) where ``steer_mode`` is 1, or the held
      steering-wheel angle (deg) where it is 0.

    Leading batch axes are allowed (``(n, 2)`` and ``(n,)``: one row per step). A wrong shape,
    or a NaN or an infinity in a Python or NumPy input, raises :class:`jaxsusp.InputError`.
    """

    wheel_travel: Float[Array, "2"]
    steer: Float[Array, ""]
    wheel_force: Float[Array, "2"]
    force_mode: Float[Array, "2"]
    steer_mode: Float[Array, ""]

    def __init__(
        self, wheel_travel=(0.0, 0.0), steer=0.0, *, wheel_force=None, steering_wheel=False
    ):
        who = "jaxsusp.Drivers"
        two = "(left, right): 2 numbers"
        wt, b1 = _array(who, "wheel_travel", wheel_travel, (2,), f"{two} (mm)")
        st, b2 = _array(who, "steer", steer, (), "a number (rack mm or steering-wheel deg)")
        if len(b2) > len(b1):
            raise InputError(
                f"{who}: steer: expected a number, or one per row of wheel_travel's leading "
                f"axes {b1}, got shape {b2}"
            )
        names, batches = ["wheel_travel", "steer"], [b1, b2]
        if wheel_force is not None:
            wf, b3 = _array(who, "wheel_force", wheel_force, (2,), f"{two} (N, the wheel load)")
            names.append("wheel_force")
            batches.append(b3)
        _batch(who, tuple(names), tuple(batches))
        self.wheel_travel = wt
        self.steer = st
        self.force_mode = jnp.zeros(2) if wheel_force is None else jnp.ones(2)
        self.wheel_force = jnp.zeros(2) if wheel_force is None else wf
        self.steer_mode = jnp.asarray(0.0 if steering_wheel else 1.0)
