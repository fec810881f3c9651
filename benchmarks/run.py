"""jaxsusp benchmarks: batched sweeps, gradients, and the baseline a user would otherwise write.

``python -m benchmarks`` (or ``python benchmarks/run.py``) measures, in one process and one
run, so every ratio compares figures taken side by side on the same machine:

1. throughput: operating points per second (equilibrium + compliance matrix + every
   characteristic value) of one sweep per template, of ``vmap`` over 1, 16, 256 and 1024
   designs on one device, and of the same batches split over one CPU device per core in
   chunks (``jaxsusp.batched``); tracing and compiling are timed apart from running;
2. gradient: the reverse-mode gradient of a sweep objective with respect to every hardpoint
   coordinate of the axle, as a ratio to the forward sweep, and central finite differences
   of the same compiled forward sweep beside it;
3. baseline: SciPy ``root`` (MINPACK ``hybr``) on the same residual per operating point, the
   compliance matrix by central finite differences of the equilibrium (36 more solves), and
   jaxsusp itself called point by point from Python (no ``scan``, no ``vmap``) and with
   ``jax.disable_jit`` (op by op);
4. peak memory: the XLA buffers of each compiled function and the process's peak RSS.

It prints a table and writes everything as JSON (``--json``). ``--small`` is the CI mode:
one template, 16 designs, two baseline points; with ``--floor X`` it exits 1 when the
batched speed-up over the SciPy baseline is below ``X``. See ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import resource
import statistics
import sys
import threading
import time
from pathlib import Path

os.environ.setdefault("JAXSUSP_NO_CACHE", "1")  # compile times are cold ones
# One CPU device per core, for the batches split over the devices (jaxsusp.batched); the
# single-device figures run on the first. Set before JAX starts; an explicit count is kept.
if "xla_force_host_platform_device_count" not in os.environ.get("XLA_FLAGS", ""):
    _count = f"--xla_force_host_platform_device_count={os.cpu_count() or 1}"
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " " + _count).strip()

import equinox as eqx  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import scipy.optimize  # noqa: E402

jax.config.update("jax_enable_x64", True)  # jaxsusp computes in float64

import jaxsusp  # noqa: E402
from jaxsusp import _equilibrium as E  # noqa: E402
from jaxsusp._compliance import _dof_rows, compliance_matrix  # noqa: E402
from jaxsusp._continuation import RAMP_STEPS, continuation  # noqa: E402
from jaxsusp._sparse import n_colours  # noqa: E402
from jaxsusp._xla import compiler_options  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
TEMPLATES = ("double_wishbone", "macpherson", "multilink_front")
MAX_STEPS = 64
SHARD_CHUNK = 16  # designs per vmap on each device in the batches split over the devices


# --------------------------------------------------------------------------- helpers


def peak_rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def rss_mib() -> float | None:
    """The process's resident memory now (Linux ``/proc``; ``None`` elsewhere)."""
    try:
        resident = int(Path("/proc/self/statm").read_text().split()[1])
    except (OSError, ValueError, IndexError):
        return None
    return resident * os.sysconf("SC_PAGE_SIZE") / 2**20


REPEATS = 100  # calls of one compiled batch for the memory-growth figure
TAIL = 40  # the last calls, over which the growth is read


def memory_growth(compiled, args, what: str) -> dict:
    """Resident memory after each of ``REPEATS`` more calls of a compiled function that has
    run before, and its growth over the last ``TAIL`` of them: a leak (results or buffers
    kept per call) grows linearly throughout, while the allocator settles within the first
    calls (the five-link's 16-design batch: +17 MiB by call 20, +23 more by call 60, then
    flat to within 0.1 MiB up to call 400; 2026-12-24). About 0.3 s per call for the
    five-link's 16 designs: 30 s of the run."""
    with _Watch(what):
        seen = []
        for _ in range(REPEATS):
            jax.block_until_ready(compiled(*args))
            seen.append(rss_mib())
    if seen[0] is None:
        return {"calls": REPEATS, "rss_mib": None, "growth_mib": None}
    return {
        "calls": REPEATS,
        "rss_mib": seen,
        "growth_mib": seen[-1] - seen[-TAIL - 1],
        "growth_from_first_mib": seen[-1] - seen[0],
    }


def machine() -> dict:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "device": str(jax.devices()[0]),
        "compiler_options": compiler_options(),
        "date": datetime.datetime.now().isoformat(timespec="seconds"),
    }


