"""Fitting a physical axle to measured K&C data: ``[fit]`` variables, weighted residuals,
optimistix's Levenberg--Marquardt and what the data determine.

The residual of channel ``c`` at step ``i`` of its test is ``r = (m_i - y_i) / sigma_c``: the
model's value ``m`` (the batched sweep of every test at the file's input values, one compiled
function) minus the measurement ``y``, over the channel's stated repeatability (or, when none
is stated, 1 % of the channel's measured range). A channel with ``offset = true`` has its mean
removed from ``r`` (a fitted constant offset, eliminated exactly). An optional robust loss
(``soft_l1``, ``cauchy``) rescales each residual. The parameters are the ``[optimize]``
variable kinds (hardpoints linear between their bounds, rates and curve scales in log space,
all mapped to ``z`` in [0, 1]); a bound is held by a steep penalty residual that is zero inside
it (so the covariance is that of the data alone).

:func:`analyse` reads the Jacobian at the fit: Gauss--Newton covariance ``s^2 (J^T J)^-1``
(``s^2`` = chi^2 / degrees of freedom unless ``absolute_sigma``), standard errors and 95 %
intervals (Student's t) in the parameters' units (rates: log-normal intervals), correlations,
and what the tests cannot determine: a parameter no test is sensitive to, and near-zero
singular values of the column-normalised Jacobian with the combination of parameters that
does not change the data.
"""

from __future__ import annotations

import dataclasses
import math
import pickle
import time
from pathlib import Path
from typing import TYPE_CHECKING

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from ._config import ConfigError, Section
from ._continuation import continuation
from ._files import replacing
from ._loadcases import stacked, unsteered_problem
from ._xla import jit, plain_jit

if TYPE_CHECKING:
    from ._design import Design

LOSSES = ("linear", "soft_l1", "cauchy")
SETTINGS_KEYS = (
    "variable",
    "box",
    "iterations",
    "rtol",
    "atol",
    "loss",
    "loss_scale",
    "absolute_sigma",
    "undetermined_tol",
)
PENALTY = 1e4  # weight of a bound's penalty residual per unit of z outside [0, 1]
FAILED = 1e6  # residual of every row when a step of a test does not converge


@dataclasses.dataclass(frozen=True)
class FitSettings:
    iterations: int = 40
    rtol: float = 1e-10
    atol: float = 1e-10
    loss: str = "linear"
    loss_scale: float = 3.0  # residual (in sigma) where a robust loss starts to bend
    absolute_sigma: bool = False  # True: the stated sigmas are exact (covariance not rescaled)
    undetermined_tol: float = 1e-6  # relative singular value below which a direction is unknown


def parse_fit_settings(sec: Section) -> FitSettings:
    sec.check_keys(SETTINGS_KEYS)
    d = FitSettings()
    it = sec.data.get("iterations", d.iterations)
    if isinstance(it, bool) or not isinstance(it, int) or it < 0:
        raise sec.error("iterations", f"expected an integer >= 0, got {it!r}")
    tol = sec.number("undetermined_tol", default=d.undetermined_tol, positive=True)
    if tol >= 1.0:
        raise sec.error("undetermined_tol", f"expected a fraction below 1, got {tol:g}")
    return FitSettings(
        iterations=it,
        rtol=sec.number("rtol", default=d.rtol, positive=True),
        atol=sec.number("atol", default=d.atol, positive=True),
        loss=sec.string("loss", default=d.loss, choices=LOSSES),
        loss_scale=sec.number("loss_scale", default=d.loss_scale, positive=True),
        absolute_sigma=sec.boolean("absolute_sigma", d.absolute_sigma),
        undetermined_tol=tol,
    )


def _robust(r, loss: str, c: float):
    """Residuals rescaled so that their sum of squares is ``sum rho((r/c)^2) c^2``."""
    if loss == "linear":
        return r
    s = (r / c) ** 2
    if loss == "soft_l1":  # rho(s) = 2 (sqrt(1 + s) - 1)
        ratio = 2.0 / (jnp.sqrt(1.0 + s) + 1.0)
    else:  # cauchy: rho(s) = log(1 + s)
        small = s < 1e-8
        ratio = jnp.where(small, 1.0 - 0.5 * s, jnp.log1p(s) / jnp.where(small, 1.0, s))
    return r * jnp.sqrt(ratio)


