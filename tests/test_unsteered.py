"""Unsteered axles (toe links to the body, no rack) and the rear templates.

- A rigid (kinematic) double wishbone with toe links equals the steered one with its rack
  held: the same states, C equal to the steered C's Schur complement on the rack travel
  (C - c_:,14 c_14,: / c_14,14), and every output they share, to 1e-12.
- The values that need a rack are absent, never numbers; what steers is refused.
- The rear configs run the standard suite through the sweep command.

The rear templates' gradients and closed forms: ``test_rear_templates.py``.
"""

import jax.numpy as jnp
import numpy as np
import pytest

import jaxsusp
from conftest import CONFIGS
from jaxsusp._outputs import STEERED_ONLY
from jaxsusp._rotation import log_so3

DW = (CONFIGS / "double_wishbone.toml").read_text()


def unsteered_double_wishbone(tmp_path, text=DW):
    """The shipped double wishbone with its tie rods as toe links to the body."""
    s = text.replace("tierod_inner", "toe_link_inner").replace("tierod_outer", "toe_link_outer")
    i, j = s.index("[steering]"), s.index("[arb]")
    link = (
        "[bushings.toe_link]\nstiffness = [2000.0, 2000.0, 3000.0]\n"
        "torsional = [3000.0, 3000.0, 3000.0]\n\n"
    )
    p = tmp_path / "dw_unsteered.toml"
    p.write_text(s[:i] + link + s[j:])
    return p


def held(C):
    """C with the rack held: the Schur complement of its travel (DOF 14)."""
    C = np.asarray(C)
    return C - np.outer(C[:, 13], C[13, :]) / C[13, 13]


