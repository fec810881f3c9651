"""DOE throughput (samples per second) against the number of JAX devices.

``python -m benchmarks.doe_devices`` runs the design of experiments' evaluator
(``jaxsusp._doe.Evaluator``: ``jax.vmap`` over the samples of a device, ``jax.shard_map`` over a
one-axis mesh of devices) on ``configs/multilink_front.toml``'s ``[optimize]`` problem with 1,
2 and 4 devices. Scaling is weak: every device gets the same number of samples per batch
(``--per-device``), so a batch holds ``per_device * devices`` samples.

Each device count runs in its own child process (this script with ``--child N``), because the
number of CPU devices is fixed when JAX starts its backend; the children run one after another,
with the persistent compilation cache off (``JAXSUSP_NO_CACHE=1``), so every compile is cold.
A child times the first call (trace + compile + one batch) apart, then ``--batches`` more calls
on fresh Sobol' samples, and reports the median samples/s, the fraction of samples whose sweeps
converged at every step, and which linear solves it traced (LAPACK's LU, one call per matrix,
on any number of devices: see ``jaxsusp._linalg``). A second one-device run with the
factorisation in plain JAX (``Evaluator(..., plain=True)``; skip it with
``--no-plain-reference``) compares the two modes.

The parent prints a table with the speed-ups over one device, measured in the same run, and
writes every figure and the machine to JSON (``--json``). On a CPU the "devices" are slices of
one CPU (they share its cores): see ``benchmarks/README.md`` for what the figures mean there.

Exit codes: 0 every run finished; 1 a run failed or timed out (``--timeout``, per child; its
row says so); 2 bad input (one-line message).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_CONFIG = "configs/multilink_front.toml"
TAG = "DOE_DEVICES_RESULT "  # the child's result line on stdout starts with this


def _error(msg: str) -> int:
    print(f"benchmarks.doe_devices: {msg}", file=sys.stderr)
    return 2


def _parser():
    p = argparse.ArgumentParser(
        prog="python -m benchmarks.doe_devices", description=__doc__.split("\n")[0]
    )
    p.add_argument(
        "--config", default=DEFAULT_CONFIG, help=f"config with [optimize] ({DEFAULT_CONFIG})"
    )
    p.add_argument("--devices", type=int, nargs="+", default=[1, 2, 4], help="(default 1 2 4)")
    p.add_argument(
        "--per-device", type=int, default=4, help="samples per device per batch (default 4)"
    )
    p.add_argument(
        "--batches", type=int, default=3, help="timed batches after the first (default 3)"
    )
    p.add_argument("--seed", type=int, default=0, help="Sobol' seed (default 0)")
    p.add_argument(
        "--platform",
        default=None,
        help="JAX platform for the children (JAX_PLATFORMS, e.g. cpu or cuda; default: JAX's)",
    )
    p.add_argument(
        "--no-plain-reference",
        action="store_true",
        help="skip the one-device run with plain-JAX solves",
    )
    p.add_argument("--timeout", type=float, default=1800.0, help="seconds per child (default 1800)")
    p.add_argument("--json", type=Path, help="write the results here (default benchmarks/results/)")
    p.add_argument("--markdown", type=Path, metavar="JSON", help="print a results file as a table")
    p.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    p.add_argument("--child-plain", action="store_true", help=argparse.SUPPRESS)
    return p


# --------------------------------------------------------------------------- child


def _emit(result: dict):
    print(TAG + json.dumps(result), flush=True)


def child(a) -> int:
    """One device count, in a fresh process: the device count is set before any JAX work."""
    import jax

    jax.config.update("jax_num_cpu_devices", a.child)
    jax.config.update("jax_enable_x64", True)

    import numpy as np

    import jaxsusp
    from jaxsusp._doe import Evaluator, rows, unit_samples
    from jaxsusp._objective import load_problem

    n = a.child
    t = time.perf_counter()
    try:
        cfg, model, design, problem, _ = load_problem(a.config)
    except (jaxsusp.ConfigError, OSError, ValueError) as exc:
        _emit({"devices": n, "error": str(exc)})
        return 2
    load_s = time.perf_counter() - t
    available = jax.devices()
    if len(available) < n:
        _emit(
            {
                "devices": n,
                "error": f"JAX sees {len(available)} {available[0].platform} device(s), not {n}",
            }
        )
        return 2
    devices = available[:n]
    ev = Evaluator(problem, a.per_device, devices, plain=a.child_plain)
    size = ev.size
    z = unit_samples("sobol", problem.n, size * (a.batches + 1), a.seed)

    def call(k):
        idx = np.arange(k * size, (k + 1) * size)
        t, c = time.perf_counter(), time.process_time()
        out = ev(z[idx])  # numpy on the host: the batch has finished
        dt, dc = time.perf_counter() - t, time.process_time() - c
        t = time.perf_counter()
        table = rows(problem, design, idx, out)
        return dt, dc, time.perf_counter() - t, [r["status"] == "ok" for r in table]

    print(f"  {n} device(s): first batch of {size} (trace + compile + run) ...", file=sys.stderr)
    load_start = os.getloadavg()[0]
    first_s, _, _, ok = call(0)
    times, cpu, rows_s = [], [], []
    busy0, c0, t0 = _machine_busy_s(), time.process_time(), time.perf_counter()
    for k in range(1, a.batches + 1):
        dt, dc, rt, okk = call(k)
        times.append(dt)
        cpu.append(dc)
        rows_s.append(rt)
        ok += okk
    busy1, c1, t1 = _machine_busy_s(), time.process_time(), time.perf_counter()
    others = None
    if busy0 is not None and busy1 is not None:
        others = max((busy1 - busy0) - (c1 - c0), 0.0) / (t1 - t0)
    median = statistics.median(times)
    res = {
        "devices": n,
        "batch": size,
        "per_device": a.per_device,
        "variables": problem.n,
        "cases": [{"name": c.name, "steps": int(c.n)} for c in problem.cases],
        "solves": "plain JAX" if ev.plain else "LAPACK",
        "plain": bool(ev.plain),
        "forced_plain": bool(a.child_plain),
        "platform": devices[0].platform,
        "device_kind": devices[0].device_kind,
        "load_s": load_s,
        "first_call_s": first_s,
        "compile_s": max(first_s - median, 0.0),
        "batch_s": times,
        "median_batch_s": median,
        "samples_per_s": size / median,
        "cores_busy": sum(cpu) / sum(times),
        "other_cores_busy": others,
        "rows_s": statistics.median(rows_s),
        "samples": size * (a.batches + 1),
        "converged": sum(ok) / len(ok),
        "load_average_1min": [load_start, os.getloadavg()[0]],
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }
    print(
        f"  {n} device(s){' (plain JAX solves)' if a.child_plain else ''}: first call "
        f"{first_s:.1f} s, then {size / median:.2f} samples/s (batches of {size})",
        file=sys.stderr,
        flush=True,
    )
    _emit(res)
    return 0


def _machine_busy_s():
    """CPU seconds the whole machine has been busy (every process; /proc/stat), or None."""
    try:
        with open("/proc/stat") as fh:
            f = [int(x) for x in fh.readline().split()[1:9]]
    except (OSError, ValueError):
        return None
    user, nice, system, _idle, _iowait, irq, softirq, steal = f
    return (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")


# --------------------------------------------------------------------------- parent


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> dict:
    import jax
    import jaxlib

    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = os.cpu_count()
    return {
        "cpu": _cpu_model(),
        "cores": os.cpu_count(),
        "cores_usable": usable,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "jaxlib": jaxlib.__version__,
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
    }


def _child_env(plat: str | None) -> dict:
    env = dict(os.environ)
    env["JAXSUSP_NO_CACHE"] = "1"  # cold compiles
    # The child sets its device count with jax_num_cpu_devices; drop a conflicting XLA flag.
    flags = [
        f
        for f in env.get("XLA_FLAGS", "").split()
        if not f.startswith("--xla_force_host_platform_device_count")
    ]
    if flags:
        env["XLA_FLAGS"] = " ".join(flags)
    else:
        env.pop("XLA_FLAGS", None)
    if plat:
        env["JAX_PLATFORMS"] = plat
    return env


def run_child(a, n: int, plain: bool, env: dict) -> dict:
    cmd = [sys.executable, "-m", "benchmarks.doe_devices", "--child", str(n)]
    cmd += ["--config", str(a.config), "--per-device", str(a.per_device)]
    cmd += ["--batches", str(a.batches), "--seed", str(a.seed)]
    if plain:
        cmd.append("--child-plain")
    t = time.perf_counter()
    try:
        p = subprocess.run(
            cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True, timeout=a.timeout
        )
    except subprocess.TimeoutExpired:
        return {"devices": n, "forced_plain": plain, "error": f"timed out after {a.timeout:g} s"}
    wall = time.perf_counter() - t
    for line in reversed(p.stdout.splitlines()):
        if line.startswith(TAG):
            res = json.loads(line[len(TAG) :])
            res["child_wall_s"] = wall
            return res
    return {"devices": n, "forced_plain": plain, "error": f"child exited with code {p.returncode}"}


def platform_note(runs: list, mach: dict) -> str:
    plats = {r.get("platform") for r in runs if "error" not in r}
    if plats == {"cpu"}:
        return (
            f"JAX ran on the CPU: the 'devices' are CPU devices of one process, sharing the "
            f"machine's {mach['cores_usable']} usable cores; the figures show how the DOE splits "
            f"over CPU devices, not how it scales over GPUs or hosts (same code path there)."
        )
    if not plats:
        return "No run finished."
    return f"JAX ran on {', '.join(sorted(p for p in plats if p))} devices."


def main(argv=None) -> int:
    a = _parser().parse_args(argv)
    if a.child is not None:
        return child(a)
    if a.markdown:
        try:
            print(markdown(json.loads(a.markdown.read_text())))
        except (OSError, ValueError, KeyError) as exc:
            return _error(f"cannot read {a.markdown}: {exc}")
        return 0
    if any(n < 1 for n in a.devices):
        return _error("--devices must be >= 1")
    if a.per_device < 1 or a.batches < 1:
        return _error("--per-device and --batches must be >= 1")
    if a.timeout <= 0:
        return _error("--timeout must be > 0")
    config = Path(a.config)
    if not config.is_absolute() and not config.exists():
        config = ROOT / config  # relative to the repository, as the default is
    if not config.is_file():
        return _error(f"{a.config}: no such file")
    # Check the config (parse, [optimize]) here, once, with a one-line message on error.
    import jax

    jax.config.update("jax_enable_x64", True)

    import jaxsusp
    from jaxsusp._objective import load_problem

    try:
        load_problem(config)
    except (jaxsusp.ConfigError, OSError, ValueError) as exc:
        return _error(str(exc))
    a.config = config.resolve()  # the children run in the repository root

    counts = list(dict.fromkeys(a.devices))  # in order, without repeats
    plan = [(n, False) for n in counts]
    if not a.no_plain_reference and 1 in counts:
        plan.insert(counts.index(1) + 1, (1, True))
    mach = machine()
    env = _child_env(a.platform)
    print(
        f"DOE throughput against devices: {a.config.name}, {a.per_device} samples per device "
        f"per batch (weak scaling), {a.batches} timed batches; {mach['cpu']}, "
        f"{mach['cores_usable']} usable cores, JAX {mach['jax']}; cold compiles",
        flush=True,
    )
    load_before = os.getloadavg()
    t_all = time.perf_counter()
    runs = []
    for n, plain in plan:
        print(f"devices {n}{' (plain-JAX solves)' if plain else ''}:", flush=True)
        r = run_child(a, n, plain, env)
        if "error" in r:
            print(f"  {n} device(s): {r['error']}", flush=True)
        runs.append(r)
    results = {
        "benchmark": "doe_devices",
        "config": os.path.relpath(a.config, ROOT),
        "scaling": "weak: a fixed number of samples per device per batch",
        "per_device": a.per_device,
        "timed_batches": a.batches,
        "sampling": {"method": "sobol", "seed": a.seed},
        "platform_requested": a.platform,
        "machine": mach,
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
        "runs": runs,
        "total_s": time.perf_counter() - t_all,
    }
    results["platform_note"] = platform_note(runs, mach)
    results["speedup"] = speedups(runs)
    print()
    print(table(results))
    path = a.json or (
        ROOT / "benchmarks" / "results" / f"doe-devices-{time.strftime('%Y%m%d-%H%M%S')}.json"
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(results, indent=2) + "\n")
    tmp.replace(path)
    print(f"wrote {path}")
    return 1 if any("error" in r for r in runs) else 0


def _label(r) -> str:
    return f"{r['devices']}" + (" (plain)" if r.get("forced_plain") else "")


def _base(runs, plain: bool):
    for r in runs:
        if r["devices"] == 1 and bool(r.get("forced_plain")) == plain and "error" not in r:
            return r
    return None


def speedups(runs) -> dict:
    """samples/s of each run over one device's (LAPACK) and one device's with plain solves."""
    out = {}
    b1, bp = _base(runs, False), _base(runs, True)
    for r in runs:
        if "error" in r:
            continue
        out[_label(r)] = {
            "over_1_device": r["samples_per_s"] / b1["samples_per_s"] if b1 else None,
            "over_1_device_plain": r["samples_per_s"] / bp["samples_per_s"] if bp else None,
        }
    return out


def _f(x, fmt, unit=""):
    return "–" if x is None else format(x, fmt) + unit


BUSY = 0.2  # other processes' cores above which a run is flagged as disturbed


def disturbed(results) -> list:
    """Labels of the runs during whose timed batches other processes kept the CPU busy."""
    return [
        _label(r)
        for r in results["runs"]
        if "error" not in r and (r.get("other_cores_busy") or 0.0) > BUSY
    ]


def table(results) -> str:
    sp = results["speedup"]
    lines = [
        f"{'devices':>9s} {'batch':>5s} {'1st call':>8s} {'compile':>7s} {'samples/s':>9s}"
        f" {'vs 1 dev':>8s} {'vs plain':>8s} {'solves':>9s} {'converged':>9s}"
        f" {'cores':>5s} {'others':>6s}"
    ]
    for r in results["runs"]:
        if "error" in r:
            lines.append(f"{_label(r):>9s}  {r['error']}")
            continue
        s = sp[_label(r)]
        lines.append(
            f"{_label(r):>9s} {r['batch']:5d} {r['first_call_s']:7.1f}s {r['compile_s']:6.1f}s"
            f" {r['samples_per_s']:9.2f} {_f(s['over_1_device'], '7.2f', 'x'):>8s}"
            f" {_f(s['over_1_device_plain'], '7.2f', 'x'):>8s} {r['solves']:>9s}"
            f" {r['converged']:9.2f} {_f(r.get('cores_busy'), '5.2f'):>5s}"
            f" {_f(r.get('other_cores_busy'), '6.2f'):>6s}"
        )
    lines += [
        "(batch: samples per call = per-device x devices (weak scaling); 1st call: trace +",
        " compile + one batch; compile: 1st call minus the median batch; samples/s: median over",
        " the timed batches; vs 1 dev: over 1 device with LAPACK's LU, as every device count",
        " uses; vs plain: over 1 device with the LU in plain JAX (Evaluator(plain=True));",
        " cores / others: CPU seconds per second of this run / of every other process on the",
        " machine, over the timed batches)",
    ]
    lines += textwrap.wrap(results["platform_note"], 96)
    bad = disturbed(results)
    if bad:
        lines += textwrap.wrap(
            f"warning: other processes kept more than {BUSY:g} cores busy during the timed "
            f"batches of {', '.join(bad)}: those figures are not comparable with the others",
            96,
        )
    return "\n".join(lines)


def markdown(results) -> str:
    """The README's table from a results file."""
    m = results["machine"]
    sp = results["speedup"]
    lines = [
        f"Measured {m['date'][:10]} on {m['cpu']} ({m['cores_usable']} usable cores), "
        f"JAX {m['jax']}, {results['config']}, {results['per_device']} samples per device per "
        f"batch, {results['timed_batches']} timed batches ({results['total_s'] / 60:.0f} min).",
        "",
        "| devices | batch | 1st call | compile | samples/s | vs 1 device | vs 1 device, plain "
        "| solves | converged | cores busy | others busy |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in results["runs"]:
        if "error" in r:
            lines.append(f"| {_label(r)} | {r['error']} |||||||||")
            continue
        s = sp[_label(r)]
        lines.append(
            f"| {_label(r)} | {r['batch']} | {r['first_call_s']:.0f} s | {r['compile_s']:.0f} s "
            f"| {r['samples_per_s']:.2f} | {_f(s['over_1_device'], '.2f', '×')} "
            f"| {_f(s['over_1_device_plain'], '.2f', '×')} | {r['solves']} "
            f"| {r['converged']:.2f} | {_f(r.get('cores_busy'), '.2f')} "
            f"| {_f(r.get('other_cores_busy'), '.2f')} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
