"""The optimiser: gradients against finite differences, a known optimum, bounds, resume, CLI.

All tests share one problem on the double wishbone (two 3-step load cases swept together, eight
design variables of every kind, twelve value targets): target numbers are data, so a single
compilation of the objective and its gradient serves every test here (and, through the
persistent cache, the CLI runs in subprocesses).
"""

import os
import subprocess
import sys

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxsusp
from conftest import COLD, CONFIGS
from jaxsusp._objective import load_problem
from jaxsusp._optimize import Optimizer, Settings, load_checkpoint, save_checkpoint

OPTIMIZE = """
[optimize]
method = "lbfgs"
iterations = 60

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
axis = "x"
range = [-10.0, 10.0]

[[optimize.variable]]
hardpoint = "uca_outer"
axis = "y"
range = [-10.0, 10.0]

[[optimize.variable]]
hardpoint = "tierod_outer"
axis = "z"
range = [-8.0, 8.0]
split = true

[[optimize.variable]]
rate = "bushings.lca_front.stiffness.x"
range = [0.5, 2.0]

[[optimize.variable]]
rate = "bushings.lca_rear.stiffness.x"
range = [0.5, 2.0]

[[optimize.variable]]
rate = "spring.rate"
bounds = [60.0, 150.0]

[[optimize.variable]]
curve = "steering.boost"
range = [0.5, 2.0]
"""

# (value, load case, side, input value, scale): one target each, at a single step.
TARGETS = [
    ("n_k_mm", "travel", "left", 0.0, 1.0),
    ("r_k_mm", "travel", "left", 0.0, 1.0),
    ("toe_deg", "travel", "left", 35.0, 0.01),
    ("toe_deg", "travel", "right", 35.0, 0.01),
    ("toe_deg", "travel", "left", -35.0, 0.01),
    ("toe_deg", "travel", "right", -35.0, 0.01),
    ("wheel_rate_N_per_mm", "travel", "left", 0.0, 1.0),
    ("wheel_rate_N_per_mm", "travel", "left", 35.0, 1.0),
    ("r_e_mm", "brake", "left", 4000.0, 1.0),
    ("n_e_mm", "brake", "left", 4000.0, 1.0),
    ("c66_deg_per_kNm", "brake", "left", 0.0, 0.01),
    ("toe_deg", "brake", "left", 4000.0, 0.01),
]


def config_text() -> str:
    text = (CONFIGS / "double_wishbone.toml").read_text() + OPTIMIZE
    for key, case, side, at, scale in TARGETS:
        text += (
            f'\n[[optimize.target]]\nvalue = "{key}"\nloadcase = "{case}"\nside = "{side}"\n'
            f"target = 0.0\nrange = [{at}, {at}]\nscale = {scale}\n"
        )
    return text


@pytest.fixture(scope="module")
def problem_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("opt") / "dw_opt.toml"
    path.write_text(config_text())
    return path


@pytest.fixture(scope="module")
def setup(problem_file):
    cfg, model, design, problem, settings = load_problem(problem_file)
    z0 = np.asarray(design.to_z(jnp.asarray(design.x0)))
    # The known optimum: a design away from the initial one, inside the bounds.
    z_ref = np.clip(z0 + np.array([0.2, -0.25, 0.2, -0.15, 0.2, -0.2, 0.15, 0.2]), 0.05, 0.95)
    (_, aux), _ = problem.value_and_grad(z_ref)
    params = dict(problem.params)
    params["target"] = np.array(
        [float(np.asarray(v)[np.asarray(m)][0, 0]) for v, m in zip(aux["values"], problem.masks)]
    )
    problem = problem.with_params(params)
    return design, problem, settings, z0, z_ref


