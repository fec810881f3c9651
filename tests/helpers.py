"""Shared test helpers: references computed independently of the code under test."""

import warnings
from pathlib import Path

import jax.numpy as jnp

import jaxsusp
from jaxsusp._rotation import log_so3


def wheel_displacement(state_a, state_b, body):
    """[translation (m); small rotation (rad, global)] of a body from state a to b."""
    dp = state_b.poses.p[body] - state_a.poses.p[body]
    dr = log_so3(state_b.poses.R[body] @ state_a.poses.R[body].T)
    return jnp.concatenate([dp, dr])


ROOT = Path(__file__).resolve().parents[1]


def load_named(name):
    """A shipped config (``*.toml`` under ``configs/``) or a Chrono file under
    ``data/chrono/`` (its import warnings silenced), by file name."""
    if name.endswith(".toml"):
        return jaxsusp.load(ROOT / "configs" / name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return jaxsusp.load(ROOT / "data" / "chrono" / name)


def run_cli(command: str, *args, cwd=None):
    """A command (``jaxsusp.cli.<command>``) run in this process, as ``python -m jaxsusp
    <command> args`` would run it: a ``CompletedProcess`` with its exit code, stdout and
    stderr. In-process, the command reuses what this test process has compiled (one
    subprocess smoke test per command checks the real entry point)."""
    import contextlib
    import io
    import subprocess

    from jaxsusp import cli

    argv = [str(a) for a in args]
    out, err = io.StringIO(), io.StringIO()
    with contextlib.ExitStack() as stack:
        if cwd is not None:
            stack.enter_context(contextlib.chdir(cwd))
        stack.enter_context(contextlib.redirect_stdout(out))
        stack.enter_context(contextlib.redirect_stderr(err))
        try:
            code = cli.command(command)(argv)
        except SystemExit as exc:  # argparse
            code = exc.code if isinstance(exc.code, int) else 2
    return subprocess.CompletedProcess(argv, code, out.getvalue(), err.getvalue())
