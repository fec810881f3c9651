"""``python -m jaxsusp.optimize CONFIG``: move hardpoints and rates until targets are met.

Reads the config's ``[optimize]`` section (design variables, targets, constraints; see
``docs/guides/optimisation.md``), optimises with gradients through whole sweeps and writes
into ``--out DIR`` (default ``optimize/<config name>``):

- ``<name>_optimized.toml``: the best design, a loadable config (the input is never touched);
- ``history.csv``: objective, every term, every constraint violation, gradient norm and the
  variables, one row per iteration;
- ``summary.md`` / ``summary.csv``: every target before and after, its window and whether it is
  met; every variable with its bounds;
- ``targets.png``: each target's value over its load case before and after, window shaded;
- ``axle.png``: the initial and the optimised design overlaid in front, side and top view,
  the moved hardpoints circled;
- ``checkpoint.pkl``: written every ``checkpoint_every`` iterations; ``--resume`` continues
  from it. Ctrl-C writes the best design so far and the checkpoint, then exits.

Exit codes: 0 every target met; 1 the run ended with a target not met; 2 bad input (one-line
message); 130 interrupted.
"""

from __future__ import annotations

import argparse
import csv
import datetime
import sys
import time
from pathlib import Path

import numpy as np

from jaxsusp._files import replacing, sha256, write_text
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
        prog="python -m jaxsusp.optimize",
        description="Gradient-based optimisation of hardpoints and bushing rates toward "
        "target windows of characteristic values (the config's [optimize] section).",
    )
    p.add_argument("config", help="axle config (TOML) with an [optimize] section")
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output folder (default optimize/<name>, or <name>-2, -3, ... after earlier runs)",
    )
    p.add_argument("--resume", action="store_true", help="continue from --out's checkpoint")
    p.add_argument("--iterations", type=int, default=None, help="override [optimize] iterations")
    p.add_argument("--method", choices=("lbfgs", "adam"), default=None, help="override method")
    p.add_argument("--no-plots", action="store_true", help="do not write targets.png")
    return p


class Progress(Bar):
    """Iteration bar with the objective: redrawn on a terminal, else one line per iteration."""

    def __init__(self, total: int, n_targets: int):
        super().__init__()
        self.total = max(total, 1)
        self.n_targets = n_targets

    def __call__(self, state):
        row = state["history"][-1]
        self.draw(
            state["iteration"],
            self.total,
            f"objective {row['objective']:.4e}  met {row['targets_met']}/{self.n_targets}  "
            f"worst violation {row['worst_violation']:.2e}  |g| {row['grad_norm']:.2e}",
        )


def _fmt_range(v, digits: int = 4) -> str:
    v = np.asarray(v)
    lo, hi = float(v.min()), float(v.max())
    if abs(hi - lo) < 5e-4 * max(abs(lo), 1.0):
        return f"{lo:.{digits}g}"
    return f"{lo:.{digits}g} .. {hi:.{digits}g}"


def summary_rows(problem, before: dict, after: dict) -> list:
    """Per target: name, value, load case, side, window, unit, the values over its steps
    before and after (min .. max) and whether it is met (``summary.csv`` / ``summary.md``)."""
    from jaxsusp._optimize import targets_met
    from jaxsusp._plots import target_unit

    met0 = targets_met(problem, before)
    met1 = targets_met(problem, after)
    rows = []
    for i, t in enumerate(problem.targets):
        m = np.asarray(problem.masks[i])
        want = (
            f"[{t.window[0]:g}, {t.window[1]:g}]"
            if t.window is not None
            else f"= {t.target:g}" + (f" ± {t.tolerance:g}" if t.tolerance else "")
        )
        rng = "" if t.range is None else f" in [{t.range[0]:g}, {t.range[1]:g}]"
        yes = {True: "yes", False: "NO", None: "-"}
        rows.append(
            {
                "target": t.name,
                "value": t.value,
                "load case": t.case + rng,
                "side": "both" if len(t.sides) == 2 else t.sides[0],
                "window": want,
                "unit": target_unit(t),
                "before": _fmt_range(np.asarray(before["values"][i])[m]),
                "after": _fmt_range(np.asarray(after["values"][i])[m]),
                "met before": yes[met0[i]],
                "met after": yes[met1[i]],
            }
        )
    return rows


