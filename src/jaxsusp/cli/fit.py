"""``python -m jaxsusp.fit CONFIG DATA``: fit rates and hardpoints to measured K&C rig data.

`CONFIG` is an axle config with a ``[fit]`` section (the parameters, as ``[[fit.variable]]``
tables like the optimiser's, optional ``[[fit.box]]`` tolerance boxes and the solver's
settings); `DATA` is a mapping file (or a folder holding ``knc.toml``) that names the rig's
CSV files, their channels and units (see ``docs/guides/fitting.md``). Writes into
``--out DIR`` (default ``fit/<config name>``, ``-2``, ``-3``, ... after earlier runs):

- ``<name>_fitted.toml``: the config with the fitted values (loadable; the input untouched);
- ``summary.md``: each parameter's value, standard error and 95 % interval, the correlation
  matrix, what the data cannot determine, per-channel RMS before and after;
- ``parameters.csv``, ``channels.csv``, ``history.csv``, ``fit.json``;
- ``fit.png``: measured against the model before and after, one panel per channel;
- ``checkpoint.pkl``: after every accepted step; ``--resume`` continues from it.

``--simulate`` runs the tests of `DATA` on `CONFIG` instead (each at its ``simulate`` steps)
and writes the rig's CSV files and a copy of the mapping into ``--out``, with Gaussian noise
of each channel's sigma (``--seed``; ``--no-noise`` for none): a synthetic data set, or a
check of what a test plan can identify before the car is on the rig.

Exit codes: 0 converged; 1 the fit stopped before converging (iteration limit, stalled);
2 bad input (one-line message); 130 interrupted.
"""

from __future__ import annotations

import argparse
import csv
import datetime
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from jaxsusp._files import replacing, sha256, write_json, write_text
from jaxsusp.cli._common import (
    INTERRUPTED,
    NOT_MET,
    OK,
    Bar,
    error,
    in_worker,
    run_command,
    start,
    table_md,
    ticking,
)


def _parser():
    p = argparse.ArgumentParser(
        prog="python -m jaxsusp.fit",
        description="Fit the [fit] parameters of an axle config (rates, curve scales, "
        "hardpoints) to measured K&C rig data, with standard errors and what the data "
        "cannot determine.",
    )
    p.add_argument("config", help="axle config (TOML) with a [fit] section")
    p.add_argument("data", help="mapping file of the rig's tests (TOML), or its folder")
    p.add_argument("--out", type=Path, default=None, help="output folder (default fit/<name>)")
    p.add_argument("--resume", action="store_true", help="continue from --out's checkpoint")
    p.add_argument("--iterations", type=int, default=None, help="override [fit] iterations")
    p.add_argument("--no-plots", action="store_true", help="do not write fit.png")
    p.add_argument(
        "--simulate",
        action="store_true",
        help="write the tests of DATA as run on CONFIG (synthetic rig data) into --out",
    )
    p.add_argument("--seed", type=int, default=0, help="noise seed of --simulate (default 0)")
    p.add_argument("--no-noise", action="store_true", help="--simulate without noise")
    return p


# --------------------------------------------------------------------------- CSV files


def write_test_csvs(kc, tables: dict, out: Path, note: str = "", force: bool = False):
    """Each test's columns (``{test: {column: values}}``) as the CSV its mapping names."""
    for t in kc.tests:
        path = out / t.file
        if path.exists() and not force:
            raise FileExistsError(f"{path}: exists; not overwritten")
        path.parent.mkdir(parents=True, exist_ok=True)
        cols = tables[t.name]
        names = list(cols)
        with replacing(path) as fh:
            if note:
                fh.write(f"# {note}\n")
            w = csv.writer(fh)
            w.writerow(names)
            for i in range(len(cols[names[0]])):
                w.writerow([f"{float(cols[c][i]):.10g}" for c in names])


