"""Persistent XLA compilation cache for the command-line tools.

Compiling a sweep takes about a minute on a small CPU; with the cache a later run of the same
model structure starts at once. The cache lives in ``$JAX_COMPILATION_CACHE_DIR`` if set, else
``~/.cache/jaxsusp/xla``; ``JAXSUSP_NO_CACHE=1`` turns it off. Results do not depend on it.
"""

import os
from pathlib import Path


def enable():
    if os.environ.get("JAXSUSP_NO_CACHE"):
        return
    import jax

    if jax.config.jax_compilation_cache_dir:  # type: ignore[attr-defined]
        return  # already set (by the caller, or a test's conftest)
    path = os.environ.get("JAX_COMPILATION_CACHE_DIR") or str(
        Path.home() / ".cache" / "jaxsusp" / "xla"
    )
    try:
        Path(path).mkdir(parents=True, exist_ok=True)
    except OSError:
        return  # read-only home: run without the cache
    jax.config.update("jax_compilation_cache_dir", path)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
