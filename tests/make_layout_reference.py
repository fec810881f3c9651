"""Write ``tests/data/layout_reference.npz``: the present core's values and C, as compared in
``tests/test_core_reference.py``, for the layout refactor of issue 16.

``core_reference.npz`` holds the first core's results (compared to 1e-9); this file holds the
results of commit 022c60a, the last before the package was re-laid out, for the same models
and load cases (the MacPherson also with the first core's bushing frames, as
``test_shipped_configs`` runs it). A re-layout changes no result: the tests compare with it
to 1e-12. Run from the repository root::

    python tests/make_layout_reference.py
"""

import sys
import warnings
from pathlib import Path

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

sys.path.insert(0, str(Path(__file__).resolve().parent))

import jaxsusp  # noqa: E402
from helpers import load_named  # noqa: E402
from make_core_reference import CASES, CHRONO, SHIPPED, record  # noqa: E402
from test_core_reference import FRAME_CHANGED, first_core_frames  # noqa: E402

OUT = Path(__file__).resolve().parent / "data" / "layout_reference.npz"


def runs():
    """(key, model, case) in the order the tests run them."""
    for name in SHIPPED:
        model = load_named(name)
        first = first_core_frames(model) if name in FRAME_CHANGED else model
        for c in CASES:
            yield f"{name}/{c}", first, c
        if name in FRAME_CHANGED:
            for c in CASES:
                yield f"{name}/shipped-frame/{c}", model, c
    for name in CHRONO:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            yield f"{name}/travel", load_named(name), "travel"


def main():
    out = {}
    for key, model, c in runs():
        record(out, key, jaxsusp.run(model, CASES[c]))
    np.savez_compressed(OUT, **out)
    print("wrote", OUT, len(out), "arrays")


if __name__ == "__main__":
    sys.exit(main())
