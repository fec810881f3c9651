"""float64 is the caller's choice: jaxsusp checks it, and never switches it on by itself.

The equilibrium converges to forces of 1e-7 N on axles whose bushing rates reach 1e7 N/m and
more; in float32 (JAX's default) it would neither converge nor give a usable compliance
matrix. Like the JAX libraries it builds on, jaxsusp leaves the process-wide setting to the
program: the command-line tools switch it on, a script or notebook calls
``jax.config.update("jax_enable_x64", True)`` first.
"""

import jax

MESSAGE = (
    "jaxsusp computes in float64, and JAX is in its default float32 mode: call "
    'jax.config.update("jax_enable_x64", True) at the start of the program, before any array '
    "is created (or set the environment variable JAX_ENABLE_X64=1)"
)


class Float64Error(RuntimeError):
    """Raised when a model is loaded or solved while JAX computes in float32."""


def require_float64():
    if not jax.config.jax_enable_x64:  # type: ignore[attr-defined]
        raise Float64Error(MESSAGE)


def enable_float64():
    """What the command-line tools call before anything else."""
    jax.config.update("jax_enable_x64", True)