def _simulate(args) -> int:
    import jaxsusp
    from jaxsusp._fit import simulate
    from jaxsusp._kcdata import read_mapping

    if args.out is None:
        return error("--simulate needs --out DIR (where the CSV files and the mapping go)")
    try:
        model = jaxsusp.load(args.config)
        kc = read_mapping(args.data, model.steered, read_files=False)
    except jaxsusp.ConfigError as exc:
        return error(f"{exc}")
    from jaxsusp.cli._paths import check_out_dir

    if (msg := check_out_dir(args.out)) is not None:
        return error(msg)
    mapping = Path(kc.file)
    targets = [args.out / mapping.name] + [args.out / t.file for t in kc.tests]
    root = args.out.resolve()
    for t in kc.tests:
        if not (args.out / t.file).resolve().is_relative_to(root):
            return error(
                f"{kc.file}: [[test]] '{t.name}' file {t.file!r} lies outside --out "
                f"{args.out}; --simulate writes only inside it"
            )
    clash = [str(p) for p in targets if p.exists()]
    if clash:
        return error(f"{clash[0]} exists; --simulate writes only new files (choose another --out)")
    seed = None if args.no_noise else args.seed
    with ticking(f"running {len(kc.tests)} tests on {args.config}"):
        try:
            tables = in_worker(lambda: simulate(model, kc, seed=seed))
        except jaxsusp.EquilibriumError as exc:
            return error(f"{args.config}: {exc}")
    args.out.mkdir(parents=True, exist_ok=True)
    noise = "no noise" if seed is None else f"Gaussian noise of each channel's sigma, seed {seed}"
    note = f"simulated by python -m jaxsusp.fit --simulate from {args.config}; {noise}"
    write_test_csvs(kc, tables, args.out, note=note)
    shutil.copyfile(mapping, args.out / mapping.name)
    print(f"wrote {len(kc.tests)} test files and {mapping.name} to {args.out}/ ({noise})")
    return OK


# --------------------------------------------------------------------------- reports


def _fmt(v: float, digits: int = 5) -> str:
    if not np.isfinite(v):
        return "-"
    return f"{v:.{digits}g}"


def parameter_rows(design, analysis, z0) -> list:
    import jax.numpy as jnp

    x0 = np.asarray(design.from_z(jnp.asarray(z0)))
    rows = []
    a = analysis
    for i, v in enumerate(design.variables):
        ok = np.isfinite(a.se[i])
        rows.append(
            {
                "parameter": v.name,
                "unit": v.unit,
                "initial": _fmt(x0[i], 7),
                "fitted": _fmt(a.x[i], 7),
                "change": (
                    f"{a.x[i] - x0[i]:+.4f}"
                    if not v.log
                    else f"{100 * (a.x[i] / x0[i] - 1):+.2f} %"
                ),
                "std. error": _fmt(a.se[i], 3) if ok else "-",
                "95 % interval": f"[{_fmt(a.lo95[i])}, {_fmt(a.hi95[i])}]" if ok else "-",
                "bounds": f"[{v.lo:g}, {v.hi:g}]",
                "status": a.status[i],
            }
        )
    return rows


def channel_rows(problem, analysis) -> list:
    from jaxsusp._outputs import BY_KEY

    rows = []
    tests = [c.name for c in problem.cases]
    for (k, ch, n), (b, a), w in zip(problem.channels, analysis.rms, problem.inv_sigma):
        sigma = 1.0 / float(w)
        rows.append(
            {
                "test": tests[k],
                "column": ch.column,
                "output": ch.output + (f" ({ch.side})" if ch.side else ""),
                "unit": BY_KEY[ch.output].unit,
                "points": n,
                "sigma": _fmt(sigma, 3) + ("" if ch.sigma is not None else " (1 % of range)"),
                "RMS before": _fmt(b, 3),
                "RMS after": _fmt(a, 3),
                "RMS after / sigma": _fmt(a / sigma, 3),
            }
        )
    return rows


def _write_rows(path: Path, rows: list):
    from jaxsusp.cli.optimize import _write_csv_rows

    _write_csv_rows(path, rows, digits=12)


def _corr_md(names, corr) -> str:
    short = [f"p{i + 1}" for i in range(len(names))]
    rows = []
    for i, n in enumerate(names):
        row = {"": f"p{i + 1} {n}"}
        for j, s in enumerate(short):
            c = corr[i, j]
            row[s] = "-" if not np.isfinite(c) else f"{c:+.2f}"
        rows.append(row)
    return table_md(rows)


