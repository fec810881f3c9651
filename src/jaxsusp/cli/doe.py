"""``python -m jaxsusp.doe CONFIG``: a design of experiments over the ``[optimize]`` variables.

Draws ``--samples`` designs (scrambled Sobol', Latin hypercube or uniform; seeded) inside the
bounds of the config's ``[[optimize.variable]]`` tables, sweeps each over the load cases of
its ``[[optimize.target]]`` tables, and writes into ``--out DIR`` (default ``doe/<name>``):

- ``study.json``: what the study is (config digest, method, seed, variables, columns);
- ``chunks/part-NNNNNN.csv`` (or ``.parquet``): the rows, one file per batch, each written
  whole or not at all; with ``--curves`` also ``part-NNNNNN.npz``: every characteristic value
  over every load case;
- ``results.csv`` (or ``.parquet``): every row so far, by sample: the design variables, each
  target's worst value, margin and whether it is met, each constraint's violation, the
  objective the optimiser would see, and the solver status (``ok`` or which load case and
  step failed, with the residual); ``curves.npz`` with ``--curves``;
- ``summary.md``, ``margins.png`` (each target's margin over the samples),
  ``correlation.png`` (rank correlation of every target's margin with every variable) and
  ``best.png`` (the three lowest-objective samples' layouts on the initial design, moved
  hardpoints circled).

Running the same command again resumes an interrupted study at the first sample not written
(Ctrl-C stops after the batch in flight is discarded); a larger ``--samples`` extends a
Sobol' or uniform study. Batches are sharded over every JAX device (``--cpu-devices N`` splits
the CPU into N), and over processes with ``--coordinator HOST:PORT --num-processes N
--process-id I`` (``jax.distributed``; process 0 writes). See
``docs/guides/doe.md``.

Exit codes: 0 the study is complete; 2 bad input (one-line message); 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from pathlib import Path

import numpy as np

from jaxsusp._doe import Evaluator, Study, rows, study_meta, target_labels, unit_samples
from jaxsusp._files import write_text
from jaxsusp.cli._common import (
    INTERRUPT,
    INTERRUPTED,
    OK,
    Bar,
    error,
    in_worker,
    run_command,
    start,
    table_md,
)


def _parser():
    p = argparse.ArgumentParser(
        prog="python -m jaxsusp.doe",
        description="Design of experiments over the [optimize] design variables: sampled "
        "designs swept over the targets' load cases, one row per design, resumable.",
    )
    p.add_argument("config", help="axle config (TOML) with an [optimize] section")
    p.add_argument("--samples", type=int, default=None, help="number of designs ([doe] samples)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default doe/<name>)")
    p.add_argument("--method", choices=("sobol", "lhs", "random"), default=None)
    p.add_argument("--seed", type=int, default=None)
    p.add_argument("--batch", type=int, default=None, help="samples per device per batch")
    p.add_argument("--format", choices=("csv", "parquet"), default=None)
    p.add_argument("--curves", action="store_true", default=None, help="also store full curves")
    p.add_argument("--no-plots", action="store_true", help="do not write the PNG figures")
    p.add_argument("--cpu-devices", type=int, default=None, help="split the CPU into N devices")
    p.add_argument("--devices", type=int, default=None, help="use only the first N devices")
    g = p.add_argument_group("several processes (jax.distributed)")
    g.add_argument("--coordinator", default=None, help="HOST:PORT of process 0")
    g.add_argument("--num-processes", type=int, default=None)
    g.add_argument("--process-id", type=int, default=None)
    g.add_argument(
        "--distributed",
        action="store_true",
        help="jax.distributed.initialize() from the cluster's environment (SLURM, ...)",
    )
    return p


class Progress(Bar):
    """Samples done, samples/s and failures: redrawn on a terminal, else a line per batch."""

    def __init__(self, total: int):
        super().__init__()
        self.total = max(total, 1)
        self.first: tuple[float, int] | None = None

    def __call__(self, done: int, failed: int, batch_s: float):
        now = time.perf_counter()
        if self.first is None:  # the first batch includes the compilation: rate from the next
            self.first = (now, done)
            text = f"samples  first batch {batch_s:.1f} s (with compilation)  failed {failed}"
        else:
            rate = (done - self.first[1]) / (now - self.first[0])
            text = f"samples  {rate:.3g} samples/s  failed {failed}"
        self.draw(done, self.total, text)


def _init_devices(args) -> str | None:
    """Set up CPU devices and jax.distributed before anything touches a backend."""
    import jax

    if args.cpu_devices is not None:
        if args.cpu_devices < 1:
            return "--cpu-devices must be >= 1"
        jax.config.update("jax_num_cpu_devices", args.cpu_devices)
    multi = [args.coordinator, args.num_processes, args.process_id]
    if any(v is not None for v in multi):
        if any(v is None for v in multi):
            return "--coordinator, --num-processes and --process-id go together"
        if args.num_processes < 1 or not 0 <= args.process_id < args.num_processes:
            return "--process-id must be in 0 .. --num-processes - 1"
        jax.distributed.initialize(
            coordinator_address=args.coordinator,
            num_processes=args.num_processes,
            process_id=args.process_id,
        )
    elif args.distributed:
        jax.distributed.initialize()
    return None


def settings_from(args, cfg):
    import dataclasses

    from jaxsusp._doe import parse_doe

    s = parse_doe(cfg)
    over = {}
    for key in ("samples", "method", "seed", "batch", "format", "curves"):
        v = getattr(args, key)
        if v is not None:
            over[key] = v
    s = dataclasses.replace(s, **over)
    if s.samples < 1:
        raise ValueError("--samples must be >= 1")
    if s.batch < 1:
        raise ValueError("--batch must be >= 1")
    if s.seed < 0:
        raise ValueError("--seed must be >= 0")
    return s


def run_study(
    study, problem, design, evaluator, z, *, progress=None, writer=True, stop=None, lock=None
) -> dict:
    """Evaluate every sample of `z` (all of the study's) not yet in `study`, a batch at a time.

    Each batch is written as one chunk before the next starts. Returns counts; raises
    KeyboardInterrupt through (the chunks written so far are complete). Run in a worker
    thread, `stop` (an event) ends it before the next chunk is written and `lock` is held
    while one is written, so that the main thread can wait for a chunk in flight."""
    import contextlib

    import jax

    lock = lock if lock is not None else contextlib.nullcontext()

    n = len(z)
    if writer:
        done, number = study.done()
    else:
        done, number = np.zeros(0, np.int64), 0
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        mask = np.zeros(n, bool)
        mask[done[done < n]] = True
        mask, number = multihost_utils.broadcast_one_to_all((mask, np.int64(number)))
        done, number = np.flatnonzero(np.asarray(mask)), int(number)
    done = done[done < n]
    todo = np.setdiff1d(np.arange(n), done)
    cols = study.meta["columns"] if study is not None else None
    count = {"done": len(done), "new": 0, "failed_new": 0}
    for b in range(0, len(todo), evaluator.size):
        t0 = time.perf_counter()
        idx = todo[b : b + evaluator.size]
        out = evaluator(z[idx])
        table = rows(problem, design, idx, out)
        if writer:
            curves = None
            if evaluator.curves and study.meta.get("curves"):
                from jaxsusp._doe import _flat_curves

                curves = _flat_curves(out["curves"])
                curves["sample"] = idx
            with lock:
                if stop is not None and stop.is_set():
                    raise KeyboardInterrupt
                study.write_chunk(number, cols, table, curves)
        number += 1
        count["done"] += len(idx)
        count["new"] += len(idx)
        count["failed_new"] += sum(r["status"] != "ok" for r in table)
        if progress is not None:
            progress(count["done"], count["failed_new"], time.perf_counter() - t0)
    return count


def write_summary(out: Path, config: str, problem, table: list, total: int, meta: dict):
    """``summary.md``: the counts, per target its window, unit, share met and the spread of
    its margin (in the target's unit), the lowest-objective sample and the first failures.
    Returns the target rows."""
    from jaxsusp._plots import target_unit

    ok = [r for r in table if r["status"] == "ok"]
    failed = [r for r in table if r["status"] != "ok"]
    met_all = [r for r in ok if r["all_met"] == "true"]
    labels = target_labels(problem)
    trows = []
    for t, lab in zip(problem.targets, labels):
        m = np.array([r[f"margin:{lab}"] for r in ok], float)
        met = [r[f"met:{lab}"] for r in ok]
        want = (
            f"[{t.window[0]:g}, {t.window[1]:g}]"
            if t.window is not None
            else f"= {t.target:g}" + (f" ± {t.tolerance:g}" if t.tolerance else "")
        )
        finite = m[np.isfinite(m)]
        trows.append(
            {
                "target": lab,
                "window": want,
                "unit": target_unit(t),
                "met": f"{sum(x == 'true' for x in met)}/{len(ok)}"
                if t.window or t.tolerance
                else "-",
                "margin min": f"{finite.min():.4g}" if finite.size else "-",
                "margin median": f"{np.median(finite):.4g}" if finite.size else "-",
                "margin max": f"{finite.max():.4g}" if finite.size else "-",
            }
        )
    md = [
        f"# Design of experiments on {config}",
        "",
        f"{len(table)} of {total} samples done ({meta['method']}, seed {meta['seed']}); "
        f"{len(ok)} assembled at every step, {len(failed)} failed; "
        f"{len(met_all)} meet every target and constraint.",
        "",
        "Margin: how far inside its window a target stays over its steps (negative: outside "
        "by that much), in the target's unit (column `unit`; the same for the window); for a "
        "value, the tolerance minus the largest deviation. Over the samples that assembled:",
        "",
        table_md(trows) if trows else "",
        "",
    ]
    if ok:
        best = min(ok, key=lambda r: r["objective"])
        md += [
            f"## Lowest objective: sample {best['sample']} ({best['objective']:.6g}, "
            f"{best['targets_met']} targets met)",
            "",
            table_md(
                [
                    {"variable": k[2:], "value": f"{v:.6g}"}
                    for k, v in best.items()
                    if k.startswith("x:")
                ]
            ),
            "",
        ]
    if failed:
        md += ["## Failed samples (first 20)", ""]
        md += [f"- sample {r['sample']}: {r['status']}" for r in failed[:20]]
        md += [""]
    write_text(out / "summary.md", "\n".join(md))
    return trows


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    msg = _init_devices(args)
    if msg is not None:
        return error(msg)
    start()
    import jax

    import jaxsusp
    from jaxsusp._objective import load_problem

    try:
        cfg, model, design, problem, _ = load_problem(args.config)
        settings = settings_from(args, cfg)
    except (jaxsusp.ConfigError, ValueError) as exc:
        return error(str(exc))
    devices = jax.devices()
    if args.devices is not None:
        if jax.process_count() > 1:
            return error("--devices is for one process; every process's devices are used")
        if not 1 <= args.devices <= len(devices):
            return error(f"--devices must be in 1 .. {len(devices)} (the devices JAX sees)")
        devices = devices[: args.devices]
    writer = jax.process_index() == 0
    out = args.out if args.out is not None else Path("doe") / Path(args.config).stem
    from jaxsusp.cli._paths import check_out_dir

    if writer and (msg := check_out_dir(out)) is not None:  # before any compilation
        return error(msg)
    meta = study_meta(args.config, problem, design, settings)
    study = None
    resumed = False
    if writer:
        try:
            study, resumed = Study.open(out, meta)
        except jaxsusp.ConfigError as exc:
            return error(str(exc))
    else:
        study = Study(out, meta)
    z = unit_samples(settings.method, problem.n, settings.samples, settings.seed)
    ev = Evaluator(problem, settings.batch, devices, settings.curves)
    kinds = {d.platform for d in devices}
    hosts = jax.process_count()
    print(
        f"{args.config}: {settings.samples} samples ({settings.method}, seed {settings.seed}) "
        f"of {problem.n} design variables; {len(problem.targets)} targets over load cases "
        f"{', '.join(c.name for c in problem.cases)}; batches of {ev.size} on "
        f"{len(devices)} {'/'.join(sorted(kinds))} device(s)"
        + (f" in {hosts} processes" if hosts > 1 else "")
        + f" -> {out}/",
        flush=True,
    )
    bar = None
    interrupted = False
    writing = threading.Lock()
    try:
        if writer:
            done, _ = study.done()
            n_done = int(np.sum(done < settings.samples))
            if resumed:
                print(f"resuming: {n_done} of {settings.samples} samples already written")
        else:
            n_done = 0
        bar = Progress(settings.samples)
        if n_done < settings.samples:
            bar.stage(
                "tracing and compiling the batched sweeps (cached for later runs)", settings.samples
            )
        # In a worker thread, so that Ctrl-C is seen at once, also while compiling; a chunk
        # being written when it comes is finished first, and none is started after it.
        count = in_worker(
            lambda: run_study(
                study,
                problem,
                design,
                ev,
                z,
                progress=bar,
                writer=writer,
                stop=INTERRUPT,
                lock=writing,
            )
        )
    except KeyboardInterrupt:
        interrupted = True
        writing.acquire()
    except jaxsusp.ConfigError as exc:
        return error(str(exc))
    finally:
        if bar is not None:
            bar.close()
    if not writer:
        return INTERRUPTED if interrupted else OK
    # No rows yet (interrupted in the first batch): no results file that looks like a study.
    table = study.merge(meta["columns"]) if study.chunk_files() else []
    if table:
        write_summary(out, args.config, problem, table, settings.samples, study.meta)
        if not args.no_plots:
            from jaxsusp._plots import plot_doe

            plot_doe(problem, design, table, f"{args.config}: {len(table)} samples", out)
            from jaxsusp._files import save_figure
            from jaxsusp._plots import _plt
            from jaxsusp._view import best_samples_figure

            fig = best_samples_figure(design, table, 3, args.config)
            save_figure(fig, out / "best.png", dpi=80)
            _plt().close(fig)
    if interrupted:
        print(
            f"\ninterrupted: {len(table)} of {settings.samples} samples are written in {out}/; "
            f"run the same command to go on from there",
            file=sys.stderr,
        )
        return INTERRUPTED
    failed = sum(r["status"] != "ok" for r in table)
    met = sum(r["all_met"] == "true" for r in table)
    print(
        f"{len(table)} samples ({count['new']} new): {len(table) - failed} assembled, "
        f"{failed} failed, {met} meet every target and constraint; wrote {out}/"
    )
    return 0


if __name__ == "__main__":
    run_command(main)