def compile_fn(fn, *args):
    """Trace+lower and compile apart; return (compiled, trace_s, compile_s, xla_mib). With
    jaxsusp's compiler options, as its own compiled functions (``jaxsusp.compiler_options``);
    a function that is compiled already (``jax.jit``'s, e.g. ``batched``'s) with its own."""
    t0 = time.perf_counter()
    jitted = (
        fn if hasattr(fn, "lower") else jax.jit(fn, compiler_options=compiler_options() or None)
    )
    lowered = jitted.lower(*args)
    t1 = time.perf_counter()
    compiled = lowered.compile()
    t2 = time.perf_counter()
    mem = None
    try:
        ma = compiled.memory_analysis()
        mem = (ma.temp_size_in_bytes + ma.argument_size_in_bytes + ma.output_size_in_bytes) / 2**20
    except Exception:  # noqa: BLE001 - not every backend reports it
        pass
    return compiled, t1 - t0, t2 - t1, mem


IDLE_S = float(os.environ.get("JAXSUSP_BENCH_IDLE_S", "120"))  # see _Watch


class _Watch:
    """Ends the process with a message when a compiled call waits while the process does no
    work: less than 1 % of one core over ``IDLE_S`` seconds. That is a hang, not a slow run:
    a ``vmap`` over 1024 designs of the five-link sweep used to never return, both threads of
    XLA's pool waiting inside one batched LAPACK LU each (jaxlib 0.10.2 splits a batched LU
    over that pool and waits for the pieces; the locked spring lengths' 2 x 2 solve, fixed
    2026-12-24, docs/limitations.md). The guard stays for any other such call. The figures
    printed so far stay on the screen; exit code 3."""

    def __init__(self, what: str):
        self.what = what
        self.done = threading.Event()

    def __enter__(self):
        threading.Thread(target=self._watch, daemon=True).start()
        return self

    def __exit__(self, *exc):
        self.done.set()

    def _watch(self):
        step = max(IDLE_S / 12, 0.05)
        samples = [(time.perf_counter(), time.process_time())]
        start = samples[0][0]
        while not self.done.wait(step):
            samples.append((time.perf_counter(), time.process_time()))
            t1, c1 = samples[-1]
            while len(samples) > 2 and t1 - samples[1][0] >= IDLE_S:  # oldest >= IDLE_S back
                samples.pop(0)
            t0, c0 = samples[0]
            if t1 - start >= IDLE_S and c1 - c0 < 0.01 * (t1 - t0):
                print(
                    f"benchmarks: {self.what}: the compiled call has not returned and the "
                    f"process has been idle for {t1 - t0:.0f} s (CPU {c1 - c0:.2f} s): a hang "
                    "in XLA's CPU runtime, not a slow run (see docs/limitations.md). Rerun "
                    "without this batch size, e.g. --batches 1 16 256.",
                    file=sys.stderr,
                    flush=True,
                )
                os._exit(3)


def run_time(compiled, *args, min_time=1.0, max_reps=5, what="a compiled call"):
    """Median wall time of a compiled call (at least one call, more while under min_time),
    and the last output; after one untimed call (a fresh executable's first call also pays
    for setting it up: the five-link's one-sweep figure read 654 op/s without it, 1,094 with
    it). A call that hangs ends the run with a message (:class:`_Watch`)."""
    with _Watch(what):
        jax.block_until_ready(compiled(*args))
        times = []
        while True:
            t = time.perf_counter()
            out = jax.block_until_ready(compiled(*args))
            times.append(time.perf_counter() - t)
            if len(times) >= max_reps or sum(times) >= min_time:
                return statistics.median(times), out


def travel_case(n: int, travel: float = 50.0):
    """Parallel wheel travel from -travel to +travel in n steps, rack held."""
    wt = np.linspace(-travel, travel, n)
    drivers = jax.vmap(lambda w: E.Drivers((w, w), 0.0))(jnp.asarray(wt))
    loads = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (n,) + x.shape), E.Loads())
    return wt, drivers, loads, E.Loads()


def designs(model, b: int, spread_mm: float = 1.0, seed: int = 0):
    """``b`` designs: every hardpoint moved by up to ``spread_mm`` (uniform, each axis)."""
    keys = sorted(model.points)
    rng = np.random.default_rng(seed)
    return {
        k: jnp.asarray(np.asarray(model.points[k]) + rng.uniform(-1, 1, (b, 3)) * spread_mm * 1e-3)
        for k in keys
    }


def with_points(model, pts):
    return eqx.tree_at(lambda m: m.points, model, pts)


# --------------------------------------------------------------------------- 1. throughput


