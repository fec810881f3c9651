"""Run the notebooks headless, top to bottom: ``python notebooks/run.py [--smoke] [NAME ...]``.

Executes the code cells of each ``NN_*.ipynb`` in order, in a fresh namespace, all notebooks
in this one process (so compiled sweeps are shared between them), with matplotlib's Agg
backend; figures are closed after each cell. ``--smoke`` sets ``JAXSUSP_SMOKE=1`` (the quick
mode each notebook has); ``--out DIR`` sets ``JAXSUSP_NOTEBOOK_OUT``. Exit code 1 names the
notebook and the cell that failed.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent


def notebooks(names=None) -> list:
    found = sorted(HERE.glob("[0-9][0-9]_*.ipynb"))
    if not names:
        return found
    out = []
    for n in names:
        hits = [p for p in found if p.stem == n or p.stem.startswith(n)]
        if len(hits) != 1:
            raise SystemExit(f"run.py: no single notebook matches {n!r} in {HERE}")
        out.append(hits[0])
    return out


def code_cells(path: Path) -> list:
    nb = json.loads(path.read_text())
    return ["".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code"]


def run_notebook(path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ns = {"__name__": "__main__", "__file__": str(path)}
    for i, src in enumerate(code_cells(path), start=1):
        try:
            exec(compile(src, f"{path.name} [cell {i}]", "exec"), ns)
        finally:
            plt.close("all")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python notebooks/run.py", description=__doc__.split("\n")[0])
    p.add_argument(
        "names", nargs="*", help="notebooks to run (default: all), e.g. 01 or 03_hardpoint"
    )
    p.add_argument("--smoke", action="store_true", help="quick mode (JAXSUSP_SMOKE=1)")
    p.add_argument("--out", type=Path, default=None, help="output folder (JAXSUSP_NOTEBOOK_OUT)")
    args = p.parse_args(argv)
    if args.smoke:
        os.environ["JAXSUSP_SMOKE"] = "1"
    if args.out is not None:
        os.environ["JAXSUSP_NOTEBOOK_OUT"] = str(args.out.resolve())
    os.chdir(HERE.parent)
    for path in notebooks(args.names):
        t0 = time.perf_counter()
        print(f"=== {path.name}", flush=True)
        try:
            run_notebook(path)
        except Exception:
            traceback.print_exc()
            print(f"=== {path.name} FAILED", flush=True)
            return 1
        print(f"=== {path.name} ran in {time.perf_counter() - t0:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