def write_outputs(args, out: Path, fitter, kc, state, analysis, before, plots: bool) -> str:
    problem, design = fitter.problem, fitter.problem.design
    a = analysis
    stem = Path(args.config).stem
    n_iter = max(state["iteration"], 1)
    per_iter = state["elapsed_s"] / n_iter
    header = (
        f"Fitted by python -m jaxsusp.fit from {args.config} to {args.data} "
        f"on {datetime.date.today().isoformat()}.\n"
        f"{state['iteration']} iterations ({state['status']}); chi^2 / dof = "
        f"{a.chi2 / max(a.dof, 1):.4g}. See summary.md beside this file for the standard "
        "errors.\nThe input's comments are not carried over; see the input for them."
    )
    design.write(a.x, out / f"{stem}_fitted.toml", header=header)
    prows = parameter_rows(design, a, state["initial"]["z"])
    crows = channel_rows(problem, a)
    _write_rows(out / "parameters.csv", prows)
    _write_rows(out / "channels.csv", crows)
    _write_rows(out / "history.csv", state["history"])
    write_json(
        out / "fit.json",
        {
            "config": str(args.config),
            "data": str(args.data),
            "status": state["status"],
            "iterations": state["iteration"],
            "seconds_per_iteration": per_iter,
            "parameters": a.names,
            "units": a.units,
            "value": a.x.tolist(),
            "std_error": [float(s) if np.isfinite(s) else None for s in a.se],
            "lower_95": [float(s) if np.isfinite(s) else None for s in a.lo95],
            "upper_95": [float(s) if np.isfinite(s) else None for s in a.hi95],
            "status_per_parameter": a.status,
            "correlation": [[float(c) if np.isfinite(c) else None for c in r] for r in a.corr],
            "chi2": a.chi2,
            "dof": a.dof,
            "covariance_scale": a.scale2,
            "relative_singular_values": a.singular.tolist(),
            "undetermined": [
                {"singular_value": s, "combination": [[c, n] for c, n in combo]}
                for s, combo in a.undetermined
            ],
        },
    )
    bad = [(r["parameter"], r["status"]) for r in prows if r["status"] != "determined"]
    und = []
    for i, st in enumerate(a.status):
        if st == "not sensitive":
            und.append(
                f"- **{a.names[i]}**: no test is sensitive to it (moving it across its bounds "
                f"changes the weighted residuals by less than {fitter.settings.undetermined_tol:g}"
                " sigma): its value is the initial one, not a result."
            )
    for s, combo in a.undetermined:
        terms = " ".join(f"{c:+.3f}·{n}" for c, n in combo)
        und.append(
            f"- the combination {terms} (relative singular value {s:.2g}): moving the "
            "parameters along it (each in its own unit; rates as log) leaves the data "
            "unchanged, so none of them is determined on its own."
        )
    sigma_note = (
        "the stated sigmas taken as exact"
        if fitter.settings.absolute_sigma
        else f"scaled by chi²/dof = {a.scale2:.4g}"
    )
    md = [
        f"# Fit of {args.config} to {args.data}",
        "",
        f"Status: {state['status']}. {state['iteration']} iterations, "
        f"{per_iter:.2f} s per iteration"
        + (
            f" (compiling the step took {state['compile_s']:.0f} s more)"
            if "compile_s" in state
            else ""
        )
        + f", {len(problem.cases)} tests, "
        f"{problem.n_data} measured points, {problem.n} parameters, {problem.n_offsets} fitted "
        f"channel offsets; chi² {state['initial']['cost'] * 2:.6g} -> {a.chi2:.6g}, "
        f"{a.dof} degrees of freedom, chi²/dof = {a.chi2 / max(a.dof, 1):.4g}. Loss: "
        f"{fitter.settings.loss}.",
        "",
        "## Parameters",
        "",
        "Standard errors and 95 % intervals from the Gauss-Newton covariance at the fit "
        f"({sigma_note}); rates and curve scales are fitted in log space, so their intervals "
        "are log-normal (not symmetric) and their standard error is value × that of the log.",
        "",
        table_md(prows),
        "",
        "## What the data cannot determine",
        "",
        "\n".join(und) if und else "Every parameter is determined by these tests.",
        "",
        "Also flagged in the table: "
        + (
            ", ".join(f"{n} ({s})" for n, s in bad)
            if bad
            else "none (every parameter determined, inside its bounds)."
        ),
        "",
        "## Correlation matrix",
        "",
        _corr_md(a.names, a.corr),
        "",
        "## Channels (RMS of measured minus model, in the output's unit)",
        "",
        table_md(crows),
        "",
    ]
    write_text(out / "summary.md", "\n".join(md))
    if plots:
        import matplotlib.pyplot as plt

        from jaxsusp._files import save_figure
        from jaxsusp._plots import fit_figure

        fig = fit_figure(problem, kc, before, state["aux"]["values"], f"{args.config}")
        save_figure(fig, out / "fit.png", dpi=100)
        plt.close(fig)
    from jaxsusp.cli.optimize import table_text

    print("\nParameters:")
    print(table_text(prows))
    if und:
        print("\nNot determined by these tests:")
        print("\n".join(und))
    print(f"\nchi²/dof = {a.chi2 / max(a.dof, 1):.4g} ({state['status']}); see {out}/summary.md")
    return state["status"]