class FitProblem(eqx.Module):
    """Measured tests and the design variables that should reproduce them.

    An equinox Module: the design's model, the tests' arrays and the measurements (`y`) are
    data, so fits of other data of the same tests (noise seeds, another car of the same
    layout) share one compilation; the channels and settings are static.
    """

    design: Design
    arrays: tuple
    y: tuple  # per channel: (n,) measured values (jaxsusp units)
    inv_sigma: tuple  # per channel: scalar 1 / sigma
    channels: tuple = eqx.field(static=True)  # (test index, Channel, n)
    cases: tuple = eqx.field(static=True)
    P: int = eqx.field(static=True)
    loss: str = eqx.field(static=True)
    loss_scale: float = eqx.field(static=True)

    def __init__(self, design, data, settings: FitSettings | None = None, y=None):
        settings = settings or FitSettings()
        self.design = design
        self.cases = tuple(t.case for t in data.tests)
        self.P = max(c.n for c in self.cases)
        self.arrays = stacked(self.cases, self.P)
        chans, ys, inv = [], [], []
        for k, t in enumerate(data.tests):
            for ch in t.channels:
                chans.append((k, ch, t.case.n))
                v = np.asarray(t.data[ch.column], float) if t.data is not None else None
                ys.append(np.zeros(t.case.n) if v is None else v)
                if ch.sigma is not None:
                    s = ch.sigma
                elif v is not None:
                    s = 0.01 * float(np.ptp(v))
                    if s <= 0.0:
                        raise ConfigError(
                            f"{t.path}: column {ch.column!r} is constant; give its sigma (the "
                            "rig's repeatability) in the mapping file"
                        )
                else:
                    s = 1.0
                inv.append(np.asarray(1.0 / s))
        self.channels = tuple(chans)
        self.y = tuple(ys) if y is None else tuple(np.asarray(v, float) for v in y)
        self.inv_sigma = tuple(inv)
        self.loss = settings.loss
        self.loss_scale = float(settings.loss_scale)

    @property
    def n(self) -> int:
        return len(self.design.variables)

    @property
    def n_data(self) -> int:
        return sum(n for _, _, n in self.channels)

    @property
    def n_offsets(self) -> int:
        return sum(1 for _, ch, _ in self.channels if ch.offset)

    def with_data(self, y) -> FitProblem:
        """The same tests with other measurements (per channel, jaxsusp units)."""
        return eqx.tree_at(lambda p: p.y, self, tuple(jnp.asarray(v, float) for v in y))

    def model_values(self, z):
        """(per-channel model values, every step converged) at `z`."""
        model = self.design.apply(self.design.from_z(z))
        d, lo, base = self.arrays
        res = continuation(model, d, lo, base, 64, multipliers=False)
        vals = []
        for k, ch, n in self.channels:
            src = res.values[ch.side] if ch.group == "side" else res.values[ch.group]
            vals.append(src[ch.output][k, :n])
        ok = jnp.all(jnp.stack([jnp.all(res.converged[k, :n]) for k, _, n in self.channels]))
        return tuple(vals), ok

    def weighted(self, values, y=None):
        """Per channel: ``(m - y) / sigma`` with the offset removed where the channel has one."""
        y = self.y if y is None else y
        out = []
        for (_, ch, _), m, yy, w in zip(self.channels, values, y, self.inv_sigma):
            r = (m - yy) * w
            if ch.offset:
                r = r - jnp.mean(r)
            out.append(r)
        return out

    def residuals(self, z):
        """(residual vector: the data rows then 2n bound rows, aux) at `z`."""
        values, ok = self.model_values(z)
        r = jnp.concatenate(self.weighted(values))
        r = _robust(r, self.loss, self.loss_scale)
        r = jnp.where(ok, r, FAILED)
        bounds = PENALTY * jnp.concatenate([jax.nn.relu(-z), jax.nn.relu(z - 1.0)])
        return jnp.concatenate([r, bounds]), {"values": values, "ok": ok}


