import gc
import os
import resource
from pathlib import Path

# A larger stack for XLA's compiler on the main thread: a worker once segfaulted inside
# backend_compile late in a full run (intermittent; LLVM passes recurse deeply on the large
# vmapped sweeps). The main thread's stack grows up to this limit; subprocesses inherit it.
_soft, _hard = resource.getrlimit(resource.RLIMIT_STACK)
_want = 512 * 2**20 if _hard == resource.RLIM_INFINITY else min(_hard, 512 * 2**20)
if _soft != resource.RLIM_INFINITY and _soft < _want:
    resource.setrlimit(resource.RLIMIT_STACK, (_want, _hard))

# Intermittently a worker aborts inside XLA's compilation without a message; glibc writes its
# heap-check messages to the terminal, not stderr, unless this is set (read when it reports).
os.environ.setdefault("LIBC_FATAL_STDERR_", "1")

import jax  # noqa: E402
import pytest  # noqa: E402

jax.config.update("jax_enable_x64", True)
# One persistent XLA cache per run, shared by the controller, the workers and every process
# they start (the commands, the notebooks): what one of them compiled, another loads instead
# of compiling it again (a test worker that drops its compiled functions, below, too). The
# controller makes it in a temporary folder, passes it on in the environment (JAX reads
# JAX_COMPILATION_CACHE_DIR itself) and removes it at the end (and any left by a run that was
# killed, after a day); JAXSUSP_TEST_CACHE=DIR keeps one across runs, JAXSUSP_TEST_CACHE=off
# runs without (as the suite did until 2026-12-21: a cache write once crashed jaxlib late in
# a long test process, at the time the processes also ran into the memory-mapping cap
# described below). A size limit turns on JAX's file lock (the filelock package): without
# it, JAX writes an entry in place, and a second process could read it half-written. A test
# that needs a cold process sets COLD (its environment) for it.
COLD = {"JAXSUSP_NO_CACHE": "1", "JAX_ENABLE_COMPILATION_CACHE": "false"}
CACHE_ENV = (
    "JAXSUSP_TEST_CACHE",
    "JAX_COMPILATION_CACHE_DIR",
    "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS",
    "JAX_COMPILATION_CACHE_MAX_SIZE",
)
_ENV_BEFORE = {k: os.environ.get(k) for k in CACHE_ENV}
CACHE = os.environ.get("JAXSUSP_TEST_CACHE")
_OWN_CACHE = None
if CACHE is None and "PYTEST_XDIST_WORKER" not in os.environ:
    import shutil
    import tempfile
    import time

    for old in Path(tempfile.gettempdir()).glob("jaxsusp-test-xla-*"):
        try:
            if time.time() - old.stat().st_mtime > 86_400:
                shutil.rmtree(old, ignore_errors=True)
        except OSError:
            pass
    CACHE = _OWN_CACHE = tempfile.mkdtemp(prefix="jaxsusp-test-xla-")
    os.environ["JAXSUSP_TEST_CACHE"] = CACHE  # the workers inherit it
