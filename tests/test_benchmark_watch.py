"""The benchmark runner ends a run whose compiled call hangs (the process idle while it waits)
with a message and exit code 3, and leaves a slow but working call alone; its memory-growth
figure shows a call that keeps memory and not one that does not."""

import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT

PRELUDE = """
import time
import jax.numpy as jnp
import benchmarks.run as r
r.IDLE_S = 0.6
"""


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", PRELUDE + code],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_an_idle_wait_ends_the_run_with_a_message():
    r = _run(
        "r.run_time(lambda: (time.sleep(60), jnp.zeros(()))[1], what='five: vmap over 9 designs')\n"
        "print('returned')\n"
    )
    assert r.returncode == 3, (r.returncode, r.stderr[-2000:])
    assert "returned" not in r.stdout
    assert "five: vmap over 9 designs: the compiled call has not returned" in r.stderr
    assert "--batches" in r.stderr


def test_a_busy_call_is_not_a_hang():
    r = _run(
        "def busy():\n"
        "    t = time.process_time()\n"
        "    while time.process_time() - t < 2.0:\n"
        "        pass\n"
        "    return jnp.ones(())\n"
        "med, out = r.run_time(busy, max_reps=1, what='busy')\n"
        "print('returned', float(out), med > 1.9)\n"
    )
    assert r.returncode == 0, (r.returncode, r.stderr[-2000:])
    assert "returned 1.0 True" in r.stdout
    assert "has not returned" not in r.stderr


@pytest.mark.skipif(not Path("/proc/self/statm").exists(), reason="resident memory: Linux /proc")
def test_memory_growth_shows_a_leak_and_no_growth_without_one():
    # A call that keeps 2 MiB per call grows by about 2 MiB x 40 calls over the last 40 of
    # the 100; one that keeps nothing stays within a few MiB.
    r = _run(
        "import numpy as np\n"
        "kept = []\n"
        "def leaky():\n"
        "    kept.append(np.ones(2**18))\n"
        "    return jnp.zeros(())\n"
        "grew = r.memory_growth(leaky, (), 'leaky')['growth_mib']\n"
        "flat = r.memory_growth(lambda: jnp.zeros(()), (), 'flat')['growth_mib']\n"
        "print('growth', grew, flat)\n"
    )
    assert r.returncode == 0, (r.returncode, r.stderr[-2000:])
    grew, flat = map(float, r.stdout.split("growth", 1)[1].split())
    assert 70 < grew < 95, grew
    assert abs(flat) < 4, flat