@pytest.mark.slow
def test_rigid_unsteered_equals_steered_with_rack_held(tmp_path):
    us = jaxsusp.load(unsteered_double_wishbone(tmp_path), mode="kinematic")
    st = jaxsusp.load(CONFIGS / "double_wishbone.toml", mode="kinematic")
    assert not us.steered and st.steered
    brake = jaxsusp.Loads(contact_force=np.array([[2000.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))
    for wt, loads in (((20.0, -10.0), None), ((0.0, 0.0), brake)):
        kw = {} if loads is None else {"loads": loads}
        a = jaxsusp.solve(us, wt, **kw)
        b = jaxsusp.solve(st, wt, rack_travel=0.0, **kw)
        assert bool(a.converged) and bool(b.converged)
        for side in ("L", "R"):
            ia, ib = us.body(f"{side}.knuckle"), st.body(f"{side}.knuckle")
            assert np.max(np.abs(np.asarray(a.poses.p[ia] - b.poses.p[ib]))) < 1e-12
            dR = log_so3(a.poses.R[ia] @ b.poses.R[ib].T)
            assert float(jnp.max(jnp.abs(dR))) < 1e-12
        Ca = np.asarray(jaxsusp.compliance_matrix(us, a, spring_locks=True))
        Cb = held(jaxsusp.compliance_matrix(st, b, spring_locks=True))
        assert np.max(np.abs(Ca[12:18])) == 0.0 and np.max(np.abs(Ca[:, 12:18])) == 0.0
        assert np.max(np.abs(Ca - Cb)) <= 1e-12 * np.max(np.abs(Cb))
        cva = jaxsusp.characteristics(us, a, jnp.asarray(Ca))
        cvb = jaxsusp.characteristics(st, b, jnp.asarray(Cb))
        shared = 0
        for g in ("left", "right", "axle"):
            assert set(cva[g]) == {k for k in cvb[g] if k not in STEERED_ONLY}, g
            for k, v in cva[g].items():
                x, y = float(v), float(cvb[g][k])
                if np.isnan(y):  # not this axle's value (no bar link, front-axle anti-squat)
                    assert np.isnan(x), (g, k)
                    continue
                # A length's floor is 1e-12 m, as for the poses above: a value that is zero by
                # symmetry (the force roll centre's y) is a difference of coordinates of about
                # 1 m, a few float64 roundings of 1 m (-5.6e-16 against +5.6e-16 m when the
                # tests compile at XLA's optimisation level 0), over 1e-12 of 1 mm.
                floor = 1e3 if k.endswith("_mm") else 1.0
                assert abs(x - y) <= 1e-12 * max(abs(y), floor), (g, k, x, y)
                shared += 1
        assert shared > 60
        assert cva["rack"] == {}


def test_unsteered_results_have_no_steering_values(tmp_path):
    model = jaxsusp.load(unsteered_double_wishbone(tmp_path))
    assert not model.steered
    cases = jaxsusp.load_loadcases(unsteered_double_wishbone(tmp_path))
    assert "steering" not in [c.type for c in cases] and len(cases) == 12
    with pytest.raises(jaxsusp.InputError, match="steering sweep needs a rack"):
        jaxsusp.run(model, jaxsusp.loadcase("s", "steering", -10.0, 10.0, 3))
    with pytest.raises(jaxsusp.InputError, match="no rack to steer"):
        jaxsusp.run(model, jaxsusp.loadcase("b", "braking", 0.0, 10.0, 3, steer=5.0))
    for kw in ({"rack_travel": 5.0}, {"steering_wheel_angle": 10.0}):
        with pytest.raises(jaxsusp.InputError, match="has no rack"):
            jaxsusp.solve(model, (0.0, 0.0), **kw)
    with pytest.raises(jaxsusp.InputError, match="loads.rack_force"):
        jaxsusp.solve(model, (0.0, 0.0), loads=jaxsusp.Loads(rack_force=100.0))


def test_steering_table_with_toe_links_is_refused(tmp_path):
    p = unsteered_double_wishbone(tmp_path)
    s = p.read_text()
    p.write_text(
        s + "\n[steering]\npinion_ratio = 50.0\nhardy_disc_rate = 1.0\ntorsion_bar_rate = 1.0\n"
    )
    with pytest.raises(jaxsusp.ConfigError, match="no steering system"):
        jaxsusp.load(p)
    p.write_text(DW[: DW.index("[steering]")] + DW[DW.index("[arb]") :])
    with pytest.raises(jaxsusp.ConfigError, match="steering: missing"):
        jaxsusp.load(p)
    both = DW.replace("[hardpoints]\n", "[hardpoints]\ntoe_link_inner = [0.0, -400.0, 200.0]\n")
    p.write_text(both)
    with pytest.raises(jaxsusp.ConfigError, match="not both"):
        jaxsusp.load(p)
    p = unsteered_double_wishbone(tmp_path)
    text = (
        p.read_text()
        + '\n[[loadcase]]\nname = "s"\ntype = "steering"\nrange = [-5.0, 5.0]\nsteps = 3\n'
    )
    p.write_text(text)
    with pytest.raises(jaxsusp.ConfigError, match="loadcase.*steering sweep needs a rack"):
        jaxsusp.load(p)


def test_paper_command_refuses_an_unsteered_axle(tmp_path):
    from helpers import run_cli

    r = run_cli("paper", "--config", CONFIGS / "twist_beam.toml", "--out", tmp_path / "p")
    assert r.returncode == 2 and "needs a steered axle" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "p").exists()


def test_targets_on_steering_values_are_refused(tmp_path):
    text = (CONFIGS / "rear_multilink.toml").read_text()
    i = text.find("[optimize]")
    base = text if i < 0 else text[:i]
    p = tmp_path / "rear.toml"
    p.write_text(
        base
        + '\n[optimize]\niterations = 1\n[[optimize.variable]]\nrate = "spring.rate"\n'
        + 'range = [0.5, 2.0]\n[[optimize.target]]\nvalue = "r_k_mm"\n'
        + 'loadcase = "parallel_travel"\nwindow = [0.0, 1.0]\n'
    )
    from jaxsusp._objective import load_problem

    with pytest.raises(jaxsusp.ConfigError, match="not defined for an unsteered axle"):
        load_problem(p)


@pytest.mark.slow
@pytest.mark.parametrize("config", ["rear_multilink.toml", "twist_beam.toml"])
def test_rear_config_standard_suite(config, tmp_path):
    # The sweep command on the standard suite (5 steps a case): every case converges, no
    # steering sweep, the CSV says what is left out and has no steering-axis column.
    import csv

    from helpers import run_cli
    from jaxsusp._outputs import UNSTEERED_NOTE

    out = tmp_path / "out"
    r = run_cli("sweep", CONFIGS / config, "--steps", "5", "--no-plots", "--out", out)
    assert r.returncode == 0, r.stdout + r.stderr
    assert UNSTEERED_NOTE in r.stdout
    csvs = sorted(p.stem for p in out.glob("*.csv"))
    assert len(csvs) == 12 and "steering" not in csvs, csvs
    with open(out / "braking_left.csv") as fh:
        assert fh.readline().strip() == f"# {UNSTEERED_NOTE}"
        head = next(csv.reader(fh))
    assert "left_r_e_mm" in head and "eq15_rz_change_deg" in head
    names = {k for k in STEERED_ONLY} | {
        f"{g}_{k}" for g in ("left", "right", "axle") for k in STEERED_ONLY
    }
    assert not [h for h in head if h in names or h.startswith("held_rack") or "eq10" in h]