@pytest.mark.slow
def test_problem_has_every_kind_of_variable(setup):
    design, problem, _, z0, _ = setup
    kinds = [v.kind for v in design.variables]
    assert kinds.count("hardpoint") == 4 and kinds.count("rate") == 3 and kinds.count("curve") == 1
    assert [v.sides for v in design.variables[2:4]] == [("L",), ("R",)]  # split
    assert len(problem.cases) == 2 and problem.P == 3
    # The two cases solved in one scan give what each gives on its own.
    (_, aux), _ = problem.value_and_grad(z0)
    model = design.apply(jnp.asarray(design.x0))
    for i, case in enumerate(problem.cases):
        res = jaxsusp.run(model, case)
        for t, v, k in zip(problem.targets, aux["values"], problem.case_index):
            if k == i:
                ref = np.stack([np.asarray(res.values[s][t.terms[0][2]]) for s in t.sides], -1)
                np.testing.assert_allclose(np.asarray(v)[: case.n], ref, rtol=1e-9, atol=1e-9)


@pytest.mark.slow
def test_objective_has_no_host_callbacks(setup):
    """The objective and its gradient trace without host callbacks (equinox's runtime errors
    are one; a sweep that fails gives an infinite objective instead), so the compiled
    gradient can be stored in the persistent compilation cache, and the problem's arrays are
    inputs of the traced function, not constants (an equinox Module under filter_jit)."""
    from jaxsusp._objective import _objective

    design, problem, *_ = setup
    z = design.to_z(jnp.asarray(design.x0))

    def f(problem, z):
        return jax.value_and_grad(lambda z: _objective(problem, z, problem.params), has_aux=True)(z)

    closed = jax.make_jaxpr(lambda z: f(problem, z))(z)
    assert "callback" not in str(closed)
    data, static = eqx.partition(problem, eqx.is_array)
    jaxpr = jax.make_jaxpr(lambda d, z: f(eqx.combine(d, static), z))(data, z)
    n_data = len(jax.tree_util.tree_leaves(data))
    assert len(jaxpr.jaxpr.invars) == n_data + 1 and n_data > 50
    # What is baked in as constants when the problem is data: nothing of the model's size.
    assert sum(np.size(c) for c in jaxpr.consts) < sum(np.size(c) for c in closed.consts)


@pytest.mark.slow
def test_gradient_matches_central_differences(setup):
    design, problem, _, z0, _ = setup
    (f0, aux), g = problem.value_and_grad(z0)
    g = np.asarray(g)
    assert bool(aux["ok"]) and float(f0) > 1.0
    h = 1e-5
    for i, v in enumerate(design.variables):
        e = np.zeros_like(z0)
        e[i] = h
        fp = float(problem.value_and_grad(z0 + e)[0][0])
        fm = float(problem.value_and_grad(z0 - e)[0][0])
        fd = (fp - fm) / (2 * h)
        assert abs(g[i] - fd) <= 1e-4 * max(abs(fd), 1e-3 * np.max(np.abs(g))), (v.name, g[i], fd)
    # Not vacuous: every variable moves the objective.
    assert np.all(np.abs(g) > 1e-6 * np.max(np.abs(g)))


