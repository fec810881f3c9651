"""The design of experiments: samplers, sharded batches, failed samples, resume, CLI.

This file runs in a process with 4 CPU devices (``--xla_force_host_platform_device_count=4``:
conftest gives them to one worker and sends this file there). One small problem on the double
wishbone (two 3-step load cases, five variables of every kind, three window targets) serves
every test; the CLI runs in-process, so the compiled batches are shared (the evaluator keys
them by config digest, devices and batch).
"""

import csv
import json
import math
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import COLD, CONFIGS
from jaxsusp import ConfigError, _doe
from jaxsusp._linalg import lu_factor, lu_solve
from jaxsusp._objective import load_problem

OPTIMIZE = """
[optimize]

[[optimize.loadcase]]
name = "travel"
type = "parallel_travel"
values = [-35.0, 0.0, 35.0]

[[optimize.loadcase]]
name = "brake"
type = "braking"
values = [0.0, 2000.0, 4000.0]

[[optimize.variable]]
hardpoint = "lca_outer"
axis = ["x", "y"]
range = [-10.0, 10.0]

[[optimize.variable]]
hardpoint = "tierod_outer"
axis = "z"
range = [-8.0, 8.0]

[[optimize.variable]]
rate = "spring.rate"
bounds = [60.0, 150.0]

[[optimize.variable]]
rate = "bushings.lca_front.stiffness.x"
range = [0.5, 2.0]

[[optimize.target]]
value = "r_k_mm"
loadcase = "travel"
window = [5.0, 25.0]

[[optimize.target]]
value = "toe_deg"
loadcase = "travel"
window = [-0.3, 0.3]

[[optimize.target]]
value = "r_e_mm - r_k_mm"
loadcase = "brake"
window = [0.0, 30.0]
"""

PER_DEVICE = 2  # 4 devices x 2 = batches of 8
N = 12  # samples in the studies below: one full batch and one padded


def _rows_equal(a, b, rtol, residuals=True):
    """Rows equal to `rtol`; with ``residuals=False`` a failed sample's residual and step
    count (where a diverging Newton iteration went, which rounding changes) are not compared."""
    assert [r["sample"] for r in a] == [r["sample"] for r in b]
    for ra, rb in zip(a, b):
        assert ra.keys() == rb.keys()
        if not residuals:
            ra, rb = ({**r, "status": r["status"].split(" (residual")[0]} for r in (ra, rb))
        for k in ra:
            if isinstance(ra[k], float):
                both_nan = math.isnan(ra[k]) and math.isnan(rb[k])
                assert both_nan or ra[k] == pytest.approx(rb[k], rel=rtol, abs=rtol), k
            else:
                assert ra[k] == rb[k], k


@pytest.fixture(scope="module")
def config(tmp_path_factory):
    path = tmp_path_factory.mktemp("doe") / "dw_doe.toml"
    path.write_text((CONFIGS / "double_wishbone.toml").read_text() + OPTIMIZE)
    return path


@pytest.fixture(scope="module")
def setup(config):
    assert jax.device_count() == 4, "conftest gives this file's process 4 CPU devices"
    cfg, model, design, problem, _ = load_problem(config)
    # With curves, so that every test (and the CLI with --curves) shares one compilation.
    ev = _doe.Evaluator(problem, PER_DEVICE, curves=True)
    return cfg, design, problem, ev


@pytest.fixture(scope="module")
def one_device(setup):
    """The same problem on one CPU device, ten samples per batch asked for: three chunks of
    four (``lax.map`` over ``vmap``), twelve per batch."""
    _, _, problem, _ = setup
    ev = _doe.Evaluator(problem, 10, jax.devices()[:1], chunk=4)
    assert (ev.chunk, ev.per_device, ev.size) == (4, 12, 12)
    return ev


@pytest.fixture(scope="module")
def batch(setup):
    """Ten samples: eight feasible, one with a bushing 4^40 times too stiff (the Newton
    iteration cannot meet the force tolerance) and one NaN; sharded over 4 devices."""
    _, design, problem, ev = setup
    z = _doe.unit_samples("sobol", problem.n, 10, 3)
    z[3, 4] = 40.0  # bushings.lca_front.stiffness.x: z is log-scaled over [0.5, 2] x initial
    z[7, 0] = np.nan
    return z, ev(z)


