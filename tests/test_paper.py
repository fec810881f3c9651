"""``python -m jaxsusp.paper``: the statements of ``docs/guides/paper.md`` about which of the
paper's Section IV findings the five-link example reproduces are checked against a fresh run."""

import json
import re

import numpy as np
import pytest

from conftest import ROOT
from jaxsusp.cli import paper

# Compiles sweeps of whole axles: not in the fast subset (pytest -m 'not slow').
pytestmark = pytest.mark.slow

FIGURES = [
    "fig04_neutral_points.png",
    "fig05_r_k_r_e.png",
    "fig06_n_k_n_e.png",
    "fig07_p_k_p_e.png",
    "fig08_r_k_braking.png",
    "fig09_i_steer_braking.png",
    "fig10_rack_force_braking.png",
    "fig11_r_e_braking.png",
    "fig12_c66_braking.png",
    "fig13_toe_braking.png",
]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    assert paper.main(["--out", str(out)]) == 0
    return out


def readme_claims():
    text = (ROOT / "docs" / "guides" / "paper.md").read_text()
    rows = re.findall(r"^\|.*<!-- (\w+) -->\s*\|\s*(yes|no)\s*\|", text, flags=re.M)
    return dict(rows)


def test_figures_and_data_written(run):
    for f in FIGURES + ["findings.json", "findings.md", "paper_travel.csv", "paper_braking.csv"]:
        assert (run / f).stat().st_size > 0, f


def test_readme_statements_match_the_run(run):
    found = {f["id"]: f["reproduced"] for f in json.loads((run / "findings.json").read_text())}
    claims = readme_claims()
    assert set(claims) == set(found), (sorted(claims), sorted(found))
    for key, verdict in claims.items():
        assert (verdict == "yes") == found[key], (key, verdict, found[key])


def test_eq10_and_eq15_along_the_paper_braking_sweep(run):
    import csv

    with open(run / "paper_braking.csv") as fh:
        rows = list(csv.DictReader(fh))
    col = lambda k: np.array([float(r[k]) for r in rows])  # noqa: E731
    for a, b in (
        ("eq10_rack_force_change_N", "held_rack_force_change_N"),
        ("eq15_rz_change_deg", "sim_rz_change_deg"),
    ):
        assert np.max(np.abs(col(a) - col(b))) < 0.01 * np.ptp(col(b))
    np.testing.assert_allclose(col("braking_force_N_input"), np.linspace(0, 5000, 21))
