"""The solver core against stored results of the first core (``tests/data/core_reference.npz``).

The reference was written by ``tests/make_core_reference.py`` with the first solver core
(Newton on the whole residual with a fresh Jacobian per step, and C from a second Jacobian
and factorisation at every converged point). Every shipped config is swept over +-50 mm of
parallel travel, 0-5 kN of one-sided braking and +-30 mm of rack travel; every Chrono file
jaxsusp reads over the travel. The present core must give the same characteristic values
and compliance matrices to 1e-9 relative (of each quantity's largest magnitude along the
sweep, so that values crossing zero are compared on their own scale); values that are zero by
symmetry along a whole sweep (below 1e-8 in user units) must stay below that.

Models of one structure share their compilations (the config's file name is not static
data), so the Chrono double wishbones compile once.
"""

import warnings

import numpy as np
import pytest

import jaxsusp
from conftest import ROOT
from make_core_reference import CASES, CHRONO, SHIPPED

REF = np.load(ROOT / "tests" / "data" / "core_reference.npz")
RTOL = 1e-9
ZERO = 1e-8  # user units (mm, deg, N, ...): below this along a whole sweep, a value is zero


def _model(name):
    if name.endswith(".toml"):
        return jaxsusp.load(ROOT / "configs" / name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return jaxsusp.load(ROOT / "data" / "chrono" / name)


def _compare(name, case, res):
    key = f"{name}/{case}"
    C_ref = REF[f"{key}/C"]
    C = np.asarray(res.C)
    scale = np.max(np.abs(C_ref))
    np.testing.assert_allclose(C, C_ref, rtol=0, atol=RTOL * scale, err_msg=f"{key}: C")
    n_values = 0
    for group, vals in res.values.items():
        for k, v in vals.items():
            ref = REF[f"{key}/{group}/{k}"]
            v = np.asarray(v)
            scale = np.max(np.abs(ref))
            # Values that are zero by symmetry (e.g. the roll centre's y on a symmetric axle)
            # are rounding noise in both cores: they must stay noise.
            tol = RTOL * scale if scale > ZERO else ZERO
            np.testing.assert_allclose(v, ref, rtol=0, atol=tol, err_msg=f"{key}: {group}.{k}")
            n_values += 1
    stored = [k for k in REF.files if k.startswith(key + "/") and not k.endswith("/C")]
    assert n_values == len(stored), f"{key}: {len(stored)} stored values, {n_values} computed"


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_configs(name):
    model = _model(name)
    for case in ("travel", "braking", "steering"):
        _compare(name, case, jaxsusp.run(model, CASES[case]))


@pytest.mark.parametrize("name", CHRONO)
def test_chrono_files(name):
    _compare(name, "travel", jaxsusp.run(_model(name), CASES["travel"]))
