"""Execute the notebooks into ``docs/notebooks/`` for the site (with their outputs):
``python docs/_gen/notebooks.py [NAME ...]`` (default: all; e.g. ``01`` or ``03_hardpoint``).

The notebooks in ``notebooks/`` are kept without outputs (they are reviewed as the jupytext
``.py`` files); the site shows these executed copies, full size, each run top to bottom in a
fresh kernel from the repository root with its figures and files written to a scratch folder.
``tests/test_docs.py`` fails when a copy's code differs from its notebook's, so rerun this
after editing a notebook. Needs the ``docs`` extra (nbclient, ipykernel).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parents[2]
SOURCE = ROOT / "notebooks"
TARGET = ROOT / "docs" / "notebooks"
DPI = 50


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python docs/_gen/notebooks.py", description=__doc__.split("\n")[0]
    )
    p.add_argument("names", nargs="*", help="notebooks to run (default: all)")
    p.add_argument("--timeout", type=int, default=1800, help="seconds per cell")
    args = p.parse_args(argv)
    found = sorted(SOURCE.glob("[0-9][0-9]_*.ipynb"))
    todo = [f for f in found if not args.names or any(f.stem.startswith(n) for n in args.names)]
    if not todo:
        print(f"no notebook matches {args.names}", file=sys.stderr)
        return 2
    TARGET.mkdir(parents=True, exist_ok=True)
    for src in todo:
        t0 = time.perf_counter()
        print(f"=== {src.name}: running (a fresh kernel; compiling takes most of it)", flush=True)
        nb = nbformat.read(src, as_version=4)
        # Figures at a screen's resolution (the notebooks' K&C figures are large), set in a
        # cell run first and dropped from the copy.
        setup = nbformat.v4.new_code_cell(f"%config InlineBackend.rc = {{'figure.dpi': {DPI}}}")
        nb.cells.insert(0, setup)
        with tempfile.TemporaryDirectory() as out:
            os.environ["JAXSUSP_NOTEBOOK_OUT"] = out
            os.environ["MPLBACKEND"] = "module://matplotlib_inline.backend_inline"
            client = NotebookClient(
                nb,
                timeout=args.timeout,
                kernel_name="python3",
                resources={"metadata": {"path": str(ROOT)}},
            )
            client.execute()
        nb.cells.pop(0)
        for cell in nb.cells:  # numbered from 1, as if the dropped cell had not run
            if cell.cell_type == "code" and cell.get("execution_count"):
                cell.execution_count -= 1
                for o in cell.get("outputs", []):
                    if o.get("execution_count"):
                        o["execution_count"] -= 1
        nb.metadata.pop("jupytext", None)  # a rendered copy, not paired with a .py
        dest = TARGET / src.name
        tmp = dest.with_suffix(".ipynb.tmp")
        nbformat.write(nb, tmp)
        os.replace(tmp, dest)
        took = time.perf_counter() - t0
        print(f"=== {src.name}: written to {dest.relative_to(ROOT)} in {took:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
