"""The paper's eq. 10 and 15 integrated along one-sided force sweeps against the simulation.

For each shipped config and each of one-sided braking, lateral force and vertical force (the
default load cases, 21 steps): the rack force from ``int lever_k / i_steer dF`` (rack held)
and the toe change from ``int lever_e * c6,6 dF`` agree with the simulated ones within 1 % of
each curve's range.
"""

import numpy as np
import pytest

import jaxsusp
from conftest import CONFIGS

# Compiles sweeps of whole axles: not in the fast subset (pytest -m 'not slow').
pytestmark = pytest.mark.slow

CASES = {c.name: c for c in jaxsusp.default_loadcases()}


def _rel(a, b):
    return float(np.max(np.abs(a - b)) / np.ptp(b))


@pytest.mark.parametrize("config", ["double_wishbone", "macpherson", "multilink_front"])
@pytest.mark.parametrize("case", ["braking_left", "lateral_left", "vertical_force_left"])
def test_eq10_and_eq15(config, case):
    model = jaxsusp.load(CONFIGS / f"{config}.toml")
    e = jaxsusp.eq10_15(model, CASES[case])
    assert np.ptp(e["rack_force_sim_N"]) > 1.0  # the case does load the steering
    assert np.ptp(e["rz_change_sim_deg"]) > 1e-3
    assert _rel(e["rack_force_eq10_N"], e["rack_force_sim_N"]) < 0.01
    assert _rel(e["rz_change_eq15_deg"], e["rz_change_sim_deg"]) < 0.01


def test_eq10_needs_a_one_sided_force_case():
    model = jaxsusp.load(CONFIGS / "double_wishbone.toml")
    with pytest.raises(ValueError, match="one-sided"):
        jaxsusp.eq10_15(model, CASES["parallel_travel"])
    with pytest.raises(ValueError, match="one-sided"):
        jaxsusp.eq10_15(model, CASES["braking_left"].replace(side="both"))