def test_plain_jax_lu_solves_like_lapack():
    rng = np.random.default_rng(0)
    A = rng.normal(size=(5, 30, 30))
    A[:, 0, 0] = 0.0  # a zero leading pivot needs the row exchange
    b = rng.normal(size=(5, 30, 4))
    x = jax.vmap(lambda a, bb: lu_solve(*lu_factor(a), bb))(jnp.asarray(A), jnp.asarray(b))
    np.testing.assert_allclose(np.asarray(x), np.linalg.solve(A, b), rtol=1e-10, atol=1e-12)
    lu, perm = lu_factor(jnp.asarray(A[0]))
    L = np.tril(np.asarray(lu), -1) + np.eye(30)
    U = np.triu(np.asarray(lu))
    np.testing.assert_allclose(L @ U, A[0][np.asarray(perm)], atol=1e-12)
    x1 = lu_solve(lu, perm, jnp.asarray(b[0, :, 0]))
    np.testing.assert_allclose(np.asarray(x1), np.linalg.solve(A[0], b[0, :, 0]), rtol=1e-10)


def test_importing_jaxsusp_leaves_the_backend_uninitialised():
    # So that --cpu-devices and jax.distributed.initialize() can still act.
    code = "import jaxsusp, jax._src.xla_bridge as xb; assert not xb._backends, 'initialised'"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_samplers_are_seeded_prefixes_and_stratified():
    s16 = _doe.unit_samples("sobol", 5, 16, 7)
    np.testing.assert_array_equal(_doe.unit_samples("sobol", 5, 8, 7), s16[:8])
    assert not np.allclose(_doe.unit_samples("sobol", 5, 8, 8), s16[:8])
    r = _doe.unit_samples("random", 5, 16, 7)
    np.testing.assert_array_equal(_doe.unit_samples("random", 5, 4, 7), r[:4])
    h = _doe.unit_samples("lhs", 5, 20, 1)
    for col in h.T:  # one point in each 1/20 stratum of every variable
        np.testing.assert_array_equal(np.sort(np.floor(col * 20)), np.arange(20))
    for s in (s16, r, h):
        assert s.min() >= 0.0 and s.max() < 1.0
    # Sobol' points are balanced: each half of every axis holds half of 16 points.
    assert np.all(np.sum(s16 < 0.5, axis=0) == 8)


@pytest.mark.slow
def test_sharded_batch_equals_unsharded(setup, batch, one_device):
    """4 devices (shard_map, padded batch) against one device (the same LAPACK LU, a padded
    batch in chunks of four): equal to rounding; against one device without a mesh and with the
    factorisation in plain JAX: to 1e-9."""
    _, design, problem, ev = setup
    z, out = batch
    assert ev.size == 8 and not ev.plain and len(ev.devices) == 4
    rows = _doe.rows(problem, design, np.arange(10), out)
    one = one_device
    assert not one.plain and len(one.devices) == 1
    _rows_equal(rows, _doe.rows(problem, design, np.arange(10), one(z)), rtol=1e-11)
    ref = _doe.unsharded(problem, z, plain=True)
    _rows_equal(rows, _doe.rows(problem, design, np.arange(10), ref), 1e-9, residuals=False)


@pytest.mark.slow
def test_failed_samples_are_reported_and_the_rest_kept(setup, batch):
    _, design, problem, ev = setup
    z, out = batch
    rows = _doe.rows(problem, design, np.arange(10), out)
    status = [r["status"] for r in rows]
    assert [i for i, s in enumerate(status) if s != "ok"] == [3, 7]
    assert status[3].startswith("failed: load case 'travel' step 1 of 3 did not converge")
    assert "Newton steps" in status[3] and "residual" in status[3]
    assert "residual nan" in status[7]
    for i in (3, 7):
        assert rows[i]["all_met"] == "false" and rows[i]["objective"] == math.inf
        assert all(math.isnan(rows[i][k]) for k in rows[i] if k.startswith("margin:"))
        assert rows[i]["violation:assembly"] == 1.0
    # The other eight equal a batch without the two failures: nothing leaks between lanes.
    good = [i for i in range(10) if i not in (3, 7)]
    alone = _doe.rows(problem, design, np.array(good), ev(z[good]))
    _rows_equal([rows[i] for i in good], alone, rtol=1e-11)
    for r in alone:
        assert r["status"] == "ok" and math.isfinite(r["objective"])


