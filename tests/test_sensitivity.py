"""``design_variables``: every hardpoint coordinate and rate of a config, and clear errors.

The Jacobian itself is checked against central differences of the same sweep by the
sensitivity notebook, which ``test_notebooks.py`` runs (every gradient entry it spot-checks
within 1e-5 of the value's largest entry); these tests need no compilation.
"""

import tomllib

import numpy as np
import pytest

import jaxsusp
from conftest import CONFIGS


@pytest.mark.slow
@pytest.mark.parametrize("name", ["double_wishbone", "macpherson", "multilink_front"])
def test_every_coordinate_and_rate(name):
    path = CONFIGS / f"{name}.toml"
    cfg = tomllib.loads(path.read_text())
    d = jaxsusp.design_variables(path)
    names = [v.name for v in d.variables]
    assert len(set(names)) == len(names)
    for hp in cfg["hardpoints"]:
        assert [f"{hp}.{a}" for a in "xyz"] == [n for n in names if n.split(".")[0] == hp]
    for b, t in cfg["bushings"].items():
        for field, curve in (("stiffness", "curve_"), ("torsional", "curve_r")):
            for a in "xyz":
                if f"{curve}{a}" in t:
                    assert f"bushings.{b}.{curve}{a}" in names
                    assert f"bushings.{b}.{field}.{a}" not in names
                else:
                    assert f"bushings.{b}.{field}.{a}" in names
    assert "spring.rate" in names and "steering.torsion_bar_rate" in names
    # Every variable starts at the config's value and acts on the model.
    x0 = np.asarray(d.x0)
    m = d.apply(x0)
    for k, p in m.points.items():
        np.testing.assert_allclose(np.asarray(p), np.asarray(d.model.points[k]), atol=1e-15)
    hp = [v for v in d.variables if v.kind == "hardpoint"]
    assert all(v.sides == ("L", "R") for v in hp)
    j = names.index(f"{next(iter(cfg['hardpoints']))}.z")
    x = x0.copy()
    x[j] += 1.0
    moved = d.apply(x)
    key = next(iter(cfg["hardpoints"]))
    for s in ("L", "R"):
        dz = float(moved.points[f"{s}.{key}"][2] - d.model.points[f"{s}.{key}"][2])
        assert dz == pytest.approx(1e-3, abs=1e-15)


def test_kinematic_mode_has_no_bushing_rates(tmp_path):
    text = (CONFIGS / "double_wishbone.toml").read_text()
    p = tmp_path / "kin.toml"
    p.write_text(text.replace('mode = "elastokinematic"', 'mode = "kinematic"'))
    names = [v.name for v in jaxsusp.design_variables(p).variables]
    assert not any(n.startswith("bushings.") for n in names)
    hp_only = jaxsusp.design_variables(CONFIGS / "double_wishbone.toml", rates=False)
    assert all(v.kind == "hardpoint" for v in hp_only.variables)


def test_bad_requests_are_clear():
    d = jaxsusp.design_variables(CONFIGS / "double_wishbone.toml", rates=False)
    case = jaxsusp.loadcase("t", "parallel_travel", -10.0, 10.0, 3)
    with pytest.raises(ValueError, match="unknown value 'r_k'"):
        jaxsusp.sensitivity(d, case, values=("r_k",))
    with pytest.raises(ValueError, match="side"):
        jaxsusp.sensitivity(d, case, side="front")
    with pytest.raises(ValueError, match="unknown variable 'nope.x'"):
        jaxsusp.sensitivity_fd(d, case, ["nope.x"])
    with pytest.raises(jaxsusp.ConfigError, match="no hardpoints or rates"):
        jaxsusp.design_variables(CONFIGS / "double_wishbone.toml", hardpoints=False, rates=False)
    with pytest.raises(jaxsusp.ConfigError, match="missing.toml"):
        jaxsusp.design_variables(CONFIGS / "missing.toml")
