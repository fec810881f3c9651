import os
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)
# Persistent XLA cache: repeated runs on one machine skip recompiling (results unaffected).
CACHE = os.environ.get("JAXSUSP_XLA_CACHE", str(Path.home() / ".cache" / "jaxsusp" / "xla"))
jax.config.update("jax_compilation_cache_dir", CACHE)
jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