@pytest.mark.slow
def test_rows_follow_from_the_curves(setup, batch):
    """Worst value, margin and met of a row, recomputed from the sample's full curves (every
    characteristic value over every step), and the variables from the optimiser's mapping."""
    _, design, problem, _ = setup
    z, out = batch
    rows = _doe.rows(problem, design, np.arange(10), out)
    labels = _doe.target_labels(problem)
    curves = out["curves"]
    for i in (0, 5):
        x = np.asarray(design.from_z(jnp.asarray(z[i])))
        for v, xv in zip(design.variables, x):
            assert rows[i][f"x:{v.name} [{v.unit}]"] == pytest.approx(float(xv), rel=1e-12)
        for t, lab, m, k in zip(problem.targets, labels, problem.masks, problem.case_index):
            cols = []
            for side in t.sides:
                val = 0.0
                for sign, group, key in t.terms:
                    src = curves[side] if group == "side" else curves[group]
                    val = val + sign * src[key][i, k]
                cols.append(val)
            v = np.stack(cols, -1)[np.asarray(m)].ravel()
            lo, hi = t.window
            margin = np.minimum(v - lo, hi - v).min()
            assert rows[i][f"margin:{lab}"] == pytest.approx(margin, rel=1e-8, abs=1e-9)
            assert rows[i][f"met:{lab}"] == ("true" if margin >= 0 else "false")
            assert np.min(np.abs(v - rows[i][f"worst:{lab}"])) <= 1e-8 * max(1.0, np.abs(v).max())


def _meta(config, problem, design, **kw):
    settings = _doe.DoeSettings(samples=N, batch=PER_DEVICE, **kw)
    return _doe.study_meta(config, problem, design, settings)


@pytest.mark.slow
def test_interrupt_and_resume_lose_and_repeat_nothing(config, setup, one_device, tmp_path):
    from jaxsusp.cli.doe import run_study

    _, design, problem, ev = setup
    z = _doe.unit_samples("sobol", problem.n, N, 0)
    full, _ = _doe.Study.open(tmp_path / "full", _meta(config, problem, design, curves=True))
    run_study(full, problem, design, ev, z)
    reference = full.read_all()
    assert [r["sample"] for r in reference] == list(range(N))

    study, resumed = _doe.Study.open(tmp_path / "cut", _meta(config, problem, design, curves=True))
    assert not resumed

    def ctrl_c(done, failed, seconds):  # Ctrl-C once the first batch is written
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(study, problem, design, ev, z, progress=ctrl_c)
    assert [r["sample"] for r in study.read_all()] == list(range(8))
    # A chunk caught half-written is a temporary file: ignored, removed, its samples redone.
    (study.chunks / "part-000002.csv.tmp").write_text("sample,status\n8,ok\n")
    again, resumed = _doe.Study.open(tmp_path / "cut", _meta(config, problem, design, curves=True))
    assert resumed
    # Resumed with another batch size and device count (one device, LAPACK solves).
    count = run_study(again, problem, design, one_device, z)
    assert count == {"done": N, "new": 4, "failed_new": 0}
    assert not list(again.chunks.glob("*.tmp*"))
    _rows_equal(again.read_all(), reference, rtol=1e-9)
    # Nothing is left to do: a third run evaluates nothing.
    assert run_study(again, problem, design, ev, z)["new"] == 0