def _fn(z, problem):
    return problem.residuals(z)


def solver(settings: FitSettings):
    return optx.LevenbergMarquardt(rtol=settings.rtol, atol=settings.atol)


_OPTIONS: dict = {}
_TAGS: frozenset = frozenset()


@jit
def _init(slv, problem, z):
    f_struct, aux_struct = jax.eval_shape(lambda: _fn(z, problem))
    return slv.init(_fn, z, problem, _OPTIONS, f_struct, aux_struct, _TAGS)


@jit
def _step(slv, problem, z, state):
    z, state, aux = slv.step(_fn, z, problem, _OPTIONS, state, _TAGS)
    done, result = slv.terminate(_fn, z, problem, _OPTIONS, state, _TAGS)
    info = {
        "residual": state.f_info.residual,
        "accepted": state.num_accepted_steps,
        "done": done,
        "ok": result == optx.RESULTS.successful,
    }
    return z, state, aux, info


@jit
def _jacobian(state):
    """The Jacobian of the residuals at the last accepted point, from the solver's own
    linearisation (no second trace of the sweeps)."""
    return state.f_info.jac.as_matrix()


@jit
def _evaluate(problem, z):
    return _fn(z, problem)


def _np(tree):
    return jax.tree_util.tree_map(np.asarray, tree)