def _short_value(t) -> str:
    """A target's value without the unit suffixes of its keys (the table gives the unit):
    ``r_e_mm - r_k_mm`` -> ``r_e - r_k``; the target's own name when it has one."""
    from jaxsusp._outputs import BY_KEY

    parts: list[str] = []
    for sign, *_, key in t.terms:
        o = BY_KEY.get(key)
        suffix = "_" + o.unit.replace("/", "_per_") if o is not None else ""
        name = key[: -len(suffix)] if suffix and key.endswith(suffix) else key
        parts.append(name if not parts else f"{'-' if sign < 0 else '+'} {name}")
    text = " ".join(parts)
    return text if t.name == t.value else f"{t.name} ({text})"


def console_rows(problem, before: dict, after: dict) -> list:
    """The printed form of :func:`summary_rows` (about 120 characters wide): one column per
    fact, the value without its unit suffix beside the load case, the unit in a column of its
    own, the values to 3 digits, met before and after in one column."""
    rows = summary_rows(problem, before, after)
    values = [
        [np.asarray(aux["values"][i])[np.asarray(problem.masks[i])] for i in range(len(rows))]
        for aux in (before, after)
    ]
    out = []
    for n, (t, r) in enumerate(zip(problem.targets, rows)):
        side = "" if r["side"] == "both" else f" ({r['side']})"
        out.append(
            {
                "target @ load case (wheel)": f"{_short_value(t)} @ {r['load case']}{side}",
                "window": r["window"],
                "unit": r["unit"],
                "before": _fmt_range(values[0][n], 3),
                "after": _fmt_range(values[1][n], 3),
                "met": f"{r['met before']} -> {r['met after']}",
            }
        )
    return out


def table_text(rows: list) -> str:
    """Rows (dicts with the same keys) as a plain-text table, columns padded."""
    keys = list(rows[0])
    w = {k: max(len(k), *(len(str(r[k])) for r in rows)) for k in keys}
    lines = ["  ".join(f"{k:<{w[k]}}" for k in keys).rstrip()]
    lines += ["  ".join(f"{str(r[k]):<{w[k]}}" for k in keys).rstrip() for r in rows]
    return "\n".join(lines)


def _write_csv_rows(path: Path, rows: list, digits: int = 10):
    keys = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with replacing(path) as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow(
                {k: (f"{v:.{digits}g}" if isinstance(v, float) else v) for k, v in r.items()}
            )


def variable_rows(design, z0, z) -> list:
    import jax.numpy as jnp

    x0 = np.asarray(design.from_z(jnp.asarray(z0)))
    x1 = np.asarray(design.from_z(jnp.asarray(z)))
    rows = []
    for v, a, b, zz in zip(design.variables, x0, x1, np.asarray(z)):
        at = "lower" if zz <= 1e-9 else ("upper" if zz >= 1 - 1e-9 else "")
        rows.append(
            {
                "variable": v.name,
                "unit": v.unit,
                "initial": f"{a:.4f}",
                "optimised": f"{b:.4f}",
                "change": f"{b - a:+.4f}" if not v.log else f"x{b / a:.4f}",
                "bounds": f"[{v.lo:g}, {v.hi:g}]",
                "at bound": at,
            }
        )
    return rows


