"""Ctrl-C in every command (a real SIGINT to a subprocess), the progress shown while a command
compiles, and the filter that keeps XLA's "Very slow compile?" banner from users."""

import csv
import hashlib
import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import time

import pytest

import jaxsusp
from conftest import COLD, CONFIGS, ROOT
from helpers import run_cli

DW = CONFIGS / "double_wishbone.toml"


def _start(args, cwd):
    env = {**os.environ, **COLD, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", *map(str, args)],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_for(cond, proc, timeout):
    t0 = time.monotonic()
    while not cond():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < timeout, f"not reached in {timeout} s"
        time.sleep(0.2)


def _interrupt(proc, within: float):
    """SIGINT; the exit code, stdout, stderr and the seconds it took to stop."""
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=within + 60)
    return proc.returncode, out, err, time.monotonic() - t0


def _clean(err: str):
    assert "Traceback" not in err, err
    assert "Exception ignored" not in err, err


@pytest.mark.slow
def test_sweep_ctrl_c_keeps_finished_cases_and_resumes(tmp_path):
    out = tmp_path / "out"
    # The roll & vertical force case compiles its own kernel after parallel travel is
    # written: the interrupt lands while it compiles.
    proc = _start(
        ["jaxsusp.sweep", DW, "--loadcase", "parallel_travel", "roll_vertical_force"]
        + ["--steps", "3", "--out", out, "--no-plots"],
        tmp_path,
    )
    _wait_for(lambda: (out / "parallel_travel.json").is_file(), proc, timeout=600)
    code, stdout, err, took = _interrupt(proc, within=10)
    assert code == 130, (stdout, err)
    assert took < 10, took  # at once, not when the compilation returns
    _clean(err)
    assert "interrupted: 1 of 2 load cases are in" in err and "--resume" in err, err
    # The finished case is whole; the one that was running left nothing behind.
    with open(out / "parallel_travel.csv") as fh:
        assert len(list(csv.DictReader(fh))) == 3
    assert json.loads((out / "parallel_travel.json").read_text())["name"] == "parallel_travel"
    assert sorted(p.name for p in out.iterdir()) == [
        "parallel_travel.csv",
        "parallel_travel.json",
        "parallel_travel_compliance.npy",
    ]
    r = run_cli(
        "sweep", DW, "--loadcase", "parallel_travel", "--steps", "3", "--out", out, "--resume"
    )
    assert r.returncode == 0 and "skipped (--resume)" in r.stdout, r.stdout + r.stderr


@pytest.mark.parametrize(
    "args, says, left",
    [
        (["jaxsusp.sweep", DW, "--steps", "3", "--out", "out"], "0 of 13 load cases", []),
        (
            ["jaxsusp.optimize", CONFIGS / "multilink_front.toml", "--out", "out"],
            "interrupted before the first iteration; nothing written",
            [],
        ),
        (
            ["jaxsusp.paper", "--config", CONFIGS / "multilink_front.toml", "--out", "out"],
            "interrupted before anything was written",
            [],
        ),
        (
            ["jaxsusp.doe", CONFIGS / "multilink_front.toml", "--samples", "8", "--out", "out"],
            "interrupted: 0 of 8 samples are written",
            ["study.json"],  # what the study is, so that the same command goes on
        ),
    ],
    ids=["sweep", "optimize", "paper", "doe"],
)
def test_ctrl_c_while_compiling_stops_at_once(args, says, left, tmp_path):
    proc = _start(args, tmp_path)
    # The progress line of the compiling stage is up within seconds of the start.
    line = ""
    t0 = time.monotonic()
    while "compiling" not in line:
        line = proc.stdout.readline()
        assert line or proc.poll() is None, proc.communicate()
    assert time.monotonic() - t0 < 120
    time.sleep(2)  # tracing
    code, stdout, err, took = _interrupt(proc, within=10)
    assert code == 130, (stdout, err)
    assert took < 10, took  # at once, not when the compilation returns
    _clean(err)
    assert says in err, err
    written = sorted(p.name for p in (tmp_path / "out").rglob("*") if p.is_file())
    assert written == left, written