if CACHE and CACHE != "off":
    CACHE = os.path.abspath(CACHE)  # the tests' subprocesses run in other folders
    os.environ["JAXSUSP_TEST_CACHE"] = CACHE
    os.environ["JAX_COMPILATION_CACHE_DIR"] = CACHE
    os.environ["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = "1"
    os.environ["JAX_COMPILATION_CACHE_MAX_SIZE"] = str(16 * 2**30)
    jax.config.update("jax_compilation_cache_dir", CACHE)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    jax.config.update("jax_compilation_cache_max_size", 16 * 2**30)
else:
    os.environ.update(COLD)

# What the cache saved, per process of the suite (not its subprocesses): hits and XLA seconds.
_SAVED = {"hits": 0, "seconds": 0.0}


def _on_event(event, **kwargs):
    if event == "/jax/compilation_cache/cache_hits":
        _SAVED["hits"] += 1


def _on_duration(event, duration, **kwargs):
    if event == "/jax/compilation_cache/compile_time_saved_sec":
        _SAVED["seconds"] += duration


jax.monitoring.register_event_listener(_on_event)
jax.monitoring.register_event_duration_secs_listener(_on_duration)

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"


# --------------------------------------------------------------------------- CPU devices
#
# The files in MULTI_DEVICE shard batches over several CPU devices (the DOE over 4, batched()
# over 2); XLA makes them with --xla_force_host_platform_device_count, read when JAX starts its
# backend, so once per process. Under pytest-xdist one worker (the first to start, or the
# replacement of a crashed one) gets 4 devices and every file of MULTI_DEVICE; the others run
# on one device. Without xdist the one process has 4. The flag is set in pytest_configure,
# before anything starts a backend; the CLI subprocesses a test starts inherit it.

MULTI_DEVICE = ("test_doe.py", "test_solver.py", "test_sweep_transforms.py")
DEVICES = 4
_device_node = []  # the controller's worker with DEVICES devices (at most one, alive)


# The suite is nearly all compilation, so it compiles for compile time, not run time:
# - XLA:CPU's legacy elemental emitters instead of its MLIR fusion emitters: 0.63x the CPU
#   time of the compile (tests/test_eq10_15.py paired with the default, 0.70x wall; peak
#   memory lower);
# - XLA's backend optimisation level 0 on top (LLVM's code generation unoptimised):
#   test_eq10_15.py 0.70x / 0.82x wall (two pairs), test_roll_vertical_force.py 0.77x; the
#   fast subset the same (99 s against 103 s).
# Same results to rounding (IEEE operations either way; every test's tolerance holds), slower
# runs of the compiled code (the five-link sweep 2.8x), which the tests hardly do. Only
# where this jaxlib knows the flags (an unknown XLA flag aborts the process): one probe per
# run, by the controller; JAXSUSP_TEST_XLA_DEFAULTS=1 tests XLA's defaults instead.
FAST_COMPILE = ("--xla_cpu_use_fusion_emitters=false", "--xla_backend_optimization_level=0")


def _fast_compile_flags() -> list:
    if os.environ.get("JAXSUSP_TEST_XLA_DEFAULTS"):
        os.environ["JAXSUSP_XLA_DEFAULTS"] = "1"  # nor jaxsusp's own options (jaxsusp._xla)
        return []
    known = os.environ.get("JAXSUSP_TEST_FAST_COMPILE")
    if known is None:
        import subprocess
        import sys

        try:
            r = subprocess.run(
                [sys.executable, "-c", "import jax; jax.devices()"],
                env={**os.environ, "XLA_FLAGS": " ".join(FAST_COMPILE), "JAX_PLATFORMS": "cpu"},
                capture_output=True,
                timeout=120,
            )
            known = "1" if r.returncode == 0 else "0"
        except subprocess.TimeoutExpired:
            known = "0"
        os.environ["JAXSUSP_TEST_FAST_COMPILE"] = known  # the workers inherit it
    return list(FAST_COMPILE) if known == "1" else []


def pytest_configure(config):
    n = getattr(config, "workerinput", {}).get("jaxsusp_cpu_devices", DEVICES)
    flags = [
        f
        for f in os.environ.get("XLA_FLAGS", "").split()
        if not f.startswith("--xla_force_host_platform_device_count=") and f not in FAST_COMPILE
    ]
    os.environ["XLA_FLAGS"] = " ".join(
        [*flags, *_fast_compile_flags(), f"--xla_force_host_platform_device_count={n}"]
    )


@pytest.hookimpl(optionalhook=True)
def pytest_configure_node(node):
    # Another --dist, or an xdist without the scheduler's methods: 4 devices everywhere.
    if node.config.getvalue("dist") != "loadfile" or not _DeviceScheduling.usable():
        return
    many = not _device_node
    if many:
        _device_node.append(node)
    node.workerinput["jaxsusp_cpu_devices"] = DEVICES if many else 1


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    if node in _device_node:  # its replacement (configured after this) gets the devices
        _device_node.remove(node)
    saved = getattr(node, "workeroutput", {}).get("jaxsusp_cache_saved")
    if saved:  # what the XLA cache saved in that worker (pytest_terminal_summary)
        _SAVED["hits"] += saved["hits"]
        _SAVED["seconds"] += saved["seconds"]


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_make_scheduler(config, log):
    if config.getvalue("dist") != "loadfile" or not _DeviceScheduling.usable():
        return None
    return _DeviceScheduling.make(config, log)


class _DeviceScheduling:
    """pytest-xdist's file-by-file scheduling (``--dist loadfile``), except that the files of
    MULTI_DEVICE go to the worker with the devices. Uses the scheduler's internals (checked
    by usable(); without them every worker gets 4 devices and xdist's own scheduling)."""

    NEEDS = ("_assign_work_unit", "_reschedule", "_pending_of", "schedule")

    @staticmethod
    def usable() -> bool:
        try:
            from xdist.scheduler import LoadFileScheduling
        except ImportError:
            return False
        return all(hasattr(LoadFileScheduling, a) for a in _DeviceScheduling.NEEDS)

    @staticmethod
    def make(config, log):
        from xdist.scheduler import LoadFileScheduling

        class Scheduling(LoadFileScheduling):
            def _takes(self, node, scope) -> bool:
                return Path(scope).name not in MULTI_DEVICE or node in _device_node

            def schedule(self):
                # The device worker first: xdist stops the last ones when files are fewer.
                if self.collection is None:
                    self.assigned_work = dict(
                        sorted(self.assigned_work.items(), key=lambda kv: kv[0] not in _device_node)
                    )
                super().schedule()
                self._release()

            def _assign_work_unit(self, node):
                scope = next((s for s in self.workqueue if self._takes(node, s)), None)
                if scope is not None:
                    self.workqueue.move_to_end(scope, last=False)
                    super()._assign_work_unit(node)

            def _reschedule(self, node):
                super()._reschedule(node)
                self._release()

            def _release(self):
                """Stop a worker that has finished and may take none of the files left."""
                for n in self.nodes:
                    if n.shutting_down or n not in self.registered_collections:
                        continue
                    if self._pending_of(self.assigned_work[n]):
                        continue
                    if not any(self._takes(n, s) for s in self.workqueue):
                        n.shutdown()

        return Scheduling(config, log)


# Longest-running files first: pytest-xdist hands out files in collection order, and the
# notebook run (several minutes in one process) must not be the last file to start. The
# MULTI_DEVICE files lead, so that the device worker starts on them while the other worker
# takes the notebooks.
SLOW_FIRST = ("test_notebooks.py", "test_optimize.py", "test_chrono.py", "test_docs.py")


def pytest_collection_modifyitems(items):
    rank = {name: i for i, name in enumerate(MULTI_DEVICE + SLOW_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


# --------------------------------------------------------------------------- compiled code
#
# Every executable XLA:CPU compiles holds its code in memory mappings of its own (a sweep of
# the double wishbone about 3,000), released only when the executable is dropped. Linux caps a
# process at vm.max_map_count mappings (65,530 by default); past that, mmap fails inside the
# next compilation and the process aborts. A test worker compiling for half an hour reaches it
# (measured: about 3,500 more mappings a minute per worker), which was the intermittent crash
# inside XLA's compilation. After each test, past MAX_MAPPINGS the compiled functions are
# dropped (jax.clear_caches): later tests compile again what they need.

MAX_MAPPINGS = 20_000


def _mappings() -> int:
    try:
        with open("/proc/self/maps") as f:
            return sum(1 for _ in f)
    except OSError:  # not Linux
        return 0


@pytest.fixture(autouse=True)
def _release_compiled_code():
    yield
    if _mappings() > MAX_MAPPINGS:
        jax.clear_caches()
        gc.collect()


# --------------------------------------------------------------------------- worker crashes
#
# jaxlib 0.10.2 intermittently aborts or segfaults inside XLA's compilation
# (docs/limitations.md), killing the xdist worker. xdist then reports the test it was running as
# failed ("worker crashed") and hands the file's unfinished tests, that one included, to a
# fresh worker, which runs them again. A run whose only failures are such crashes, each of
# whose tests then passed in the fresh worker, passes; the summary lists them. A test that
# fails in any other way, or crashes again, fails the run as before.

_CRASHED: set = set()
_OTHER_FAILURES: set = set()
_PASSED: set = set()


def pytest_runtest_logreport(report):
    crash = report.failed and "crashed while running" in str(report.longrepr)
    if crash:
        _CRASHED.add(report.nodeid)
    elif report.failed:
        _OTHER_FAILURES.add(report.nodeid)
    elif report.passed and report.when == "call":
        _PASSED.add(report.nodeid)


def _crashes_recovered() -> bool:
    return bool(_CRASHED) and not _OTHER_FAILURES and _CRASHED <= _PASSED


def pytest_sessionfinish(session, exitstatus):
    if hasattr(session.config, "workerinput"):
        session.config.workeroutput["jaxsusp_cache_saved"] = dict(_SAVED)
        return
    if exitstatus == pytest.ExitCode.TESTS_FAILED and _crashes_recovered():
        session.exitstatus = pytest.ExitCode.OK


def pytest_unconfigure(config):
    if _OWN_CACHE and not hasattr(config, "workerinput"):
        import shutil

        shutil.rmtree(_OWN_CACHE, ignore_errors=True)
        for k, v in _ENV_BEFORE.items():  # a later pytest.main() in this process starts anew
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def pytest_terminal_summary(terminalreporter):
    if CACHE and CACHE != "off":
        terminalreporter.write_line(
            f"XLA cache: {_SAVED['hits']} compilations loaded instead of compiled, "
            f"{_SAVED['seconds']:.0f} s of XLA's compile saved in the test processes that "
            "finished (not counted: their subprocesses, a worker that crashed)"
        )
    if _CRASHED:
        terminalreporter.write_sep("=", "tests whose worker crashed inside XLA's compilation")
        for nodeid in sorted(_CRASHED):
            again = "passed when run again" if nodeid in _PASSED else "did not pass again"
            terminalreporter.write_line(f"{nodeid}: {again}")
        if _crashes_recovered():
            terminalreporter.write_line("every one passed when run again: the run passes")


def pytest_report_header(config):
    return f"XLA_FLAGS: {os.environ.get('XLA_FLAGS', '')}"
