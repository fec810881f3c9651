"""The fit notebook (05) in smoke mode, in a process of its own (see test_notebooks.py)."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

from test_notebooks import FILES, NB


@pytest.mark.slow
def test_fit_notebook_runs(tmp_path):
    r = subprocess.run(
        [sys.executable, str(NB / "run.py"), "--smoke", "--out", str(tmp_path), "05"],
        capture_output=True,
        text=True,
        timeout=1800,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert r.returncode == 0, r.stdout[-6000:] + "\n" + r.stderr[-6000:]
    assert "=== 05_fitting.ipynb ran in" in r.stdout
    for f in FILES["05_fitting"]:
        assert (tmp_path / "05_fitting" / f).stat().st_size > 0, f
    # Two iterations from the drawing already cut chi² by more than 10x.
    m = re.search(r"initial chi² = (\S+) ", r.stdout)
    its = re.findall(r"iteration +\d+: chi² = (\S+)", r.stdout)
    assert m and its and float(its[-1]) < 0.1 * float(m.group(1))