class Fitter:
    """Levenberg--Marquardt (optimistix) on a :class:`FitProblem`, driven one step at a time
    from Python (progress, checkpoints, Ctrl-C). A resumed run starts a new solver state at
    the checkpoint's parameters (the damping restarts from its default)."""

    def __init__(self, problem: FitProblem, settings: FitSettings):
        self.problem = problem
        self.settings = settings
        self.solver = solver(settings)

    def z0(self):
        d = self.problem.design
        return np.clip(np.asarray(d.to_z(jnp.asarray(d.x0))), 0.0, 1.0)

    def start(self, z=None) -> dict:
        z = self.z0() if z is None else np.asarray(z, float)
        t0 = time.perf_counter()
        r, aux = _np(_evaluate(self.problem, jnp.asarray(z)))
        if bool(aux["ok"]):
            self.check_finite(aux["values"])
        state = {
            "iteration": 0,
            "z": z,
            "cost": 0.5 * float(np.sum(r**2)),
            "aux": aux,
            "initial": {"z": z, "aux": aux, "cost": 0.5 * float(np.sum(r**2))},
            "history": [],
            "start_s": time.perf_counter() - t0,  # the model at the start, compiling included
            "elapsed_s": 0.0,  # the iterations (a step's compile kept apart, compile_s)
            "status": "running",
        }
        state["history"].append(self._row(state))
        return state

    def check_finite(self, values):
        """A :class:`ConfigError` naming the test, the column and the step where the model's
        value of a channel is not a number (an output this axle does not define there)."""
        p = self.problem
        for (k, ch, _), v in zip(p.channels, values):
            bad = np.flatnonzero(~np.isfinite(np.asarray(v)))
            if bad.size:
                raise ConfigError(
                    f"test {p.cases[k].name!r}, column {ch.column!r}: the model's "
                    f"{ch.output} is not a number at step {bad[0] + 1} of {v.size} (an output "
                    "this axle does not define there, e.g. anti-dive of a rear axle, a swing "
                    "arm at infinity or the motion ratio of a missing element); measure "
                    "another output"
                )

    def _row(self, state) -> dict:
        d = self.problem.design
        x = np.asarray(d.from_z(jnp.asarray(state["z"])))
        row = {
            "iteration": state["iteration"],
            "cost": state["cost"],
            "elapsed_s": state["elapsed_s"],
        }
        for v, val in zip(d.variables, x):
            row[f"x:{v.name} [{v.unit}]"] = float(val)
        return row

    def run(self, state, *, callback=None, checkpoint=None) -> dict:
        """Iterate from `state` (:meth:`start`) until optimistix terminates, the iteration
        limit, or Ctrl-C (status ``"interrupted"``, the last accepted step kept)."""
        s = self.settings
        if state["iteration"] >= s.iterations:
            return {**state, "status": f"iteration limit ({s.iterations})"}
        try:
            z = jnp.asarray(state["z"])
            t0 = time.perf_counter()
            st = _init(self.solver, self.problem, z)
            self._solver_state = None
            # optimistix's first step evaluates the start point and accepts it: the
            # iterations are the acceptances after that one.
            accepted = 1
            first = True
            while True:
                z, st, aux, info = _step(self.solver, self.problem, z, st)
                info = _np(info)
                self._solver_state = (np.asarray(z), st)
                if first:  # (its time is mostly compiling: kept apart)
                    first = False
                    state = {**state, "compile_s": time.perf_counter() - t0}
                    t0 = time.perf_counter()
                if int(info["accepted"]) > accepted:
                    accepted = int(info["accepted"])
                    # `z` is the last accepted point; its cost and values are in the state.
                    cost = 0.5 * float(np.sum(info["residual"] ** 2))
                    state = {
                        **state,
                        "iteration": state["iteration"] + 1,
                        "z": np.asarray(z),
                        "cost": cost,
                        "aux": None,
                        "elapsed_s": state["elapsed_s"] + time.perf_counter() - t0,
                    }
                    t0 = time.perf_counter()
                    state["history"] = state["history"] + [self._row(state)]
                    if checkpoint is not None:
                        checkpoint(state)
                    if callback is not None:
                        callback(state)
                if bool(info["done"]):
                    ok = bool(info["ok"])
                    state = {**state, "status": "converged" if ok else "solver stopped"}
                    break
                if state["iteration"] >= s.iterations:
                    state = {**state, "status": f"iteration limit ({s.iterations})"}
                    break
                if int(st.num_steps_since_acceptance) >= 30:
                    state = {**state, "status": "stalled: 30 trial steps without a decrease"}
                    break
        except KeyboardInterrupt:
            state = {**state, "status": "interrupted"}
        return state

    def finish(self, state) -> dict:
        """Evaluate the model and the Jacobian at the state's parameters: the solver's own
        linearisation at its last accepted point when that is the state's (no new trace of
        the sweeps), else forward-mode derivatives of the residuals."""
        z = jnp.asarray(state["z"])
        r, aux = _np(_evaluate(self.problem, z))
        last = getattr(self, "_solver_state", None)
        if last is not None and np.array_equal(last[0], np.asarray(state["z"])):
            J = np.asarray(_jacobian(last[1]))
        else:
            J = np.asarray(_jacobian_at(self.problem, z))
        return {**state, "aux": aux, "residual": r, "J": J}


@jit
def _jacobian_at(problem, z):
    # Forward mode: one tangent per parameter through the implicit adjoint of every solve.
    return jax.jacfwd(lambda z: _fn(z, problem)[0])(z)


# --------------------------------------------------------------------------- analysis


@dataclasses.dataclass
class Analysis:
    names: list
    units: list
    log: list
    x: np.ndarray  # fitted values (config units)
    se: np.ndarray  # standard errors (config units; inf: undetermined)
    lo95: np.ndarray
    hi95: np.ndarray
    corr: np.ndarray
    status: list  # "determined", "poorly determined", "at a bound", "not sensitive", ...
    undetermined: list  # (singular value ratio, [(coefficient, name), ...])
    singular: np.ndarray  # relative singular values
    dof: int
    chi2: float
    scale2: float  # s^2 applied to the covariance
    rms: list  # per channel: (rms before, rms after) in jaxsusp units


SHARE = 1e-3  # a share in an undetermined direction that makes a parameter undetermined