def write_outputs(args, out: Path, problem, design, state, plots: bool) -> bool:
    """Write the best design, history, summary and plot; return whether every target is met."""
    from jaxsusp._optimize import targets_met
    from jaxsusp._plots import plot_targets

    before, best = state["initial"]["aux"], state["best"]["aux"]
    met = targets_met(problem, best)
    n_met = sum(1 for m in met if m)
    n_win = sum(1 for m in met if m is not None)
    viol = float(np.max(best["violation"])) if np.size(best["violation"]) else 0.0
    stem = Path(args.config).stem
    header = (
        f"Optimised by python -m jaxsusp.optimize from {args.config} "
        f"on {datetime.date.today().isoformat()}.\n"
        f"Best iteration {state['best']['iteration']}, objective {state['best']['f']:.6g}; "
        f"{n_met} of {n_win} targets met; worst constraint violation {viol:.3g}.\n"
        f"The input's comments are not carried over; see {args.config} for them."
    )
    design.write(design.from_z(state["best"]["z"]), out / f"{stem}_optimized.toml", header=header)
    _write_csv_rows(out / "history.csv", state["history"])
    rows = summary_rows(problem, before, best)
    _write_csv_rows(out / "summary.csv", rows)
    vrows = variable_rows(design, state["initial"]["z"], state["best"]["z"])
    cons = [
        {"constraint": name, "before": f"{b:.3g}", "after": f"{a:.3g}"}
        for name, b, a in zip(problem.constraint_names, before["violation"], best["violation"])
    ]
    all_met = n_met == n_win and viol == 0.0
    verdict = (
        f"All {n_win} targets met"
        if all_met
        else f"{n_win - n_met} of {n_win} targets NOT met"
        + ("" if viol == 0.0 else f"; a constraint is violated ({viol:.3g})")
    )
    md = [
        f"# Optimisation of {args.config}",
        "",
        f"{verdict}. Status: {state['status']}. Iterations: {state['iteration']}, "
        f"objective evaluations: {state['evaluations']}, "
        f"objective {state['initial']['f']:.6g} -> {state['best']['f']:.6g} "
        f"(best at iteration {state['best']['iteration']}).",
        "",
        "## Targets (values over the target's steps: min .. max)",
        "",
        table_md(rows),
        "",
        "## Constraints (worst violation, fraction of the limit; assembly: 1 = fails)",
        "",
        table_md(cons),
        "",
        "## Design variables",
        "",
        table_md(vrows),
        "",
    ]
    write_text(out / "summary.md", "\n".join(md))
    if plots:
        plot_targets(
            problem,
            before,
            best,
            f"{args.config}: before (dashed) and after (solid)",
            out / "targets.png",
        )
        write_axle_comparison(
            out / "axle.png", design, state["initial"]["z"], state["best"]["z"], args.config
        )
    print(
        "\nTargets (both wheels unless one is named; before, after: min .. max over the "
        "target's steps; met: before -> after)"
    )
    print(table_text(console_rows(problem, before, best)))
    print("\nDesign variables:")
    print(table_text(vrows))
    print(f"\n{verdict} (status: {state['status']}).")
    return all_met


def write_axle_comparison(path: Path, design, z0, z1, config):
    """The initial and the best design's layouts overlaid (:func:`jaxsusp._view.compare_figure`),
    moved hardpoints circled: ``axle.png`` beside ``targets.png``."""
    import jax.numpy as jnp

    from jaxsusp._files import save_figure
    from jaxsusp._plots import _plt
    from jaxsusp._view import compare_figure, geometry

    models = [design.apply(design.from_z(jnp.asarray(z))) for z in (z0, z1)]
    g0, g1 = (geometry(m, values=False) for m in models)
    fig = compare_figure(g0, g1, f"{Path(config).name}", ("initial", "optimised"))
    save_figure(fig, path, dpi=90)
    _plt().close(fig)


def _holds_results(path: Path) -> bool:
    return path.is_dir() and any(path.iterdir())


