"""mkdocs-gen-files script: writes the reference pages of ``reference.PAGES`` into the site
at build time (they are not files of the repository)."""

import os
import sys
from pathlib import Path

os.environ.setdefault("JAX_PLATFORMS", "cpu")  # before JAX starts: the docs need no GPU

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
sys.path.insert(0, str(Path(__file__).resolve().parent))

import mkdocs_gen_files  # noqa: E402
import reference  # noqa: E402

for path, page in reference.PAGES.items():
    with mkdocs_gen_files.open(path, "w") as f:
        f.write(page())
    mkdocs_gen_files.set_edit_path(path, "docs/_gen/reference.py")