def _directions(Jk, tol: float):
    """The SVD of the column-normalised Jacobian `Jk` (sensitive parameters only, theta
    units): relative singular values (zeros for the directions missing when there are fewer
    rows than columns), the right singular vectors (rows), which are determined (relative
    singular value >= `tol`), the pseudo-inverse of ``Jk^T Jk`` over those, the column norms,
    and which parameters have a share >= :data:`SHARE` in an undetermined direction."""
    norms = np.linalg.norm(Jk, axis=0)
    _, sv, Vt = np.linalg.svd(Jk / norms, full_matrices=True)
    sv = np.concatenate([sv, np.zeros(Jk.shape[1] - sv.size)])
    rel = sv / sv[0]
    good = rel >= tol
    inv = np.where(good, 1.0 / np.where(good, sv, 1.0) ** 2, 0.0)
    cov = (Vt.T * inv) @ Vt / np.outer(norms, norms)
    flagged = np.zeros(Jk.shape[1], bool)
    for j in np.flatnonzero(~good):
        flagged |= np.abs(Vt[j]) / np.max(np.abs(Vt[j])) >= SHARE
    return rel, Vt, good, cov, norms, flagged


def _rms(model, measured, offset: bool) -> float:
    e = np.asarray(model) - np.asarray(measured)
    if offset:
        e = e - e.mean()
    return float(np.sqrt(np.mean(e**2)))


def _t975(dof: int) -> float:
    from scipy.stats import t

    return float(t.ppf(0.975, max(dof, 1)))


def analyse(problem: FitProblem, settings: FitSettings, state: dict, before_values) -> Analysis:
    """Covariance, intervals, correlations and identifiability at `state` (from
    :meth:`Fitter.finish`); `before_values` are the per-channel model values at the start."""
    d = problem.design
    p = problem.n
    m = problem.n_data
    z = np.asarray(state["z"])
    x = np.asarray(d.from_z(jnp.asarray(z)))
    J = np.asarray(state["J"])[:m]  # data rows only (the bound rows are zero inside)
    r = np.asarray(state["residual"])[:m]
    chi2 = float(np.sum(r**2))
    dof = m - problem.n_offsets - p
    # theta: the parameter's own unit (mm) or the log of a rate; dtheta/dz per variable.
    log = [v.log for v in d.variables]
    Jt = J / theta_scale(d)  # d r / d theta
    # Insensitive: moving the parameter across its whole bound range changes the weighted
    # residuals by less than `tol` (in units of sigma, 2-norm).
    span = np.linalg.norm(J, axis=0)
    insensitive = span < max(settings.undetermined_tol, 1e-300)
    keep = np.flatnonzero(~insensitive)
    status = ["not sensitive" if b else "determined" for b in insensitive]
    undetermined = []
    cov = np.full((p, p), np.nan)
    rel = np.zeros(0)
    s2 = 1.0 if settings.absolute_sigma else chi2 / dof
    if keep.size:
        rel, Vt, good, ck, norms, flagged = _directions(Jt[:, keep], settings.undetermined_tol)
        cov[np.ix_(keep, keep)] = ck * s2
        names = [d.variables[i].name for i in keep]
        for j in np.flatnonzero(~good):
            # Who takes part: the normalised direction (a column's share of the null space);
            # what is shown: the direction in theta (own units, rates as log), largest = 1.
            share = np.abs(Vt[j]) / np.max(np.abs(Vt[j]))
            v = Vt[j] / norms
            v = v / v[np.argmax(np.abs(v))]
            combo = [(float(v[k]), names[k]) for k in np.flatnonzero(share >= SHARE)]
            combo.sort(key=lambda t: -abs(t[0]))
            undetermined.append((float(rel[j]), combo))
        for k in np.flatnonzero(flagged):
            status[int(keep[k])] = "undetermined"
    se_th = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    for i, s in enumerate(status):
        if s != "determined":
            se_th[i] = np.inf
    tq = 1.959963984540054 if settings.absolute_sigma else _t975(dof)
    th = np.where(log, np.log(x), x)
    lo_th, hi_th = th - tq * se_th, th + tq * se_th
    with np.errstate(over="ignore", invalid="ignore"):
        lo95 = np.where(log, np.exp(lo_th), lo_th)
        hi95 = np.where(log, np.exp(hi_th), hi_th)
        se = np.where(log, x * se_th, se_th)
        sd = np.sqrt(np.diag(cov))
        corr = cov / np.outer(sd, sd)
    out_ = [i for i, st in enumerate(status) if st in ("not sensitive", "undetermined")]
    corr[out_, :] = np.nan
    corr[:, out_] = np.nan
    for i, v in enumerate(d.variables):
        if status[i] != "determined":
            continue
        if z[i] <= 1e-6 or z[i] >= 1.0 - 1e-6:
            status[i] = "at a bound"
        elif (log[i] and hi95[i] / lo95[i] > 4.0) or (
            not log[i] and hi_th[i] - lo_th[i] > v.hi - v.lo
        ):
            # 95 % interval wider than a factor of 2 either way, or than the hardpoint's box
            status[i] = "poorly determined"
    rms = []
    for (_, ch, _), b, a, y in zip(
        problem.channels, before_values, state["aux"]["values"], problem.y
    ):
        rms.append((_rms(b, y, ch.offset), _rms(a, y, ch.offset)))
    return Analysis(
        names=[v.name for v in d.variables],
        units=[v.unit for v in d.variables],
        log=log,
        x=x,
        se=se,
        lo95=lo95,
        hi95=hi95,
        corr=corr,
        status=status,
        undetermined=undetermined,
        singular=rel,
        dof=dof,
        chi2=chi2,
        scale2=s2,
        rms=rms,
    )


