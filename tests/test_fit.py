"""``python -m jaxsusp.fit``: rig data read and checked, parameters recovered from synthetic
data (noise-free to 1e-6, with noise inside the reported intervals), undetermined parameters
reported as such, the command's files and its resume.

The truth is data/knc/make_multilink_front.py's CHANGES, written as true_config.toml; the
noise-free "measurements" are the model at the true parameters (Design.apply), checked
against the true config loaded on its own (jaxsusp.load) by ``--simulate``.
"""

from __future__ import annotations

import csv
import importlib.util
import shutil
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

import jaxsusp
from jaxsusp._config import ConfigError

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "multilink_front.toml"
DATA = ROOT / "data" / "knc" / "multilink_front"


def _changes():
    spec = importlib.util.spec_from_file_location(
        "make_knc", DATA.parent / "make_multilink_front.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.CHANGES


def true_values(design) -> np.ndarray:
    """The true value of each [fit] variable, from the data set's CHANGES."""
    by = {}
    for path, index, value in _changes():
        *parent, key = path.split(".")
        if parent == ["hardpoints"]:
            by[f"{key}.{'xyz'[index]}"] = value
        elif index == "scale":
            by[path] = value
        elif index is None:
            by[path] = value
        else:
            by[f"{path}.{'xyz'[index]}"] = value
    return np.array([by[v.name] for v in design.variables])


# --------------------------------------------------------------------------- bad data (fast)


def _copy_data(tmp_path) -> Path:
    out = tmp_path / "knc"
    shutil.copytree(DATA, out)
    return out


def _edit_csv(path: Path, fn):
    lines = path.read_text().splitlines()
    path.write_text("\n".join(fn(lines)) + "\n")


def _read(d):
    from jaxsusp._kcdata import read_mapping

    return read_mapping(d)


def test_the_shipped_data_set_reads():
    kc = _read(DATA)
    assert [t.name for t in kc.tests] == ["bounce", "roll", "lateral", "braking", "aligning_torque"]
    lat = kc.tests[2]
    # Fy is given in kN: the load case's steps are in N.
    assert lat.case.type == "lateral" and lat.case.side == "both"
    np.testing.assert_allclose(lat.case.values, np.linspace(-3000.0, 3000.0, 7), atol=1e-9)
    assert kc.n_points == 220


@pytest.mark.parametrize(
    "edit, expect",
    [
        (lambda ls: [ls[0], ls[1].replace("toe_L", "toe_left")] + ls[2:], "no column 'toe_L'"),
        (lambda ls: ls[:4] + [ls[4].replace(ls[4].split(",")[3], "nan", 1)] + ls[5:], "line 5"),
        (lambda ls: ls[:4] + [ls[4].replace(ls[4].split(",")[3], "", 1)] + ls[5:], "empty cell"),
        (lambda ls: ls[:2] + [ls[3], ls[2]] + ls[4:], "not strictly increasing"),
        (lambda ls: ls[:3], "1 data row"),
    ],
    ids=["missing-column", "nan", "empty", "unsorted", "too-short"],
)
def test_bad_csv_names_file_and_column(tmp_path, edit, expect):
    d = _copy_data(tmp_path)
    _edit_csv(d / "bounce.csv", edit)
    with pytest.raises(ConfigError) as exc:
        _read(d)
    msg = str(exc.value)
    assert "bounce.csv" in msg and expect in msg, msg


@pytest.mark.parametrize(
    "old, new, expect",
    [
        ('unit = "kN"', 'unit = "kilonewton"', "unknown force unit 'kilonewton'"),
        ('output = "toe_deg", side = "left"', 'output = "toe", side = "left"', "unknown output"),
        ('output = "toe_deg", side = "left",', 'output = "toe_deg",', "which wheel"),
        ('file = "roll.csv"', 'file = "missing.csv"', "missing.csv: no such file"),
        ('type = "braking"', 'type = "roll_vertical_force"', "cannot be fitted"),
        ('{ column = "toe_R"', '{ column = "toe_L"', "named twice"),
    ],
    ids=["unit", "output", "side", "file", "type", "duplicate"],
)
def test_bad_mapping_is_one_clear_message(tmp_path, old, new, expect):
    d = _copy_data(tmp_path)
    text = (d / "knc.toml").read_text()
    assert old in text
    (d / "knc.toml").write_text(text.replace(old, new, 1))
    with pytest.raises(ConfigError) as exc:
        _read(d)
    assert expect in str(exc.value) and "knc.toml" in str(exc.value), str(exc.value)


def test_fit_section_errors(tmp_path):
    from jaxsusp._fit import load_fit

    text = CONFIG.read_text().replace('loss = "linear"', 'loss = "huber"')
    cfg = tmp_path / "c.toml"
    cfg.write_text(text)
    with pytest.raises(ConfigError, match=r"\[fit\] loss"):
        load_fit(cfg, DATA)
    cfg.write_text(
        CONFIG.read_text().replace(
            '[[fit.variable]]\nrate = "spring.rate"', '[[fit.variable]]\nrate = "spring.rte"'
        )
    )
    with pytest.raises(ConfigError, match=r"\[\[fit.variable\]\] #1"):
        load_fit(cfg, DATA)


# --------------------------------------------------------------------------- fits (slow)


@pytest.fixture(scope="module")
def fit_setup():
    from jaxsusp._fit import load_fit

    cfg, design, kc, problem, settings = load_fit(CONFIG, DATA)
    from jaxsusp._fit import _evaluate

    z_true = design.to_z(jnp.asarray(true_values(design)))
    _, aux = _evaluate(problem, z_true)
    clean = [np.asarray(v) for v in aux["values"]]
    return design, kc, problem, settings, clean


def _fit(problem, settings):
    from jaxsusp._fit import Fitter, analyse

    f = Fitter(problem, settings)
    st = f.start()
    st = f.run(st)
    done = f.finish(st)
    return st, analyse(problem, settings, done, st["initial"]["aux"]["values"])


@pytest.mark.slow
def test_noise_free_fit_recovers_every_parameter(fit_setup):
    design, kc, problem, settings, clean = fit_setup
    st, a = _fit(problem.with_data(clean), settings)
    assert st["status"] == "converged"
    truth = true_values(design)
    np.testing.assert_allclose(a.x, truth, rtol=1e-6)
    assert all(s == "determined" for s in a.status)
    assert a.chi2 < 1e-12


@pytest.mark.slow
def test_noisy_fits_cover_the_truth(fit_setup):
    """The shipped data (seed 0) and two more noise draws: every true value inside its 95 %
    interval in at least 90 % of the cases; the full 20-seed study is in benchmarks/."""
    design, kc, problem, settings, clean = fit_setup
    truth = true_values(design)
    sig = [1.0 / float(w) for w in problem.inv_sigma]
    inside = []
    for seed in (None, 11, 12):
        if seed is None:
            prob = problem  # the shipped files
        else:
            rng = np.random.default_rng(seed)
            prob = problem.with_data([c + rng.normal(0, s, c.shape) for c, s in zip(clean, sig)])
        st, a = _fit(prob, settings)
        assert st["status"] == "converged"
        assert 0.7 < a.chi2 / a.dof < 1.3
        inside += list((a.lo95 <= truth) & (truth <= a.hi95))
    assert np.mean(inside) >= 0.9, inside


@pytest.mark.slow
def test_simulate_matches_the_true_config(fit_setup, tmp_path):
    """--simulate on true_config.toml (loaded on its own) without noise gives the model at the
    true parameters (Design.apply of the fitted config): two paths to one axle."""
    from jaxsusp.cli.fit import main

    design, kc, problem, settings, clean = fit_setup
    out = tmp_path / "sim"
    assert (
        main(
            [
                str(DATA / "true_config.toml"),
                str(DATA),
                "--simulate",
                "--no-noise",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    sim = _read(out)
    for (k, ch, _), c in zip(problem.channels, clean):
        v = sim.tests[k].data[ch.column]
        np.testing.assert_allclose(v, c, rtol=1e-7, atol=1e-9 * max(1.0, np.abs(c).max()))
    # Nothing is overwritten.
    assert main([str(DATA / "true_config.toml"), str(DATA), "--simulate", "--out", str(out)]) == 2


@pytest.mark.slow
def test_fit_command_writes_its_files_and_resumes(fit_setup, tmp_path, capsys):
    from jaxsusp.cli.fit import main

    out = tmp_path / "fit"
    assert main([str(CONFIG), str(DATA), "--out", str(out), "--iterations", "2"]) == 1
    assert "iteration limit" in (out / "summary.md").read_text()
    code = main([str(CONFIG), str(DATA), "--out", str(out), "--resume"])
    assert code == 0
    text = (out / "summary.md").read_text()
    for part in (
        "## Parameters",
        "## What the data cannot determine",
        "## Correlation matrix",
        "## Channels",
        "Status: converged",
    ):
        assert part in text
    fitted = jaxsusp.load(out / "multilink_front_fitted.toml")
    assert fitted.steered
    with open(out / "parameters.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 9 and all(r["status"] == "determined" for r in rows)
    assert (out / "fit.png").stat().st_size > 10_000
    # The input and an occupied --out are never overwritten.
    assert main([str(CONFIG), str(DATA), "--out", str(out)]) == 2


def test_robust_losses_rescale_residuals():
    """The rescaled residuals' squares sum to rho((r/c)^2) c^2, and they are smooth at 0."""
    import jax

    from jaxsusp._fit import _robust

    jax.config.update("jax_enable_x64", True)
    r = jnp.array([-30.0, -3.0, -0.5, 0.0, 1e-9, 0.7, 4.0, 50.0])
    c = 3.0
    s = (r / c) ** 2
    # 2 (sqrt(1 + s) - 1), written without cancellation at small s
    rho = {"soft_l1": 2.0 * s / (jnp.sqrt(1.0 + s) + 1.0), "cauchy": jnp.log1p(s)}
    for loss, want in rho.items():
        got = _robust(r, loss, c) ** 2
        np.testing.assert_allclose(got, want * c**2, rtol=1e-12, atol=1e-300)
        g = jax.vmap(jax.grad(lambda x, loss=loss: _robust(x, loss, c)))(r)
        assert np.all(np.isfinite(g)) and abs(float(g[3]) - 1.0) < 1e-12
        # Large residuals count less than in a plain least-squares fit.
        assert float(got[-1]) < 0.2 * float(r[-1] ** 2)
    np.testing.assert_array_equal(_robust(r, "linear", c), r)


@pytest.mark.slow
def test_interrupted_fit_keeps_the_last_accepted_step(fit_setup):
    from jaxsusp._fit import Fitter

    design, kc, problem, settings, clean = fit_setup
    f = Fitter(problem, settings)
    seen = []

    def stop_after_two(state):
        seen.append(state["iteration"])
        if state["iteration"] == 2:
            raise KeyboardInterrupt

    st = f.run(f.start(), callback=stop_after_two)
    assert st["status"] == "interrupted" and st["iteration"] == 2 and seen == [1, 2]
    # Going on from there (a resume) converges to the same fit as an uninterrupted run.
    st2 = f.run({**st, "status": "running"})
    assert st2["status"] == "converged"
    st3 = f.run(f.start())
    np.testing.assert_allclose(st2["z"], st3["z"], rtol=0, atol=1e-7)