def bench_throughput(name, model, n_steps, batches, log, single=True) -> dict:
    wt, drivers, loads, base = travel_case(n_steps)
    out = {"steps": n_steps, "rows_per_sweep": n_steps + RAMP_STEPS + 4, "batches": {}}

    def one(pts):
        res = continuation(with_points(model, pts), drivers, loads, base, MAX_STEPS)
        return res.values, res.C, res.converged, res.states.steps, res.states.chords

    pts0 = dict(model.points)
    if not single:
        batches_only(out, one, model, n_steps, batches, log, name)
        return out
    compiled, tr, co, mem = compile_fn(one, pts0)
    t, res = run_time(compiled, pts0, what=f"{name}: one sweep")
    ok = bool(np.all(res[2]))
    out["single"] = {
        "trace_s": tr,
        "compile_s": co,
        "run_s": t,
        "points_per_s": n_steps / t,
        "xla_mib": mem,
        "converged": ok,
        **_iterations(res),
    }
    log(f"  {name}: one sweep of {n_steps}: {n_steps / t:8.0f} op/s (compile {tr + co:.0f} s)")
    batches_only(out, one, model, n_steps, batches, log, name)
    return out


def _iterations(res):
    """Mean factorisations (Newton steps) and chord residuals per operating point."""
    return {
        "newton_steps_per_point": float(np.mean(np.asarray(res[3], dtype=float))),
        "chords_per_point": float(np.mean(np.asarray(res[4], dtype=float))),
    }


def batches_only(out, one, model, n_steps, batches, log, name):
    for b in batches:
        pts = designs(model, b)
        compiled, tr, co, mem = compile_fn(jax.vmap(one), pts)
        t, res = run_time(
            compiled, pts, min_time=0.5, max_reps=3, what=f"{name}: vmap over {b} designs"
        )
        conv = float(np.mean(np.asarray(res[2], dtype=float)))  # not float32's mean of bools
        if b == min(batches, key=lambda k: abs(k - 16)):  # a batch that runs in well under 1 s
            out["memory"] = {"designs": b, **memory_growth(compiled, (pts,), f"{name}: memory")}
            g = out["memory"]["growth_mib"]
            log(
                f"  {name}: vmap over {b} designs called {REPEATS} more times: resident memory "
                + (
                    "not measured here"
                    if g is None
                    else f"{g:+.1f} MiB over the last {TAIL} of them "
                    f"({out['memory']['growth_from_first_mib']:+.1f} MiB from the first)"
                )
            )
        out["batches"][str(b)] = {
            "trace_s": tr,
            "compile_s": co,
            "run_s": t,
            "points_per_s": b * n_steps / t,
            "xla_mib": mem,
            "converged_fraction": conv,
            **_iterations(res),
        }
        log(
            f"  {name}: vmap over {b:5d} designs: {b * n_steps / t:8.0f} op/s "
            f"(compile {tr + co:.0f} s, run {t:.2f} s)"
        )
    # The same batches split over the CPU devices, in chunks (jaxsusp.batched).
    devs = jax.devices()
    out["sharded"] = {"devices": len(devs), "chunk": SHARD_CHUNK, "batches": {}}
    for b in batches:
        run = jaxsusp.batched(one, chunk=SHARD_CHUNK)
        bp = run.padded_size(b)
        pts_p = designs(model, bp)
        compiled, tr, co, mem = compile_fn(run.compiled, pts_p)
        t, res = run_time(
            compiled, pts_p, min_time=0.5, max_reps=3, what=f"{name}: {b} designs split"
        )
        conv = float(np.mean(np.asarray(res[2], dtype=float)))
        out["sharded"]["batches"][str(b)] = {
            "padded_to": bp,
            "trace_s": tr,
            "compile_s": co,
            "run_s": t,
            "points_per_s": b * n_steps / t,
            "converged_fraction": conv,
            **_iterations(res),
        }
        log(
            f"  {name}: batched over {len(devs)} devices, chunks of {SHARD_CHUNK}, {b:5d} designs"
            f"{f' (padded to {bp})' if bp != b else ''}: {b * n_steps / t:8.0f} op/s "
            f"(compile {tr + co:.0f} s, run {t:.2f} s)"
        )
    out["peak_rss_mib"] = peak_rss_mib()


# --------------------------------------------------------------------------- 1b. C alone