@pytest.mark.slow
def test_study_refuses_other_settings_and_foreign_folders(config, setup, tmp_path):
    _, design, problem, _ = setup
    out = tmp_path / "s"
    _doe.Study.open(out, _meta(config, problem, design))
    before = (out / "study.json").read_text()
    with pytest.raises(ConfigError, match="another seed"):
        _doe.Study.open(out, _meta(config, problem, design, seed=1))
    with pytest.raises(ConfigError, match="another sampling method"):
        _doe.Study.open(out, _meta(config, problem, design, method="lhs"))
    assert (out / "study.json").read_text() == before
    # A Sobol' study can grow (the first points stay the same); a Latin hypercube cannot.
    grown = _doe.study_meta(config, problem, design, _doe.DoeSettings(samples=2 * N))
    assert _doe.Study.open(out, grown)[0].meta["samples"] == 2 * N
    lhs = tmp_path / "lhs"
    _doe.Study.open(lhs, _meta(config, problem, design, method="lhs"))
    bigger = _doe.study_meta(config, problem, design, _doe.DoeSettings(samples=20, method="lhs"))
    with pytest.raises(ConfigError, match="cannot be resized"):
        _doe.Study.open(lhs, bigger)
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match="no study.json"):
        _doe.Study.open(other, _meta(config, problem, design))
    assert (other / "notes.txt").read_text() == "mine"


@pytest.mark.slow
def test_parquet_chunks_and_curves(config, setup, tmp_path):
    pytest.importorskip("pyarrow")  # in the test extra; skipped only outside it
    from jaxsusp.cli.doe import run_study

    _, design, problem, ev = setup
    meta = _meta(config, problem, design, format="parquet", curves=True)
    study, _ = _doe.Study.open(tmp_path / "pq", meta)
    z = _doe.unit_samples("sobol", problem.n, N, 0)
    run_study(study, problem, design, ev, z)
    table = study.merge(meta["columns"])
    assert (tmp_path / "pq" / "results.parquet").is_file()
    assert [r["sample"] for r in table] == list(range(N))
    with np.load(tmp_path / "pq" / "curves.npz") as d:
        toe = d["left/toe_deg"]
        assert toe.shape == (N, len(problem.cases), problem.P)
        assert list(d["input/travel"]) == [-35.0, 0.0, 35.0]
        np.testing.assert_array_equal(d["sample"], np.arange(N))
    # The curves hold what the rows summarise: r_k over the travel case of sample 4.
    with np.load(tmp_path / "pq" / "curves.npz") as d:
        rk = d["left/r_k_mm"][4, 0]
        rk_r = d["right/r_k_mm"][4, 0]
    lab = _doe.target_labels(problem)[0]
    margin = min(np.minimum(rk - 5.0, 25.0 - rk).min(), np.minimum(rk_r - 5.0, 25.0 - rk_r).min())
    assert table[4][f"margin:{lab}"] == pytest.approx(margin, rel=1e-9)


