"""``python -m jaxsusp.sweep CONFIG``: run the config's load cases, write CSV, C and plots.

For every load case (the config's ``[[loadcase]]`` tables, or the standard suite), writes into
``--out DIR``:

- ``NAME.csv``: one row per step: the swept input, then every value of both wheels
  (``left_r_k_mm``, ``right_toe_deg``, ...), the rack (``rack_force_N``, ...) and the axle
  (``axle_roll_center_height_mm``, ...); for one-sided braking, lateral and vertical force cases
  also the paper's eq. 10 / 15 beside the simulation (``eq10_rack_force_change_N`` against
  ``held_rack_force_change_N``, in the sign of ``rack_force_N``; ``eq15_rz_change_deg``
  against ``sim_rz_change_deg``);
- ``NAME_compliance.npy``: the compliance matrices, shape (steps, 18, 18), SI;
- ``NAME.png``: the values against the swept input, left and right overlaid (and
  ``NAME_eq10_15.png``);
- ``NAME.json``: what was run (config digest, load case), so ``--resume`` skips cases already done;
- ``axle.png``: the axle in front, side, top and isometric view with both steering axes and
  the toe neutral points (:mod:`jaxsusp.cli.view`), at the first case's step nearest its base;
- ``report.html``: one self-contained page (plotly, no server, opens offline): per load case
  a rotatable 3D view of the axle with a slider over the steps and every K&C curve, left and
  right overlaid, with hover values; the characteristic values at design
  (:mod:`jaxsusp._report`; with plotly, a dependency; without it the sweep says so).

Prints the left wheel's main values per step. Exit code 2 with a one-line message for a bad
config, an unknown load case or an axle that does not assemble.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
from pathlib import Path

import numpy as np

from jaxsusp._files import TMP, save_npy, sha256, write_columns, write_json
from jaxsusp._outputs import COLUMNS
from jaxsusp.cli._common import (
    INTERRUPTED,
    Bar,
    clock,
    error,
    in_worker,
    run_command,
    start,
)

CHUNK = 21  # steps per compiled sweep piece: one compilation serves every load case


def _parser():
    p = argparse.ArgumentParser(
        prog="python -m jaxsusp.sweep",
        description="Run an axle's load cases: characteristic values of both steering axes, "
        "K&C outputs, compliance matrices and plots.",
    )
    p.add_argument("config", help="axle config (TOML)")
    p.add_argument(
        "--loadcase",
        nargs="+",
        metavar="NAME",
        default=None,
        help="run only these load cases (default: all in the config, or the standard suite)",
    )
    p.add_argument("--list", action="store_true", help="list the load cases and exit")
    p.add_argument("--steps", type=int, default=None, help="override every case's step count")
    p.add_argument(
        "--mode",
        choices=("elastokinematic", "kinematic"),
        default=None,
        help="override the config's mode",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output folder (default: sweeps/<config name>)",
    )
    p.add_argument("--resume", action="store_true", help="skip load cases already written to --out")
    p.add_argument("--no-plots", action="store_true", help="do not write PNG plots")
    return p


def format_table(values: dict, x, xname: str, side: str = "left") -> str:
    """The printed table of a load case: the swept input `x` (CSV column `xname`) and the main
    values of one wheel, `side` (the registry's ``short`` columns), one row per step, under a
    legend naming the wheel and every column; under 120 characters wide (every value of both
    wheels is in the CSV). Heads: the short names (the input's name whole, wrapped), their
    units in a line of their own; each column's decimals fit its largest value."""
    import textwrap

    from jaxsusp._outputs import BY_KEY

    groups = (  # the legend: what the heads mean, a phrase per group of columns
        (("toe_deg", "camber_deg"), "+ toe-in, + top outward"),
        (("caster_deg", "kpi_deg"), "Adams/Car's steer axis"),
        (
            ("r_k_mm", "n_k_mm", "p_k_mm"),
            "scrub radius, caster trail, wheel load arm of the paper's kinematic axis",
        ),
        (("i_steer_mm_per_deg",), "rack travel per degree of steer"),
        (("r_e_mm", "n_e_mm", "p_e_mm"), "toe neutral point, lateral, longitudinal, load arm"),
        (("c66_deg_per_kNm",), "toe compliance"),
    )
    label, unit = xname.rsplit("_", 1)
    words = label.replace("_", " ")
    xhead = textwrap.wrap(words, max(7, *(len(w) for w in words.split())))  # whole words
    pad = [""] * (len(xhead) - 1)
    cols = [("", xhead, unit, np.asarray(x, float))]
    cols += [
        (k, [*pad, h], u, np.asarray(values[side][k], float))
        for k, h, u in COLUMNS
        if k in values[side]  # an axle without a rack has no kinematic-axis values
    ]
    cells = []
    for _, head, u, v in cols:
        finite = np.abs(v[np.isfinite(v)])
        digits = len(str(int(finite.max()))) if finite.size else 1
        width = max(7, len(f"[{u}]"), *(len(h) for h in head))
        dec = max(0, min(3, 5 - digits))  # 7 characters with sign and point
        cells.append(
            [f"{h:>{width}}" for h in head]
            + [f"{'[' + u + ']':>{width}}"]
            + [f"{a:>{width}.{dec}f}" for a in v]
        )
    lines = ["  ".join(c[r] for c in cells).rstrip() for r in range(len(cells[0]))]
    heads = {k: h[-1] for k, h, _, _ in cols[1:]}
    legend: list[str] = []
    done: set[str] = set()
    for keys, say in groups:
        if all(k in heads for k in keys):
            legend.append(f"{', '.join(heads[k] for k in keys)}: {say}")
            done.update(keys)
    legend += [
        f"{h}: {BY_KEY[k].label.replace(chr(10), ' ')}" for k, h in heads.items() if k not in done
    ]
    text = f"{side} wheel. " + "; ".join(legend)
    width = max(80, *(len(line) for line in lines))
    return "\n".join([*textwrap.wrap(text, width), *lines])


def case_record(case, digest: str) -> dict:
    return {
        "config_sha256": digest,
        "name": case.name,
        "type": case.type,
        "values": list(case.values),
        "side": case.side,
        "wheel_travel": list(case.wheel_travel),
        "steering": case.steering,
        "steer": case.steer,
        "wheels": case.wheels,
        "loads": repr(case.loads),
    }


def solve_case(model, case, progress=None, poses=None):
    """Solve one load case (and its eq. 10/15 check): (values, eq, C). `progress(done,
    total)` is called after each piece of steps; the bodies' poses of every step are
    appended to the list `poses` when one is given."""
    import jaxsusp
    from jaxsusp._continuation import run
    from jaxsusp._eq10_15 import VALIDATED

    res = run(model, case, chunk=CHUNK, progress=progress)
    values = {g: {k: np.asarray(v) for k, v in d.items()} for g, d in res.values.items()}
    eq = None
    if case.type in VALIDATED and case.side in ("left", "right"):
        eq = jaxsusp.eq10_15(model, case, res)
    if poses is not None:
        poses.append(res.states.poses)
    return values, eq, np.asarray(res.C)


def write_axle_view(path: Path, model, case, values, poses, config):
    """The axle's front, side, top and isometric view (:func:`jaxsusp.view_figure`) at the
    step of `case` nearest its base (input 0), from the sweep's own poses and values."""
    from jaxsusp._files import save_figure
    from jaxsusp._plots import _plt
    from jaxsusp._view import step_poses, step_values, view_figure

    k = int(np.argmin(np.abs(np.asarray(case.values))))
    title = f"{Path(config).name}: {case.name}, {case.input_label} = {case.values[k]:g}"
    fig = view_figure(model, values=step_values(values, k), poses=step_poses(poses, k), title=title)
    save_figure(fig, path, dpi=80)
    _plt().close(fig)


def case_files(out: Path, name: str) -> list:
    """Every file a load case writes (its manifest last)."""
    return [
        out / f"{name}{ext}" for ext in (".csv", "_compliance.npy", ".png", "_eq10_15.png", ".json")
    ]


def write_case(
    out: Path, case, values, eq, C, plots: bool, label: str = "", record=None, steered=True
):
    """A solved case's CSV, compliance matrices, plots and (`record`) manifest. A write that
    fails or is interrupted removes the case's files written so far: a case is in `out`
    whole or not at all."""
    from jaxsusp._outputs import UNSTEERED_NOTE, table_columns
    from jaxsusp._plots import eq10_15_columns, panel_kind, plot_case, plot_eq10_15

    cols = {case.input_column + "_input": np.asarray(case.values, float)}
    cols.update(table_columns(values))
    if eq is not None:
        cols.update(eq10_15_columns(eq))
    try:
        # The manifest of an earlier run goes first: until this case's is written, --resume
        # does not take the folder's files of this case for done.
        (out / f"{case.name}.json").unlink(missing_ok=True)
        write_columns(out / f"{case.name}.csv", cols, "" if steered else UNSTEERED_NOTE)
        save_npy(out / f"{case.name}_compliance.npy", C)
        if plots:
            kind = panel_kind(case)
            title = f"{label}: {case.name}" if label else case.name
            plot_case(values, case.values, case.input_label, title, out / f"{case.name}.png", kind)
            if eq is not None:
                plot_eq10_15(eq, case.input_label, title, out / f"{case.name}_eq10_15.png")
        if record is not None:
            write_json(out / f"{case.name}.json", record)
    except BaseException:
        for f in case_files(out, case.name):
            f.unlink(missing_ok=True)
        raise


def _agreement(eq) -> str:
    def rel(a, b):
        span = float(np.ptp(b))
        return float(np.max(np.abs(a - b))) / span if span > 0 else float("nan")

    t = rel(eq["rz_change_eq15_deg"], eq["rz_change_sim_deg"])
    if "rack_force_sim_N" not in eq:  # an unsteered axle: eq. 15 alone
        return f"eq. 15 toe (r_z) within {100 * t:.2f} % of its range (no rack: no eq. 10)"
    r = rel(eq["rack_force_eq10_N"], eq["rack_force_sim_N"])
    return (
        f"eq. 10 rack force within {100 * r:.2f} % of its range, "
        f"eq. 15 toe (r_z) within {100 * t:.2f} %"
    )


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    start()
    import jaxsusp
    from jaxsusp._config import Section, read_toml
    from jaxsusp._equilibrium import EquilibriumError
    from jaxsusp._loadcase_config import check_loadcase_names, loadcases_from_config
    from jaxsusp._loadcases import MAX_STEPS, default_loadcases
    from jaxsusp.templates import config_steered

    if args.steps is not None and not 2 <= args.steps <= MAX_STEPS:
        return error(f"--steps must be an integer from 2 to {MAX_STEPS}, got {args.steps}")
    try:
        if Path(args.config).suffix.lower() == ".json":  # Chrono data: the standard suite
            from jaxsusp._chrono import chrono_config, read_json

            read_json(args.config)  # (its errors before anything else)
            data, _ = chrono_config(Path(args.config))
            cases = default_loadcases(steered=config_steered(Section(data, "", args.config)))
        else:
            cfg = read_toml(Path(args.config))
            cases = loadcases_from_config(cfg, config_steered(cfg))
        if args.loadcase:
            cases = check_loadcase_names(cases, args.loadcase, args.config)
        if args.list:
            for c in cases:
                print(
                    f"{c.name:<24} {c.type:<16} {c.n:3d} steps  {c.values[0]:g} .. {c.values[-1]:g}"
                )
            return 0
        model = jaxsusp.load(args.config, mode=args.mode)
    except jaxsusp.ConfigError as exc:
        return error(str(exc))
    if args.steps is not None:
        cases = tuple(
            c.replace(values=tuple(np.linspace(c.values[0], c.values[-1], args.steps).tolist()))
            for c in cases
        )
    out = args.out if args.out is not None else Path("sweeps") / Path(args.config).stem
    from jaxsusp.cli._paths import check_out_dir

    if (msg := check_out_dir(out)) is not None:  # before any compilation
        return error(msg)
    out.mkdir(parents=True, exist_ok=True)
    digest = sha256(args.config)
    digest += f":{model.meta('mode')}"
    print(
        f"{args.config}: {model.meta('template')} ({model.meta('mode')}), "
        f"{len(cases)} load case(s) -> {out}/",
        flush=True,
    )
    if not model.steered:
        from jaxsusp._outputs import UNSTEERED_NOTE

        print(f"note: {UNSTEERED_NOTE}", flush=True)
    todo, records = [], {}
    for case in cases:
        rec = records[case.name] = case_record(case, digest)
        manifest = out / f"{case.name}.json"
        if args.resume and manifest.is_file():
            try:
                done = json.loads(manifest.read_text()) == rec
            except (OSError, ValueError):
                done = False
            if done and (out / f"{case.name}.csv").is_file():
                print(f"{case.name}: already in {out}, skipped (--resume)")
                continue
        todo.append(case)
    if args.resume:
        for tmp in out.glob(f"*{TMP}"):  # left by a killed run
            tmp.unlink(missing_ok=True)
    total = sum(c.n for c in todo)
    bar = Bar(width=30, lines="done")
    writing = threading.Lock()  # held while a case's files are written
    written: list = []
    runs: list = []  # (case, values, poses) of the cases solved here, for report.html

    def work():
        done = 0
        for case in todo:

            def progress(k, n, case=case, done=done):
                bar.draw(done + k, total, case.name)

            poses: list = []
            values, eq, C = solve_case(model, case, progress, poses)
            runs.append((case, values, poses[0]))
            bar.draw(done + case.n, total, f"{case.name}: writing its files")
            if not args.no_plots and not (out / "axle.png").exists():
                write_axle_view(out / "axle.png", model, case, values, poses[0], args.config)
            with writing:
                write_case(
                    out,
                    case,
                    values,
                    eq,
                    C,
                    not args.no_plots,
                    Path(args.config).name,
                    records[case.name],
                    model.steered,
                )
                written.append(case.name)
            done += case.n
            lines = [f"\n{case.name} ({case.type}, left wheel)"]
            lines.append(format_table(values, case.values, case.input_column))
            if eq is not None:
                lines.append(_agreement(eq))
            bar.print(*lines)

    if todo:
        bar.stage(
            "tracing and compiling the sweep (cached for later runs)",
            total,
        )
    try:
        in_worker(work)
    except KeyboardInterrupt:
        got = writing.acquire(timeout=60)  # a case being written is finished first
        bar.close("interrupted")
        left = [c.name for c in todo if c.name not in written]
        print(
            f"\ninterrupted: {len(cases) - len(left)} of {len(cases)} load cases are in {out}/ "
            f"({len(left)} not run: {', '.join(left)}); run the same command with --resume "
            "to go on from there",
            file=sys.stderr,
        )
        if not got:
            print(f"warning: a case was still being written to {out}/", file=sys.stderr)
        return INTERRUPTED
    except EquilibriumError as exc:
        bar.close("failed")
        return error(f"{args.config}: {exc}")
    bar.close(f"{len(todo)} load case(s) in {clock(bar.elapsed)}")
    if runs and not args.no_plots:
        from jaxsusp import _report

        if _report.available():
            subtitle = (
                f"{model.meta('template')} ({model.meta('mode')}), {len(runs)} load case(s) "
                f"run by python -m jaxsusp.sweep"
                + (
                    f"; {len(cases) - len(runs)} earlier (see their PNG files)"
                    if len(runs) < len(cases)
                    else ""
                )
            )
            _report.write_report(out / "report.html", model, Path(args.config).name, runs, subtitle)
            print(f"\nreport: {out / 'report.html'} (opens offline in a browser)")
        else:
            print(f"\n{_report.MISSING}")
    print(f"\nwrote {out}/")
    return 0


if __name__ == "__main__":
    run_command(main)