def bench_compliance(name, model, n_steps, log) -> dict:
    """``jaxsusp.compliance_matrix`` called on its own over the converged states of a sweep:
    ``vmap`` over the states (compile apart from run), and state by state from Python; the
    sweep's own time per operating point beside them (its C comes from the solver's factors,
    so it is not a separate piece there)."""
    wt, drivers, loads, base = travel_case(n_steps)

    def sweep(pts):
        return continuation(with_points(model, pts), drivers, loads, base, MAX_STEPS)

    pts0 = dict(model.points)
    compiled, *_ = compile_fn(sweep, pts0)
    t_sweep, res = run_time(compiled, pts0)
    states = res.states
    vm, tr, co, _ = compile_fn(jax.vmap(compliance_matrix, in_axes=(None, 0)), model, states)
    t_vm, C = run_time(vm, model, states)
    one = jax.tree_util.tree_map(lambda x: x[n_steps // 2], states)
    single, *_ = compile_fn(compliance_matrix, model, one)
    t_one, _ = run_time(single, model, one)
    err = float(jnp.max(jnp.abs(C - res.C)) / jnp.max(jnp.abs(res.C)))
    out = {
        "states": n_steps,
        "vmap_ms_per_state": 1e3 * t_vm / n_steps,
        "vmap_compile_s": tr + co,
        "single_ms": 1e3 * t_one,
        "sweep_ms_per_point": 1e3 * t_sweep / n_steps,
        "max_rel_diff_to_sweep_C": err,
    }
    log(
        f"  {name}: compliance_matrix alone: vmap over {n_steps} states "
        f"{out['vmap_ms_per_state']:.2f} ms/state (compile {tr + co:.0f} s), one state "
        f"{out['single_ms']:.2f} ms; the sweep {out['sweep_ms_per_point']:.2f} ms per operating "
        f"point with its C (C alone vs the sweep's: {err:.0e})"
    )
    return out


# --------------------------------------------------------------------------- 2. gradient


def sweep_objective(model, drivers, loads, base):
    """A sweep objective of the optimiser's kind: squared characteristic values (mm, deg)."""

    def J(delta):
        pts = {k: model.points[k] + delta[k] for k in model.points}
        res = continuation(with_points(model, pts), drivers, loads, base, MAX_STEPS)
        v = res.values
        terms = [v[s][k] for s in ("left", "right") for k in ("r_k_mm", "n_k_mm", "r_e_mm")]
        terms.append(v["left"]["toe_deg"] * 100.0)
        return sum(jnp.mean(x**2) for x in terms)

    return J


def bench_gradient(name, model, n_steps, fd_vars, log) -> dict:
    wt, drivers, loads, base = travel_case(n_steps)
    J = sweep_objective(model, drivers, loads, base)
    delta = {k: jnp.zeros(3) for k in model.points}
    n = 3 * len(delta)
    fwd, ftr, fco, fmem = compile_fn(J, delta)
    grad, gtr, gco, gmem = compile_fn(jax.value_and_grad(J), delta)
    tf, _ = run_time(fwd, delta)
    tg, (_, g) = run_time(grad, delta)
    # Central differences of the same compiled forward sweep, on the `fd_vars` coordinates
    # with the largest gradient (so that the comparison can fail; many have none).
    keys = sorted(delta)
    flat = np.abs(np.asarray([float(g[kk][a]) for kk in keys for a in range(3)]))
    picked = [int(i) for i in np.argsort(-flat, kind="stable")[:fd_vars]]
    h = 1e-6  # m
    t = time.perf_counter()
    fd = []
    for k in picked:
        key, axis = keys[k // 3], k % 3
        e = {kk: jnp.zeros(3) for kk in keys}
        ep = dict(e, **{key: e[key].at[axis].set(h)})
        em = dict(e, **{key: e[key].at[axis].set(-h)})
        fd.append((float(fwd(ep)) - float(fwd(em))) / (2 * h))
    t_fd = (time.perf_counter() - t) / fd_vars * n
    ad = [float(g[keys[k // 3]][k % 3]) for k in picked]
    scale = max(1e-30, max(abs(x) for x in ad))
    fd_err = max(abs(a - b) for a, b in zip(ad, fd)) / scale
    out = {
        "steps": n_steps,
        "variables": n,
        "forward_s": tf,
        "gradient_s": tg,
        "ratio": tg / tf,
        "forward_compile_s": ftr + fco,
        "gradient_trace_s": gtr,
        "gradient_compile_s": gco,
        "gradient_xla_mib": gmem,
        "forward_xla_mib": fmem,
        "fd_gradient_s": t_fd,
        "fd_over_ad": t_fd / tg,
        "fd_vars_measured": fd_vars,
        "fd_vs_ad_max_rel_error": fd_err,
        "peak_rss_mib": peak_rss_mib(),
    }
    log(
        f"  {name}: gradient wrt {n} coordinates: {tg:.2f} s = {tg / tf:.2f} x forward "
        f"({tf:.2f} s); central differences {t_fd:.1f} s ({t_fd / tg:.0f} x)"
    )
    return out


# --------------------------------------------------------------------------- 3. baseline


def _state(model, ref, y, drivers, loads):
    dq, lam, up, phi = E._unpack(model, jnp.asarray(y))
    return E.State(
        poses=E.compose(ref, dq),
        lam=lam,
        vertical_force=up,
        phi_sw=phi,
        drivers=drivers,
        loads=loads,
        result=jnp.array(0),
        residual=jnp.zeros(()),
        steps=jnp.zeros((), int),
        chords=jnp.zeros((), int),
    )


def bench_baseline(name, model, n_points, n_steps, api_points, eager_points, log) -> dict:
    """What a Python user without jaxsusp's batching and AD would write, on the same residual.

    Per operating point: ``scipy.optimize.root(method="hybr")`` (MINPACK, its own
    finite-difference Jacobian) on the solver residual, from the previous point's solution;
    then the compliance matrix by central differences: 36 more ``root`` solves of the
    released residual under +-1 N (N*m) at each of the 18 DOFs. The residual is jaxsusp's own,
    compiled, called with NumPy arrays (a NumPy rewrite would be slower, not faster).
    """
    wt, _, _, _ = travel_case(n_steps)
    res_solve = jax.jit(lambda y, p, R, d, lo: E._residual_solve(y, (model, E.Poses(p, R), d, lo)))
    res_rel = jax.jit(lambda y, st: E.residual_released(model, st, y))
    rows = np.asarray(_dof_rows(model))
    nq = 6 * model.n_bodies
    lo = E.Loads()
    ref = model.design_poses()
    y = np.asarray(E._initial_guess(model, None))
    # Warm up (compile) both residuals outside the timing.
    st0 = _state(model, ref, y, E.Drivers(), lo)
    res_solve(jnp.asarray(y), ref.p, ref.R, E.Drivers(), lo).block_until_ready()
    res_rel(jnp.zeros(nq + E.n_joint_eqs(model)), st0).block_until_ready()
    opts = {"xtol": 1e-12, "maxfev": 20000}
    n_fail = 0
    # From design to the first point (not timed, as jaxsusp's ramp is timed but not counted).
    times, c_err, n_fev = [], [], 0
    pts = list(range(n_points))
    for k in [-1] + pts:
        w = wt[max(k, 0)]
        d = E.Drivers((w, w), 0.0)
        t = time.perf_counter()

        def fs(yy, ref=ref, d=d):
            return np.asarray(res_solve(yy, ref.p, ref.R, d, lo))

        sol = scipy.optimize.root(fs, y, method="hybr", options=opts)
        n_fev += sol.nfev
        n_fail += not sol.success
        st = _state(model, ref, sol.x, d, lo)
        # C by central differences of the released equilibrium.
        y0 = np.concatenate([np.zeros(nq), np.asarray(st.lam) / E.K0])
        C = np.zeros((18, 18))
        for j in range(18):
            h = 1.0  # N or N*m (the EPS boost curve makes the rack visibly non-linear at 10)
            x = []
            for s in (1.0, -1.0):
                ext = np.zeros_like(y0)
                ext[rows[j]] = s * h / E.F0

                def f(yy, ext=ext, st=st):
                    return np.asarray(res_rel(jnp.asarray(yy), st)) + ext

                r = scipy.optimize.root(f, y0, method="hybr", options=opts)
                n_fev += r.nfev
                n_fail += not r.success
                x.append(r.x[rows])
            C[:, j] = (x[0] - x[1]) / (2 * h)
        cv = jaxsusp.characteristics(model, st, jnp.asarray(C))
        jax.block_until_ready(cv)
        dt = time.perf_counter() - t
        if k >= 0:
            times.append(dt)
            Cj = np.asarray(compliance_matrix(model, jaxsusp.solve(model, (w, w))))
            c_err.append(float(np.max(np.abs(C - Cj)) / np.max(np.abs(Cj))))
        ref, y = st.poses, np.concatenate([np.zeros(nq), sol.x[nq:]])
    t_pt = statistics.mean(times)
    out = {
        "scipy_points": n_points,
        "scipy_s_per_point": t_pt,
        "scipy_points_per_s": 1.0 / t_pt,
        "scipy_residual_calls_per_point": n_fev / (n_points + 1),
        "scipy_C_max_rel_error": max(c_err),
        "scipy_solves_flagged_not_converged": n_fail,
        "scipy_solves": 37 * (n_points + 1),
    }
    log(
        f"  {name}: SciPy root + finite-difference C: {1.0 / t_pt:8.2f} op/s "
        f"({t_pt:.2f} s per point; C within {max(c_err):.1e} of jaxsusp's)"
    )
    if not api_points:
        out["peak_rss_mib"] = peak_rss_mib()
        return out
    # jaxsusp called point by point from Python: each call compiled once, no scan, no vmap.
    state = jaxsusp.solve(model, (wt[0], wt[0]))
    state = jaxsusp.solve(model, (wt[0], wt[0]), init=state)  # compiles the continued solve
    jax.block_until_ready(jaxsusp.characteristics(model, state, compliance_matrix(model, state)))
    t = time.perf_counter()
    for w in wt[:api_points]:
        state = jaxsusp.solve(model, (w, w), init=state)
        C = compliance_matrix(model, state)
        jax.block_until_ready(jaxsusp.characteristics(model, state, C))
    t_api = (time.perf_counter() - t) / api_points
    out["api_points"] = api_points
    out["api_points_per_s"] = 1.0 / t_api
    log(f"  {name}: jaxsusp point by point (no scan/vmap): {1.0 / t_api:8.1f} op/s")
    if eager_points:
        with jax.disable_jit():
            t = time.perf_counter()
            for w in wt[:eager_points]:
                st = jaxsusp.solve(model, (w, w), init=state, throw=False)
                C = compliance_matrix(model, st)
                jax.block_until_ready(jaxsusp.characteristics(model, st, C))
            t_eager = (time.perf_counter() - t) / eager_points
        out["eager_points"] = eager_points
        out["eager_points_per_s"] = 1.0 / t_eager
        log(f"  {name}: jaxsusp op by op (jax.disable_jit): {1.0 / t_eager:8.3f} op/s")
    out["peak_rss_mib"] = peak_rss_mib()
    return out


# --------------------------------------------------------------------------- driver


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.split("\n")[0])
    ap.add_argument("--small", action="store_true", help="CI mode: one template, 16 designs")
    ap.add_argument("--templates", nargs="+", choices=TEMPLATES, help="default: all (small: one)")
    ap.add_argument(
        "--batches", type=int, nargs="+", help="designs per vmap (default 1 16 256 1024)"
    )
    ap.add_argument("--steps", type=int, default=41, help="steps per sweep (default 41)")
    ap.add_argument(
        "--json", type=Path, help="write the results here (default benchmarks/results/)"
    )
    ap.add_argument("--floor", type=float, help="exit 1 if batched / SciPy speed-up is below this")
    ap.add_argument("--no-gradient", action="store_true")
    ap.add_argument("--markdown", type=Path, metavar="JSON", help="print a results file as tables")
    a = ap.parse_args(argv)
    if a.markdown:
        try:
            print(markdown(json.loads(a.markdown.read_text())))
        except (OSError, ValueError, KeyError) as e:
            print(f"benchmarks: cannot read {a.markdown}: {e}", file=sys.stderr)
            return 2
        return 0
    small = a.small
    templates = a.templates or (("double_wishbone",) if small else TEMPLATES)
    batches = a.batches or ([16] if small else [1, 16, 256, 1024])
    steps = 11 if small and a.steps == 41 else a.steps
    if steps < 2 or any(b < 1 for b in batches):
        print("benchmarks: --steps must be >= 2 and --batches >= 1", file=sys.stderr)
        return 2

    def log(msg):
        print(msg, flush=True)

    results = {"mode": "small" if small else "full", "machine": machine(), "templates": {}}
    log(
        f"jaxsusp benchmarks ({results['mode']}) on {results['machine']['cpu']}, "
        f"{results['machine']['cores']} cores, JAX {jax.__version__}"
    )
    t_all = time.perf_counter()
    for name in templates:
        model = jaxsusp.load(ROOT / "configs" / f"{name}.toml")
        r = {
            "bodies": model.n_bodies,
            "unknowns": E.n_unknowns(model),
            "unknowns_full": 6 * model.n_bodies + E.n_joint_eqs(model) + 3,
            "jacobian_colours": n_colours(model),
        }
        log(
            f"{name}: {r['unknowns']} unknowns (reduced coordinates; {r['unknowns_full']} in the "
            f"full formulation, whose Jacobian takes {r['jacobian_colours']} directions)"
        )
        # Resident memory after each part: what the run holds as it goes (its compiled
        # functions), beside the growth over repeated calls of one of them (throughput).
        r["rss_mib_after"] = {}
        r["throughput"] = bench_throughput(name, model, steps, batches, log, single=not small)
        r["rss_mib_after"]["throughput"] = rss_mib()
        if not small:
            r["compliance"] = bench_compliance(name, model, steps, log)
            r["rss_mib_after"]["compliance"] = rss_mib()
        if not (small or a.no_gradient):
            r["gradient"] = bench_gradient(name, model, steps, 6, log)
            r["rss_mib_after"]["gradient"] = rss_mib()
        r["baseline"] = bench_baseline(
            name,
            model,
            n_points=2 if small else 4,
            n_steps=steps,
            api_points=0 if small else steps,
            eager_points=1 if (not small and name == "multilink_front") else 0,
            log=log,
        )
        best = max(v["points_per_s"] for v in r["throughput"]["batches"].values())
        base = r["baseline"]
        single = r["throughput"].get("single", {}).get("points_per_s")
        r["ratios"] = {"batched_over_scipy": best / base["scipy_points_per_s"]}
        if single:
            r["ratios"]["single_sweep_over_scipy"] = single / base["scipy_points_per_s"]
        if "api_points_per_s" in base:
            r["ratios"]["batched_over_api_loop"] = best / base["api_points_per_s"]
            r["ratios"]["single_sweep_over_api_loop"] = single / base["api_points_per_s"]
        if "eager_points_per_s" in base:
            r["ratios"]["batched_over_eager"] = best / base["eager_points_per_s"]
        r["rss_mib_after"]["baseline"] = rss_mib()
        results["templates"][name] = r
        jax.clear_caches()
    results["total_s"] = time.perf_counter() - t_all
    results["peak_rss_mib"] = peak_rss_mib()
    print_table(results, log)
    path = a.json or (
        ROOT / "benchmarks" / "results" / f"{results['mode']}-{time.strftime('%Y%m%d-%H%M%S')}.json"
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(results, indent=2))
    tmp.replace(path)
    log(f"wrote {path}")
    if a.floor is not None:
        worst = min(r["ratios"]["batched_over_scipy"] for r in results["templates"].values())
        if worst < a.floor:
            log(f"FAIL: batched speed-up over the SciPy baseline {worst:.1f}x < floor {a.floor}x")
            return 1
        log(f"ok: batched speed-up over the SciPy baseline {worst:.1f}x >= floor {a.floor}x")
    return 0


def _f(x, fmt, unit=""):
    return "–" if x is None else format(x, fmt) + unit


def print_table(results, log):
    log("")
    log(
        f"{'template':16s} {'1 sweep':>8s} {'best vmap':>13s} {'best split':>13s}"
        f" {'SciPy+FD':>9s} {'API loop':>9s}"
        f" {'vmap/SciPy':>10s} {'grad/fwd':>8s} {'compile':>7s} {'peak RSS':>9s}"
    )
    for name, r in results["templates"].items():
        th, base = r["throughput"], r["baseline"]
        best = max(th["batches"].items(), key=lambda kv: kv[1]["points_per_s"])
        single = th.get("single")
        compile_s = single["trace_s"] + single["compile_s"] if single else None
        log(
            f"{name:16s} {_f(single and single['points_per_s'], '6.0f', '/s'):>8s}"
            f" {best[1]['points_per_s']:6.0f}/s@{best[0]:<5s}"
            f" {_best_split(th):>13s}"
            f" {base['scipy_points_per_s']:7.2f}/s"
            f" {_f(base.get('api_points_per_s'), '7.1f', '/s'):>9s}"
            f" {r['ratios']['batched_over_scipy']:9.0f}x"
            f" {_f(r.get('gradient', {}).get('ratio'), '7.2f', 'x'):>8s}"
            f" {_f(compile_s, '5.0f', ' s'):>7s} {th['peak_rss_mib']:6.0f} MiB"
        )
    log("(op/s: operating points per second, each the equilibrium, the 18 x 18 compliance")
    log(" matrix and every characteristic value; compile: tracing + XLA compile of one sweep,")
    log(" not in op/s; split: the batch over every CPU device in chunks, jaxsusp.batched)")


def _best_split(th) -> str:
    sh = th.get("sharded", {}).get("batches")
    if not sh:
        return "–"
    k, v = max(sh.items(), key=lambda kv: kv[1]["points_per_s"])
    return f"{v['points_per_s']:6.0f}/s@{k:<5s}"


def markdown(results) -> str:
    """The README's tables from a results file."""
    m = results["machine"]
    lines = [
        f"Measured {m['date'][:10]} on {m['cpu']}, {m['cores']} cores, {m['device']}, "
        f"JAX {m['jax']}, Python {m['python']} ({results['mode']} run, "
        f"{results['total_s'] / 60:.0f} min).",
        "",
        "| template | unknowns | Newton steps / chords per point | 1 sweep | vmap 1 | vmap 16 "
        "| vmap 256 | vmap 1024 | compile (1 sweep / vmap) | XLA buffers (largest vmap) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in results["templates"].items():
        th = r["throughput"]
        b = th["batches"]
        cells = [
            f"{b[k]['points_per_s']:.0f}" if k in b else "–" for k in ("1", "16", "256", "1024")
        ]
        s1 = th.get("single")
        comp_1 = s1["trace_s"] + s1["compile_s"] if s1 else None
        comp_b = max(v["trace_s"] + v["compile_s"] for v in b.values())
        big = b[max(b, key=int)]
        it = s1 if s1 and "newton_steps_per_point" in s1 else big
        iters = (
            f"{it['newton_steps_per_point']:.2f} / {it['chords_per_point']:.2f}"
            if "newton_steps_per_point" in it
            else f"({r['jacobian_colours']} directions)"
        )
        unknowns = (
            f"{r['unknowns']} (full {r['unknowns_full']})"
            if "unknowns_full" in r
            else r["unknowns"]
        )
        lines.append(
            f"| {name} | {unknowns} | {iters} "
            f"| {_f(s1 and s1['points_per_s'], '.0f')} | "
            + " | ".join(cells)
            + f" | {_f(comp_1, '.0f', ' s')} / {comp_b:.0f} s"
            + f" | {_f(big['xla_mib'], '.0f', ' MiB')} |"
        )
    split = {
        n: r["throughput"]["sharded"]
        for n, r in results["templates"].items()
        if r["throughput"].get("sharded", {}).get("batches")
    }
    if split:
        first = next(iter(split.values()))
        lines += [
            "",
            f"Batches split over {first['devices']} CPU devices, {first['chunk']} designs per "
            "chunk (`jaxsusp.batched`), op/s (compile):",
            "",
            "| template | 16 | 256 | 1024 | converged |",
            "|---|---|---|---|---|",
        ]
        for name, sh in split.items():
            b = sh["batches"]
            cells = [
                f"{b[k]['points_per_s']:.0f} ({b[k]['trace_s'] + b[k]['compile_s']:.0f} s)"
                if k in b
                else "–"
                for k in ("16", "256", "1024")
            ]
            conv = min(v["converged_fraction"] for v in b.values())
            lines.append(f"| {name} | " + " | ".join(cells) + f" | {conv:.0%} |")
    lines += [
        "",
        "| template | SciPy + FD C | jaxsusp per point (API loop) | op by op (no jit) "
        "| batched / SciPy | 1 sweep / SciPy | batched / API loop |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in results["templates"].items():
        base, ra = r["baseline"], r["ratios"]
        lines.append(
            f"| {name} | {base['scipy_points_per_s']:.2f} op/s "
            f"| {_f(base.get('api_points_per_s'), '.0f', ' op/s')} "
            f"| {_f(base.get('eager_points_per_s'), '.3f', ' op/s')} "
            f"| {ra['batched_over_scipy']:.0f}× "
            f"| {_f(ra.get('single_sweep_over_scipy'), '.0f', '×')} "
            f"| {_f(ra.get('batched_over_api_loop'), '.1f', '×')} |"
        )
    if any(r.get("compliance") for r in results["templates"].values()):
        lines += [
            "",
            "| template | `vmap(compliance_matrix)` over a sweep's states | its compile "
            "| one state at a time | the sweep, per operating point (C included) |",
            "|---|---|---|---|---|",
        ]
        for name, r in results["templates"].items():
            c = r.get("compliance")
            if c:
                lines.append(
                    f"| {name} | {c['vmap_ms_per_state']:.2f} ms/state "
                    f"| {c['vmap_compile_s']:.0f} s | {c['single_ms']:.2f} ms "
                    f"| {c['sweep_ms_per_point']:.2f} ms |"
                )
    if not any(r.get("gradient") for r in results["templates"].values()):
        return "\n".join(lines)
    lines += [
        "",
        "| template | variables | forward | gradient | gradient / forward "
        "| FD gradient | FD / AD | gradient compile | peak XLA buffers (grad) | peak RSS |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in results["templates"].items():
        g = r.get("gradient")
        if not g:
            continue
        lines.append(
            f"| {name} | {g['variables']} | {g['forward_s']:.2f} s | {g['gradient_s']:.2f} s | "
            f"{g['ratio']:.2f}× | {g['fd_gradient_s']:.0f} s | {g['fd_over_ad']:.0f}× | "
            f"{g['gradient_trace_s'] + g['gradient_compile_s']:.0f} s | "
            f"{g['gradient_xla_mib']:.0f} MiB | {g['peak_rss_mib']:.0f} MiB |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