@pytest.mark.slow
def test_doe_ctrl_c_after_a_batch_keeps_it_and_says_how_to_go_on(tmp_path):
    out = tmp_path / "out"
    proc = _start(
        # More batches than run before the interrupt (a batch takes about 30 ms).
        ["jaxsusp.doe", CONFIGS / "multilink_front.toml", "--samples", "2048", "--batch", "2"]
        + ["--out", out, "--no-plots"],
        tmp_path,
    )
    _wait_for(lambda: any((out / "chunks").glob("part-*.csv")), proc, timeout=600)
    code, stdout, err, took = _interrupt(proc, within=10)
    assert code == 130, (stdout, err)
    assert took < 10, took
    _clean(err)
    assert "interrupted" in err and "run the same command to go on" in err, err
    # Every chunk on disk is whole, and the merged results hold exactly their rows.
    size = re.search(r"batches of (\d+) on", stdout)  # --batch is per device
    assert size, stdout
    chunks = sorted((out / "chunks").glob("part-*.csv"))
    rows = []
    for c in chunks:
        with open(c) as fh:
            part = list(csv.DictReader(fh))
        assert len(part) == int(size.group(1)), (c, len(part))
        rows += part
    with open(out / "results.csv") as fh:
        merged = list(csv.DictReader(fh))
    assert sorted(r["sample"] for r in merged) == sorted(r["sample"] for r in rows)
    assert 0 < len(merged) < 2048
    assert f"{len(merged)} of 2048 samples are written" in err, err
    assert not list((out / "chunks").glob("*.tmp*")), "a partial chunk was left"


@pytest.mark.slow
def test_optimize_ctrl_c_between_iterations_keeps_the_best_design(tmp_path):
    # Adam with a tiny step: the run would go on for thousands of iterations; a checkpoint
    # after every one.
    text = (CONFIGS / "multilink_front.toml").read_text()
    old = 'method = "lbfgs"            # or "adam"\niterations = 60\ncheckpoint_every = 5\n'
    assert old in text
    cfg = tmp_path / "long.toml"
    cfg.write_text(
        text.replace(
            old,
            'method = "adam"\nlearning_rate = 1e-9\niterations = 100000\ncheckpoint_every = 1\n'
            "stop_when_met = false\ngtol = 0.0\n",
        )
    )
    out = tmp_path / "out"
    proc = _start(["jaxsusp.optimize", cfg, "--out", out], tmp_path)
    _wait_for(lambda: (out / "checkpoint.pkl").is_file(), proc, timeout=600)
    time.sleep(1)  # a few more iterations
    code, stdout, err, took = _interrupt(proc, within=10)
    assert code == 130, (stdout, err)
    assert took < 10, took
    _clean(err)
    m = re.search(r"interrupted at iteration (\d+); the best design so far is written", err)
    assert m and "--resume" in err, err
    for name in ("long_optimized.toml", "history.csv", "summary.md", "checkpoint.pkl"):
        assert (out / name).is_file(), name
    # The history holds iterations 0 .. N, the checkpoint is at N, the design loads.
    from jaxsusp._optimize import load_checkpoint

    n = int(m.group(1))
    with open(out / "history.csv") as fh:
        assert [int(r["iteration"]) for r in csv.DictReader(fh)] == list(range(n + 1))
    digest = hashlib.sha256(cfg.read_bytes()).hexdigest() + ":adam"
    assert load_checkpoint(out / "checkpoint.pkl", digest)["iteration"] == n
    jaxsusp.load(out / "long_optimized.toml")


def test_xla_slow_compile_banner_is_filtered_and_other_native_output_kept(tmp_path):
    # What XLA's compiler writes to file descriptor 2 after two minutes of compiling, with
    # real native output around it; Python's own stderr is untouched.
    script = textwrap.dedent(
        """
        import os, sys, time
        from jaxsusp.cli._common import run_command

        def main():
            os.write(2, b"E1221 03:30:00.1 123 slow_operation_alarm.cc:73] \\n"
                        b"********************************\\n"
                        b"[Compiling module jit_f] Very slow compile? If you want to file a "
                        b"bug, run with envvar XLA_FLAGS=--xla_dump_to=/tmp/foo and attach "
                        b"the results.\\n"
                        b"********************************\\n")
            os.write(2, b"F1221 03:30:01.2 123 cpu_compiler.cc:9] a real native error\\n")
            print("python stderr", file=sys.stderr)
            print("stdout")
            return 0

        run_command(main)
        """
    )
    r = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, timeout=120
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout == "stdout\n"
    assert "Very slow compile" not in r.stderr and "****" not in r.stderr, r.stderr
    assert "slow_operation_alarm" not in r.stderr
    assert "a real native error" in r.stderr and "python stderr" in r.stderr