# --------------------------------------------------------------------------- main


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    start()
    import jaxsusp

    if args.simulate:
        return _simulate(args)
    from jaxsusp._fit import Fitter, analyse, load_checkpoint, load_fit, save_checkpoint

    override = {}
    if args.iterations is not None:
        if args.iterations < 0:
            return error("--iterations must be >= 0")
        override["iterations"] = args.iterations
    try:
        cfg, design, kc, problem, settings = load_fit(args.config, args.data, override)
    except jaxsusp.ConfigError as exc:
        return error(f"{exc}")
    if args.resume and (out_ := args.out) is not None and (out_ / "checkpoint.pkl").is_file():
        try:  # before the minutes of compiling
            load_checkpoint(out_ / "checkpoint.pkl", _digest(args.config, kc))
        except (ValueError, OSError, EOFError) as exc:
            return error(f"{out_ / 'checkpoint.pkl'}: {exc}")
    from jaxsusp.cli.optimize import _default_out

    out = args.out if args.out is not None else _default_out(args.config, args.resume, "fit")
    from jaxsusp.cli._paths import check_out_dir

    if (msg := check_out_dir(out)) is not None:
        return error(msg)
    ckpt = out / "checkpoint.pkl"
    if args.resume and not ckpt.is_file():
        return error(f"{out}: no checkpoint.pkl to resume from")
    if not args.resume and out.is_dir() and any(out.iterdir()):
        return error(f"{out} already holds results; pass --resume, or choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    digest = _digest(args.config, kc)
    fitter = Fitter(problem, settings)
    print(
        f"{args.config}: {problem.n} parameters, {len(kc.tests)} tests "
        f"({', '.join(t.name for t in kc.tests)}), {problem.n_data} measured points; "
        f"Levenberg-Marquardt, up to {settings.iterations} iterations -> {out}/",
        flush=True,
    )
    t0 = time.perf_counter()
    with ticking("tracing and compiling the tests' sweeps (cached)"):
        try:
            initial = in_worker(fitter.start)
        except KeyboardInterrupt:
            print("\ninterrupted before the first iteration; nothing written", file=sys.stderr)
            return INTERRUPTED
        except jaxsusp.ConfigError as exc:
            return error(f"{kc.file}: {exc}")
    if not bool(initial["aux"]["ok"]):
        return error(
            f"{args.config}: the initial design does not assemble in every step of the tests "
            f"of {kc.file}; run python -m jaxsusp.sweep on it to see why"
        )
    before = initial["aux"]["values"]
    if args.resume:
        try:
            state = load_checkpoint(ckpt, digest)
        except (ValueError, OSError, EOFError) as exc:
            return error(f"{ckpt}: {exc}")
        if state["status"] == "converged":
            print(f"the run in {out} has converged; writing its results again")
        else:
            state = {**state, "status": "running"}
            print(f"resuming at iteration {state['iteration']} (chi² {2 * state['cost']:.6g})")
        state = {**state, "initial": initial["initial"]}
    else:
        state = initial
        print(f"initial chi² {2 * state['cost']:.6g} ({time.perf_counter() - t0:.0f} s)")
        save_checkpoint(state, ckpt, digest)
    bar = Bar("fit")
    bar.stage(
        "compiling a Levenberg-Marquardt step (the sweeps' forward derivatives)",
        n=settings.iterations,
    )

    def progress(st):
        bar.draw(st["iteration"], settings.iterations, f"chi² {2 * st['cost']:.6g}")

    def checkpoint(st):
        save_checkpoint(st, ckpt, digest)
        _write_rows(out / "history.csv", st["history"])

    if state["status"] == "running":
        state = fitter.run(state, callback=progress, checkpoint=checkpoint)  # (Ctrl-C: stops)
        save_checkpoint(state, ckpt, digest)  # with the final status
    bar.close()
    with ticking("the Jacobian at the fit (covariance and identifiability)"):
        if state["status"] == "interrupted":
            # The interrupt is handled: finish in this thread (a second Ctrl-C stops at once).
            done = fitter.finish(state)
        else:
            done = in_worker(lambda: fitter.finish(state))
    analysis = analyse(problem, settings, done, before)
    status = write_outputs(args, out, fitter, kc, done, analysis, before, plots=not args.no_plots)
    print(f"wrote {out}/")
    if state["status"] == "interrupted":
        print(
            f"interrupted at iteration {state['iteration']}; the fit so far is written. "
            f"Continue with: python -m jaxsusp.fit {args.config} {args.data} --out {out} "
            "--resume",
            file=sys.stderr,
        )
        return INTERRUPTED
    return OK if status == "converged" else NOT_MET


def _digest(config, kc) -> str:
    """What a checkpoint belongs to: the config's and every data file's bytes."""
    return ":".join(sha256(p) for p in [config, kc.file] + [t.path for t in kc.tests])


if __name__ == "__main__":
    run_command(main)