@pytest.mark.slow
def test_every_value_gradient_matches_central_differences(setup):
    """d value / d variable for each of the twelve targets' values (r_k, n_k, toe, wheel rate,
    r_e, n_e, c6,6 at their steps), isolated by giving one target all the weight, by reverse
    mode through both sweeps (implicit adjoint at every step, the jacfwd that forms C),
    against central differences of the values themselves."""
    design, problem, _, z0, _ = setup
    (_, aux0), _ = problem.value_and_grad(z0)
    v0 = np.array(
        [float(np.asarray(v)[np.asarray(m)][0, 0]) for v, m in zip(aux0["values"], problem.masks)]
    )
    nt, n = len(problem.targets), problem.n
    J = np.zeros((nt, n))
    for i in range(nt):
        params = dict(problem.params)
        params["weight"] = np.eye(nt)[i]
        params["target"] = v0 - np.asarray(problem.params["scale"])  # v - t = scale
        (_, _), g = problem.value_and_grad(z0, params)
        J[i] = np.asarray(g) * float(problem.params["scale"][i]) / 2.0
    h = 1e-5
    FD = np.zeros((nt, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        vals = []
        for zz in (z0 + e, z0 - e):
            (_, aux), _ = problem.value_and_grad(zz)
            vals.append(
                [
                    float(np.asarray(v)[np.asarray(m)][0, 0])
                    for v, m in zip(aux["values"], problem.masks)
                ]
            )
        FD[:, j] = (np.array(vals[0]) - np.array(vals[1])) / (2 * h)
    for i, t in enumerate(problem.targets):
        scale = np.max(np.abs(FD[i]))
        assert scale > 0, t.label
        for j, v in enumerate(design.variables):
            assert abs(J[i, j] - FD[i, j]) <= 1e-5 * scale + 1e-9, (
                t.label,
                v.name,
                J[i, j],
                FD[i, j],
            )
    # Not vacuous: hardpoints move r_k / n_k, rates move the elastic values.
    assert np.max(np.abs(J[0:2, 0:2])) > 0.1 and np.max(np.abs(J[8:11, 4:6])) > 1e-3


@pytest.mark.slow
def test_converges_to_the_known_optimum_within_bounds(setup):
    design, problem, settings, z0, z_ref = setup
    opt = Optimizer(problem, settings)
    state = opt.run()
    assert state["status"].startswith("converged"), state["status"]
    assert state["f"] < 1e-10
    x = np.asarray(design.from_z(jnp.asarray(state["z"])))
    x_ref = np.asarray(design.from_z(jnp.asarray(z_ref)))
    for v, a, b in zip(design.variables, x, x_ref):
        assert abs(a - b) <= 2e-3 * (v.hi - v.lo), (v.name, a, b)
    # Bounds hold at every iterate (history records each accepted design).
    for row in state["history"]:
        for v in design.variables:
            val = row[f"x:{v.name} [{v.unit}]"]
            assert v.lo - 1e-9 <= val <= v.hi + 1e-9, (row["iteration"], v.name, val)
    f = [row["objective"] for row in state["history"]]
    assert all(b <= a for a, b in zip(f, f[1:]))  # L-BFGS with Armijo steps is monotone


@pytest.mark.slow
def test_bounds_are_active_when_the_optimum_lies_outside(setup):
    design, problem, settings, z0, _ = setup
    params = dict(problem.params)
    params["target"] = np.asarray(params["target"]).copy()
    params["target"][6] = 500.0  # a wheel rate no spring within its bounds reaches
    from jaxsusp._optimize import Optimizer as Opt

    class P:
        design = problem.design
        targets, masks, constraint_names = problem.targets, problem.masks, problem.constraint_names

        @staticmethod
        def value_and_grad(z):
            return problem.value_and_grad(z, params)

    opt = Opt(P, Settings(method="adam", iterations=6, learning_rate=0.2))
    state = opt.run()
    k = [v.name for v in design.variables].index("spring.rate")
    zs = [
        np.asarray(
            design.to_z(jnp.asarray([row[f"x:{v.name} [{v.unit}]"] for v in design.variables]))
        )
        for row in state["history"]
    ]
    assert np.all((np.array(zs) >= -1e-12) & (np.array(zs) <= 1 + 1e-12))
    assert abs(state["z"][k] - 1.0) < 1e-12  # pressed against its upper bound


@pytest.mark.slow
def test_interrupted_and_resumed_run_ends_where_an_uninterrupted_one_does(setup, tmp_path):
    _, problem, _, _, _ = setup
    settings = Settings(iterations=4, checkpoint_every=1)
    straight = Optimizer(problem, settings).run()

    def interrupt(state):
        if state["iteration"] == 2:
            raise KeyboardInterrupt

    ckpt = tmp_path / "checkpoint.pkl"
    cut = Optimizer(problem, settings).run(
        callback=interrupt, checkpoint=lambda s: save_checkpoint(s, ckpt, "d")
    )
    assert cut["status"] == "interrupted" and cut["iteration"] == 2
    state = {**load_checkpoint(ckpt, "d"), "status": "running"}
    with pytest.raises(ValueError, match="different config"):
        load_checkpoint(ckpt, "other")
    resumed = Optimizer(problem, settings).run(state)
    assert resumed["iteration"] == straight["iteration"] == 4
    np.testing.assert_array_equal(resumed["z"], straight["z"])
    assert resumed["f"] == straight["f"]
    assert [r["objective"] for r in resumed["history"]] == [
        r["objective"] for r in straight["history"]
    ]


@pytest.mark.slow
def test_cli_ctrl_c_writes_the_best_design_and_resume_finishes(
    problem_file, tmp_path, setup, monkeypatch, capsys
):
    from jaxsusp.cli import optimize as cli

    out = tmp_path / "out"
    argv = [str(problem_file), "--out", str(out)]
    before = problem_file.read_bytes()
    real = cli.Progress.__call__

    def ctrl_c(self, state):  # the user presses Ctrl-C after the second iteration
        real(self, state)
        if state["iteration"] == 2:
            raise KeyboardInterrupt  # what Python's SIGINT handler raises

    monkeypatch.setattr(cli.Progress, "__call__", ctrl_c)
    assert cli.main(argv + ["--iterations", "40"]) == 130
    err = capsys.readouterr().err
    assert "interrupted at iteration 2" in err and "--resume" in err
    for name in ("dw_opt_optimized.toml", "history.csv", "summary.md", "checkpoint.pkl"):
        assert (out / name).is_file(), name
    assert len((out / "history.csv").read_text().strip().splitlines()) == 1 + 3
    assert problem_file.read_bytes() == before  # the input is never touched
    monkeypatch.setattr(cli.Progress, "__call__", real)
    # A second run into the same folder without --resume is refused, in one line.
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "already holds results" in err and len(err.strip().splitlines()) == 1
    assert cli.main(argv + ["--resume", "--iterations", "4"]) in (0, 1)
    assert "resuming at iteration 2" in capsys.readouterr().out
    rows = (out / "history.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 5  # header, iterations 0..4
    assert "objective" in rows[0] and "worst_violation" in rows[0] and "grad_norm" in rows[0]
    summary = (out / "summary.md").read_text()
    assert "| target |" in summary and "met after" in summary
    # The initial and the best design overlaid, beside the target plots.
    for name in ("targets.png", "axle.png"):
        assert (out / name).stat().st_size > 10_000, name
    # The written design loads, and equals the optimiser's model at the best iterate.
    m = jaxsusp.load(out / "dw_opt_optimized.toml")
    design = setup[0]
    state = load_checkpoint(out / "checkpoint.pkl", _digest(problem_file))
    assert state["iteration"] == 4
    ref = design.apply(jnp.asarray(design.rounded(design.from_z(state["best"]["z"]))))
    for k in ref.points:
        np.testing.assert_allclose(m.points[k], ref.points[k], atol=1e-12)
    # The Quick start's command run twice (no --out): the second run writes beside the
    # first, says where, and changes nothing of the first.
    monkeypatch.chdir(tmp_path)
    argv = [str(problem_file), "--iterations", "1", "--no-plots"]
    assert cli.main(argv) in (0, 1)
    first = tmp_path / "optimize" / problem_file.stem
    files = {f: f.read_bytes() for f in first.iterdir()}
    capsys.readouterr()
    assert cli.main(argv) in (0, 1)
    said = capsys.readouterr().out
    rel = f"optimize/{problem_file.stem}"
    assert f"{rel} holds an earlier run; this one writes to {rel}-2/" in said, said
    assert {f: f.read_bytes() for f in first.iterdir()} == files
    assert (first.parent / f"{problem_file.stem}-2" / "summary.md").is_file()


def test_cli_bad_config_is_one_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(config_text().replace('hardpoint = "uca_outer"', 'hardpoint = "uca_outr"'))
    r = subprocess.run(
        [sys.executable, "-m", "jaxsusp.optimize", str(path)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={**os.environ, **COLD},
    )
    assert r.returncode == 2
    assert r.stderr.startswith("error: ") and len(r.stderr.strip().splitlines()) == 1
    assert "uca_outr" in r.stderr and "did you mean 'uca_outer'" in r.stderr


def _digest(path):
    import hashlib

    return hashlib.sha256(path.read_bytes()).hexdigest() + ":lbfgs"