def test_native_output_of_a_crash_is_not_lost_in_the_filter():
    # The process dies at once (as when XLA aborts): what it wrote to file descriptor 2
    # just before still reaches the terminal, since the filter is another process.
    script = textwrap.dedent(
        """
        import os
        from jaxsusp.cli._common import run_command

        def main():
            os.write(2, b"F1221 03:30:01.2 123 cpu_compiler.cc:9] Check failed: crash report\\n")
            os.abort()

        run_command(main)
        """
    )
    r = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, cwd=ROOT, timeout=120
    )
    assert r.returncode == -signal.SIGABRT, (r.returncode, r.stderr)
    assert "Check failed: crash report" in r.stderr, r.stderr


def test_progress_shows_stage_elapsed_time_and_remaining(capsys):
    from jaxsusp.cli._common import Bar, clock, ticking

    bar = Bar(width=10, every=0.3)
    assert not bar.tty  # captured
    bar.stage("tracing and compiling", 4)
    time.sleep(2.5)  # nothing drawn: a "still running" line every `every` seconds
    bar.draw(1, 4, "a")
    time.sleep(0.2)
    bar.draw(2, 4, "b")
    bar.close("done")
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("  [..........] 0/4  tracing and compiling  0 s")
    assert any("still running" in line and "compiling" in line for line in out[1:-3])
    assert "1/4  a" in out[-3] and "left" not in out[-3]  # one count: no rate yet
    assert "2/4  b" in out[-2] and "left" in out[-2]  # about 0.4 s left
    assert out[-1] == "  done"
    with ticking("compiling the objective", every=0.3):
        time.sleep(2.5)
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "  compiling the objective ... 0 s"
    assert "still running" in out[1]
    assert out[-1].startswith("  compiling the objective: done in")
    assert [clock(5), clock(65), clock(3725)] == ["5 s", "1 min 05 s", "1 h 02 min"]


def test_a_case_whose_write_fails_leaves_none_of_its_files(tmp_path, monkeypatch):
    # A write that fails after the CSV and the matrices (here: the plot) removes them, and an
    # earlier run's manifest of the case is gone, so --resume does not take it for done.
    import numpy as np

    from jaxsusp import _plots, loadcase
    from jaxsusp.cli import sweep

    case = loadcase("travel", "parallel_travel", -10.0, 10.0, 3)
    (tmp_path / "travel.json").write_text("{}")  # an earlier run's
    (tmp_path / "other.csv").write_text("kept")

    def broken(*args, **kw):
        raise OSError("disk full")

    monkeypatch.setattr(_plots, "plot_case", broken)
    values = {"left": {}, "right": {}, "axle": {}, "rack": {}}
    with pytest.raises(OSError, match="disk full"):
        sweep.write_case(tmp_path, case, values, None, np.zeros((3, 18, 18)), True, "", {})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["other.csv"]


def test_an_interrupt_inside_a_gc_callback_is_raised_at_the_next_step():
    # Python ignores an exception raised in a garbage-collection callback (JAX has one): the
    # handler then only sets the flag, and the command's next progress call raises it.
    import gc

    from jaxsusp.cli import _common

    seen = {}

    def callback(phase, info):
        if "how" not in seen:
            try:
                _common._on_sigint(signal.SIGINT, sys._getframe())
            except KeyboardInterrupt:
                seen["how"] = "raised"
            else:
                seen["how"] = "deferred"

    gc.callbacks.append(callback)
    try:
        gc.collect()
    finally:
        gc.callbacks.remove(callback)
    try:
        assert seen["how"] == "deferred"
        with pytest.raises(KeyboardInterrupt):
            _common.check_interrupt()
        _common.check_interrupt()  # raised once
    finally:
        _common.INTERRUPT.clear()
        _common._caught.clear()
    try:  # anywhere else: at once
        with pytest.raises(KeyboardInterrupt):
            _common._on_sigint(signal.SIGINT, sys._getframe())
    finally:
        _common.INTERRUPT.clear()
        _common._caught.clear()
