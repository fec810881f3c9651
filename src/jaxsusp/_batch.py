"""Batches of designs split over the CPU devices and evaluated in chunks.

``jax.vmap`` over a whole batch runs on one device, and on the CPU XLA then uses the second
core for little more than contention (measured on 2 cores: one sweep batch runs as fast with
the process pinned to one core). Each CPU device executes on its own thread, so a batch split
over one device per core (``XLA_FLAGS=--xla_force_host_platform_device_count=N`` before JAX
starts) uses every core. And a sweep's work per design is memory-bound: ``vmap`` over 16
designs at a time keeps the solver's arrays in cache, where 256 at once do not. Measured on
the five-link axle, 41-step sweeps, 2 cores (``benchmarks/``): ``vmap`` on one device about
2,100 operating points per second for 256 and 1024 designs; split over 2 devices in chunks of
16, 4,600-4,900.

The solver's linear algebra is safe for this: its LU is one LAPACK call per matrix and its
solves are plain JAX (:mod:`jaxsusp._linalg`), so no batched custom call splits over the
thread pool that the devices share.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from ._xla import plain_jit


def batched(fn: Callable, *, chunk: int = 16, devices: Sequence | None = None) -> Callable:
    """``fn`` mapped over the leading axis of its one (pytree) argument, like
    ``jax.vmap(fn)``, with the batch split evenly over `devices` (default: every JAX device
    of the default backend) and each device's share evaluated ``chunk`` designs at a time
    (``lax.map`` over ``vmap`` of `chunk`).

    The batch is padded with copies of its last member to a multiple of ``chunk`` times the
    device count, and the padding is dropped from the result, so any batch size works. The
    result is jit-compiled (once per batch shape) and lies on the first device.

    Example::

        run = jaxsusp.batched(lambda pts: one_sweep(with_points(model, pts)))
        out = run(points)  # points: each hardpoint's array with a leading design axis
    """
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise ValueError(
            f"batched: chunk must be a positive whole number of designs, got {chunk!r}"
        )
    devs = tuple(jax.devices() if devices is None else devices)
    if not devs:
        raise ValueError("batched: no devices given")

    def per_device(x):
        lead = jax.tree_util.tree_leaves(x)[0].shape[0]
        xs = jax.tree_util.tree_map(lambda a: a.reshape((lead // chunk, chunk) + a.shape[1:]), x)
        out = jax.lax.map(jax.vmap(fn), xs)
        return jax.tree_util.tree_map(lambda a: a.reshape((lead,) + a.shape[2:]), out)

    if len(devs) > 1:
        from jax.sharding import Mesh, PartitionSpec

        mesh = Mesh(np.array(devs), ("designs",))
        spec = PartitionSpec("designs")
        # check_vma=False: the sweep's scan carries are built from unsharded constants.
        body = jax.shard_map(per_device, mesh=mesh, in_specs=spec, out_specs=spec, check_vma=False)
    else:
        body = per_device
    compiled = plain_jit(body)
    step = chunk * len(devs)

    def run(x):
        leaves = jax.tree_util.tree_leaves(x)
        if not leaves:
            raise ValueError("batched: the argument has no arrays to map over")
        b = np.shape(leaves[0])[0] if np.ndim(leaves[0]) else 0
        if b < 1 or any(np.ndim(a) < 1 or np.shape(a)[0] != b for a in leaves):
            raise ValueError(
                "batched: every array of the argument needs the same leading (design) axis, "
                f"got shapes {[np.shape(a) for a in leaves]}"
            )
        pad = -b % step

        def padded(a):
            a = jnp.asarray(a)
            if not pad:
                return a
            return jnp.concatenate([a, jnp.broadcast_to(a[-1:], (pad,) + a.shape[1:])])

        out = compiled(jax.tree_util.tree_map(padded, x))
        return jax.tree_util.tree_map(lambda a: a[:b], out)

    run.compiled = compiled  # type: ignore[attr-defined]  # timed apart from the padding
    run.padded_size = lambda b: b + (-b % step)  # type: ignore[attr-defined]
    return run