# --------------------------------------------------------------------------- loading


def load_fit(config, data, settings_override=None):
    """(config section, Design, KCData, FitProblem, FitSettings) for `config`'s ``[fit]``
    and the mapping file or folder `data`."""
    from ._config import read_toml
    from ._design import Design, parse_variables
    from ._kcdata import read_mapping
    from ._objective import apply_boxes
    from .templates import load_config

    cfg = read_toml(Path(config))
    model = load_config(cfg)
    sec = cfg.table("fit")
    if sec is None:
        raise ConfigError(f"{cfg.file}: no [fit] section (see docs/guides/fitting.md)")
    settings = parse_fit_settings(sec)
    if settings_override:
        settings = dataclasses.replace(settings, **settings_override)
    variables = apply_boxes(sec, parse_variables(sec, cfg, model))
    kc = read_mapping(data, model.steered)
    if not model.steered:
        for t in kc.tests:
            if (why := unsteered_problem(t.case)) is not None:
                raise ConfigError(f"{kc.file}: [[test]] '{t.name}': {why}")
    design = Design(cfg, model, variables)
    problem = FitProblem(design, kc, settings)
    dof = problem.n_data - problem.n - problem.n_offsets
    if dof < 1:
        raise ConfigError(
            f"{kc.file}: {problem.n_data} measured points for {problem.n} parameters and "
            f"{problem.n_offsets} channel offsets leave {dof} degrees of freedom; measure more "
            f"points or fit fewer parameters ([fit] in {cfg.file})"
        )
    if settings.absolute_sigma:
        for t in kc.tests:
            for ch in t.channels:
                if ch.sigma is None:
                    raise ConfigError(
                        f"{cfg.file}: [fit] absolute_sigma = true takes the sigmas as exact, "
                        f"but {kc.file} gives none for test {t.name!r} column {ch.column!r} "
                        "(weighted by 1 % of its range); give every channel's sigma"
                    )
    return cfg, design, kc, problem, settings


def save_checkpoint(state: dict, path: Path, digest: str):
    keep = {k: v for k, v in state.items() if k not in ("aux", "J", "residual")}
    with replacing(path, "wb", sync=True) as fh:
        pickle.dump({"version": 1, "digest": digest, "state": keep}, fh)


def load_checkpoint(path: Path, digest: str) -> dict:
    try:
        with open(path, "rb") as fh:
            data = pickle.load(fh)
    except OSError:
        raise
    except Exception as exc:
        raise ValueError(f"not a checkpoint of jaxsusp.fit ({type(exc).__name__})") from None
    if not isinstance(data, dict) or data.get("version") != 1:
        raise ValueError("not a checkpoint of jaxsusp.fit")
    if data.get("digest") != digest:
        raise ValueError("checkpoint was written for a different config, [fit] or data")
    return data["state"]


