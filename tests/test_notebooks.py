"""The notebooks: each ``.py`` (jupytext percent format) and its ``.ipynb`` hold the same cells,
the ``.ipynb`` without outputs; all of them run top to bottom in smoke mode and write what they
say they write, and the numbers they check (eq. 10/15, gradients against finite differences,
the optimiser's progress) hold."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import jupytext
import numpy as np
import pytest

NB = Path(__file__).resolve().parents[1] / "notebooks"
NAMES = (
    "01_quickstart",
    "02_kinematic_vs_elastic_axis",
    "03_hardpoint_sensitivity",
    "04_optimisation",
    "05_fitting",
)
FILES = {
    "01_quickstart": [
        "compliance_matrix.png",
        "parallel_travel.png",
        "opposite_travel.png",
        "steering.png",
        "braking_left.png",
        "traction.png",
        "lateral_left.png",
        "aligning_torque.png",
        "vertical_force_left.png",
    ],
    "02_kinematic_vs_elastic_axis": [
        "lever_arms.png",
        "neutral_points_top_view.png",
        "eq10_eq15.png",
    ],
    "03_hardpoint_sensitivity": ["heatmap_design.png", "heatmap_travel.png", "sensitivity.npz"],
    "04_optimisation": [
        "history.png",
        "targets.png",
        "before_after.png",
        "multilink_front_optimized.toml",
    ],
    "05_fitting": ["fit.png", "correlation.png"],
}
# The fit notebook runs in a process of its own (tests/test_notebook_fit.py), beside this
# module's on another worker: its compile is as long as the four others' together.
TOGETHER = tuple(n for n in NAMES if n != "05_fitting")


def test_every_notebook_is_tested():
    assert tuple(sorted(p.stem for p in NB.glob("[0-9][0-9]_*.py"))) == NAMES
    assert tuple(sorted(p.stem for p in NB.glob("[0-9][0-9]_*.ipynb"))) == NAMES


@pytest.mark.parametrize("name", NAMES)
def test_paired_and_stripped(name):
    py = jupytext.read(NB / f"{name}.py")
    nb = json.loads((NB / f"{name}.ipynb").read_text())
    assert nb["metadata"]["jupytext"]["formats"] == "ipynb,py:percent"
    want = [(c.cell_type, c.source) for c in py.cells]
    have = [(c["cell_type"], "".join(c["source"])) for c in nb["cells"]]
    assert have == want, f"{name}.ipynb is out of sync: run jupytext --sync notebooks/{name}.py"
    for c in nb["cells"]:
        if c["cell_type"] == "code":
            assert c["outputs"] == [] and c["execution_count"] is None, f"{name}: outputs"
    assert any("SMOKE" in c.source for c in py.cells if c.cell_type == "code")


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out = tmp_path_factory.mktemp("notebooks")
    r = subprocess.run(
        [sys.executable, str(NB / "run.py"), "--smoke", "--out", str(out), *TOGETHER],
        capture_output=True,
        text=True,
        timeout=1800,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    return r, out


@pytest.mark.slow
def test_notebooks_run_in_smoke_mode(smoke):
    r, out = smoke
    assert r.returncode == 0, r.stdout[-6000:] + "\n" + r.stderr[-6000:]
    for name in TOGETHER:
        assert f"=== {name}.ipynb ran in" in r.stdout
        for f in FILES[name]:
            assert (out / name / f).stat().st_size > 0, f"{name}: {f} not written"


@pytest.mark.slow
def test_sensitivity_notebook_numbers(smoke):
    r, out = smoke
    assert r.returncode == 0
    d = np.load(out / "03_hardpoint_sensitivity" / "sensitivity.npz")
    names = list(d["names"])
    assert len(names) > 60 and "lower_outer.z" in names and "spring.rate" in names
    J = d["d_r_k_mm"]
    assert J.shape == (5, len(names)) and np.all(np.isfinite(J))
    # Moving a ball joint outer point laterally moves the scrub radius.
    assert np.max(np.abs(J[:, names.index("lower_outer.y")])) > 1e-2
    m = re.search(r"largest relative difference (\S+)", r.stdout)
    assert m and float(m.group(1)) < 1e-5


@pytest.mark.slow
def test_optimisation_notebook_improves(smoke):
    r, out = smoke
    assert r.returncode == 0
    m = re.search(r"objective (\S+) -> (\S+) \(iteration", r.stdout)
    assert m and float(m.group(2)) < float(m.group(1))
    assert "reloaded, r_k at design" in r.stdout