@pytest.mark.slow
def test_cli_runs_resumes_and_refuses(config, setup, tmp_path, monkeypatch, capsys):
    from jaxsusp.cli import doe as cli

    out = tmp_path / "cli"
    argv = [str(config), "--samples", str(N), "--batch", str(PER_DEVICE), "--out", str(out)]
    argv += ["--curves"]  # the fixture's compilation
    before = config.read_bytes()
    real = cli.Progress.__call__

    def ctrl_c(self, done, failed, seconds):  # the user presses Ctrl-C after the first batch
        real(self, done, failed, seconds)
        raise KeyboardInterrupt

    monkeypatch.setattr(cli.Progress, "__call__", ctrl_c)
    assert cli.main(argv) == 130
    err = capsys.readouterr().err
    assert "interrupted: 8 of 12 samples are written" in err and "same command" in err
    with open(out / "results.csv") as fh:
        assert [int(r["sample"]) for r in csv.DictReader(fh)] == list(range(8))
    monkeypatch.setattr(cli.Progress, "__call__", real)
    assert cli.main(argv) == 0
    text = capsys.readouterr().out
    assert "resuming: 8 of 12 samples already written" in text and "(4 new)" in text
    with open(out / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [int(r["sample"]) for r in rows] == list(range(N))
    assert all(r["status"] == "ok" for r in rows)
    for name in ("summary.md", "margins.png", "correlation.png", "study.json", "curves.npz"):
        assert (out / name).is_file(), name
    assert (out / "best.png").stat().st_size > 10_000  # the best samples' geometries
    meta = json.loads((out / "study.json").read_text())
    assert meta["method"] == "sobol" and meta["samples"] == N
    summary = (out / "summary.md").read_text()
    assert "12 of 12 samples done" in summary and "| target |" in summary
    assert config.read_bytes() == before  # the input is never touched
    # The same folder with another seed: refused in one line, nothing changed.
    assert cli.main(argv + ["--seed", "5"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "another seed" in err and len(err.splitlines()) == 1
    assert json.loads((out / "study.json").read_text()) == meta


@pytest.mark.slow
def test_two_processes_write_the_rows_of_one(config, setup, tmp_path):
    """``jax.distributed``: two DOE processes with two CPU devices each (four in the mesh,
    gloo collectives), as the DOE guide's worked example runs them, write exactly the rows of
    the same study run here in one process on four devices. Process 1 has no output folder
    of its own: process 0 gathers and writes."""
    import socket

    from jaxsusp.cli import doe as cli

    one = tmp_path / "one"
    argv = [str(config), "--samples", str(N), "--batch", str(PER_DEVICE), "--curves"]
    assert cli.main([*argv, "--out", str(one)]) == 0
    with socket.socket() as sock:  # a free port for the coordinator
        sock.bind(("localhost", 0))
        port = sock.getsockname()[1]
    env = {**os.environ, **COLD}
    env["XLA_FLAGS"] = " ".join(
        f for f in env.get("XLA_FLAGS", "").split() if "device_count" not in f
    )
    two = tmp_path / "two"
    cmd = [sys.executable, "-m", "jaxsusp.doe", *argv, "--cpu-devices", "2", "--out", str(two)]
    cmd += ["--coordinator", f"localhost:{port}", "--num-processes", "2", "--process-id"]
    # Output to files, not pipes: a process blocked on a full pipe would stall the other one
    # in the collectives while this test waits on it.
    logs = [(tmp_path / f"p{i}.out", tmp_path / f"p{i}.err") for i in (1, 0)]
    procs = []
    try:
        for i, (out, err) in zip((1, 0), logs):
            with open(out, "w") as fo, open(err, "w") as fe:
                procs.append(
                    subprocess.Popen([*cmd, str(i)], env=env, cwd=tmp_path, stdout=fo, stderr=fe)
                )
        for p in procs:
            p.wait(timeout=900)
    finally:
        for p in procs:
            p.kill()
    for p, (_, err) in zip(procs, logs):
        assert p.returncode == 0, err.read_text()[-2000:]
    out0 = logs[1][0].read_text()  # process 0's
    assert "on 4 cpu device(s) in 2 processes" in out0, out0
    assert (one / "results.csv").read_text() == (two / "results.csv").read_text()
    a, b = np.load(one / "curves.npz"), np.load(two / "curves.npz")
    assert sorted(a) == sorted(b)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])


def test_cli_bad_input_is_one_line(config, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(config.read_text() + '\n[doe]\nsamples = 64\nmethod = "halton"\n')
    env = {**os.environ, **COLD}
    for args, expect in (
        ([str(bad)], "[doe] method: expected one of 'sobol', 'lhs', 'random'"),
        ([str(config), "--samples", "0", "--cpu-devices", "3"], "--samples must be >= 1"),
        ([str(tmp_path / "missing.toml")], "no such file"),
    ):
        r = subprocess.run(
            [sys.executable, "-m", "jaxsusp.doe", *args],
            capture_output=True,
            text=True,
            cwd=tmp_path,
            env=env,
        )
        assert r.returncode == 2, r.stderr
        assert r.stderr.startswith("error: ") and len(r.stderr.strip().splitlines()) == 1
        assert expect in r.stderr, r.stderr


def test_rank_correlation_is_spearman():
    from scipy.stats import spearmanr

    from jaxsusp._plots import rank_correlation

    rng = np.random.default_rng(2)
    x = rng.normal(size=50)
    table = [
        {"a": float(a), "b": float(a**3 + 0.5 * rng.normal()), "c": 1.0, "d": float(-a)} for a in x
    ]
    table[3]["b"] = math.nan  # rows with a NaN are left out of that pair
    rho = rank_correlation(table, ["a", "c"], ["b", "d"])
    keep = [r for r in table if math.isfinite(r["b"])]
    ref = spearmanr([r["a"] for r in keep], [r["b"] for r in keep]).statistic
    assert rho[0, 0] == pytest.approx(ref, rel=1e-12)
    assert rho[1, 0] == pytest.approx(-1.0)
    assert np.isnan(rho[0, 1]) and np.isnan(rho[1, 1])  # a constant column has none