__all__ = [
    "FitProblem",
    "FitSettings",
    "Fitter",
    "Analysis",
    "analyse",
    "analyse_fit",
    "simulate_tests",
    "load_fit",
    "parse_fit_settings",
]


# --------------------------------------------------------------------------- synthetic data


def simulate(model, kc, *, seed: int | None = 0) -> dict:
    """Each test of `kc` (its ``simulate`` range, or the values of its file) run on `model`:
    ``{test name: {column: values in the column's unit}}``, with Gaussian noise of each
    channel's sigma drawn from `seed` (None: no noise). Raises
    :class:`~jaxsusp.EquilibriumError` naming the test and step that does not converge."""
    from ._continuation import _check

    cases = tuple(t.case for t in kc.tests)
    P = max(c.n for c in cases)
    d, lo, base = stacked(cases, P)
    res = plain_jit(lambda m, d, lo, b: continuation(m, d, lo, b, 64, multipliers=False))(
        model, d, lo, base
    )
    rng = np.random.default_rng(seed)
    out = {}
    for k, t in enumerate(kc.tests):
        one = jax.tree_util.tree_map(lambda a, k=k: a[k] if eqx.is_array(a) else a, res)
        _check(model, one, f"test '{t.name}'", t.case.n)
        cols = {t.input_column: np.asarray(t.case.values) / _in_factor(t)}
        for ch in t.channels:
            src = res.values[ch.side] if ch.group == "side" else res.values[ch.group]
            v = np.asarray(src[ch.output][k, : t.case.n], float)
            if seed is not None and ch.sigma is not None:
                v = v + rng.normal(0.0, ch.sigma, v.shape)
            cols[ch.column] = v / ch.factor
        out[t.name] = cols
    return out


def _in_factor(t) -> float:
    from ._kcdata import INPUT_QUANTITY, UNITS

    return UNITS[INPUT_QUANTITY[t.case.type]][t.input_unit]


def theta_scale(design) -> np.ndarray:
    """d theta / d z per variable: theta is a hardpoint in mm or the log of a rate, z the
    solver's [0, 1] coordinate (``J_theta = J_z / theta_scale``)."""
    return np.asarray([math.log(v.hi / v.lo) if v.log else (v.hi - v.lo) for v in design.variables])


def test_rows(problem: FitProblem) -> dict:
    """``{test name: indices of its rows in the residual vector}``."""
    out: dict = {}
    i = 0
    for k, _, n in problem.channels:
        out.setdefault(problem.cases[k].name, []).extend(range(i, i + n))
        i += n
    return {k: np.asarray(v) for k, v in out.items()}


def theta_errors(
    problem: FitProblem, J, rows=None, tol: float = 1e-6, others_known: bool = False
) -> np.ndarray:
    """Standard errors (the stated sigmas taken as exact) of each parameter in its own unit
    (mm) or, for a rate, of its log, from the Jacobian rows `rows` (default: every data
    row): what those tests alone determine with every other parameter fitted too; ``inf``
    where they do not (no sensitivity, or a share in a direction whose relative singular
    value is below `tol`). With `others_known`: each parameter alone, the others held at
    their values (``1 / |column|``: how sensitive the tests are to it)."""
    d = problem.design
    J = np.asarray(J)[: problem.n_data]
    if rows is not None:
        J = J[np.asarray(rows)]
    Jt = J / theta_scale(d)
    if others_known:
        with np.errstate(divide="ignore"):
            col = np.linalg.norm(Jt, axis=0)
            return np.where(np.linalg.norm(J, axis=0) >= tol, 1.0 / col, np.inf)
    se = np.full(problem.n, np.inf)
    keep = np.flatnonzero(np.linalg.norm(J, axis=0) >= tol)
    if keep.size == 0:
        return se
    _, _, _, cov, _, bad = _directions(Jt[:, keep], tol)
    se[keep] = np.where(bad, np.inf, np.sqrt(np.clip(np.diag(cov), 0.0, None)))
    return se


analyse_fit = analyse
simulate_tests = simulate