def _default_out(config, resume: bool, root: str = "optimize") -> Path:
    """``<root>/<name>``, or, when that holds an earlier run, ``<root>/<name>-2``, ``-3``,
    ...: the first after the last that holds results (so that rerunning a command never
    overwrites nor refuses). With ``--resume``: the last that holds results."""
    base = Path(root) / Path(config).stem
    series = [base] + [base.with_name(f"{base.name}-{k}") for k in range(2, 10_000)]
    last = max((i for i, p in enumerate(series) if _holds_results(p)), default=-1)
    if resume:
        return series[max(last, 0)]
    out = series[last + 1]
    if last >= 0:
        print(f"{series[last]} holds an earlier run; this one writes to {out}/", flush=True)
    return out


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    start()
    import jaxsusp
    from jaxsusp._objective import assembly_failure, load_problem
    from jaxsusp._optimize import Optimizer, load_checkpoint, save_checkpoint

    override = {}
    if args.iterations is not None:
        if args.iterations < 0:
            return error("--iterations must be >= 0")
        override["iterations"] = args.iterations
    if args.method is not None:
        override["method"] = args.method
    try:
        cfg, model, design, problem, settings = load_problem(args.config, override)
    except jaxsusp.ConfigError as exc:
        return error(f"{exc}")
    out = args.out if args.out is not None else _default_out(args.config, args.resume)
    from jaxsusp.cli._paths import check_out_dir

    if (msg := check_out_dir(out)) is not None:  # before any compilation
        return error(msg)
    ckpt = out / "checkpoint.pkl"
    if args.resume and not ckpt.is_file():
        return error(f"{out}: no checkpoint.pkl to resume from")
    if not args.resume and out.is_dir() and any(out.iterdir()):
        return error(
            f"{out} already holds results; pass --resume to continue that run, "
            "or choose another --out"
        )
    out.mkdir(parents=True, exist_ok=True)
    digest = sha256(args.config) + ":" + settings.method
    opt = Optimizer(problem, settings)
    names = ", ".join(c.name for c in problem.cases)
    print(
        f"{args.config}: {problem.n} design variables, {len(problem.targets)} targets, "
        f"{len(problem.constraint_names)} constraints, load cases {names}; "
        f"{settings.method}, up to {settings.iterations} iterations -> {out}/",
        flush=True,
    )
    if args.resume:
        try:
            state = load_checkpoint(ckpt, digest)
        except (ValueError, OSError, EOFError) as exc:
            return error(f"{ckpt}: {exc}")
        state = {**state, "status": "running"}
        print(f"resuming at iteration {state['iteration']} (objective {state['f']:.6g})")
    else:
        t0 = time.perf_counter()
        try:
            with ticking("tracing and compiling the sweeps and their gradient (cached)"):
                state = in_worker(opt.start)
        except KeyboardInterrupt:
            print("\ninterrupted before the first iteration; nothing written", file=sys.stderr)
            return INTERRUPTED
        fail = assembly_failure(problem, state["aux"])
        if fail is not None:
            return error(
                f"{args.config}: the initial design does not assemble ({fail}); "
                f"run python -m jaxsusp.sweep {args.config} to see why"
            )
        print(f"initial objective {state['f']:.6g} ({time.perf_counter() - t0:.0f} s)")
        save_checkpoint(state, ckpt, digest)
    bar = Progress(settings.iterations, len(problem.targets))

    def checkpoint(st):
        save_checkpoint(st, ckpt, digest)
        _write_csv_rows(out / "history.csv", st["history"])

    state = opt.run(state, callback=bar, checkpoint=checkpoint)
    bar.close()
    all_met = write_outputs(args, out, problem, design, state, plots=not args.no_plots)
    print(f"wrote {out}/")
    if state["status"] == "interrupted":
        print(
            f"interrupted at iteration {state['iteration']}; the best design so far is written. "
            f"Continue with: python -m jaxsusp.optimize {args.config} --out {out} --resume",
            file=sys.stderr,
        )
        return INTERRUPTED
    return OK if all_met else NOT_MET


if __name__ == "__main__":
    run_command(main)
