"""The optimisation loop: optax L-BFGS or Adam on ``z`` in [0, 1]^n, projected onto the bounds.

Each iteration takes the optimiser's direction (optax ``scale_by_lbfgs`` or ``scale_by_adam``,
jit-compiled), caps its largest component at ``max_step`` (a fraction of each variable's
range), projects the trial point onto the bounds and evaluates the objective and its gradient
there (one jit-compiled function: every load case's sweep, C, the characteristic values and the
reverse pass through the implicit adjoint). A trial is accepted when every step of every load
case assembles and, for L-BFGS, the objective falls enough (Armijo); otherwise the step is
halved. The loop is driven from Python so it can back off from designs that do not assemble,
write checkpoints and stop cleanly on Ctrl-C. The state is plain numpy, so a checkpointed run
resumed later takes exactly the steps an uninterrupted one would.
"""

from __future__ import annotations

import dataclasses
import math
import pickle
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import optax

from ._config import Section
from ._files import replacing
from ._xla import plain_jit

METHODS = ("lbfgs", "adam")
SETTINGS_KEYS = (
    "method",
    "iterations",
    "learning_rate",
    "max_step",
    "memory",
    "margin",
    "constraint_weight",
    "checkpoint_every",
    "gtol",
    "ftol",
    "stop_when_met",
)


STALL = 5  # iterations over which ...
STALL_RTOL = 0.02  # ... a run whose targets are all met must improve by this, or it stops


@dataclasses.dataclass(frozen=True)
class Settings:
    method: str = "lbfgs"
    iterations: int = 50
    learning_rate: float = 0.05  # Adam: step in units of each variable's range
    max_step: float = 0.2  # largest change of any variable per iteration (fraction of range)
    memory: int = 10  # L-BFGS history
    margin: float = 0.05  # windows shrunk by this fraction of their width on each side
    constraint_weight: float = 100.0
    checkpoint_every: int = 5
    gtol: float = 1e-9  # stop when the projected gradient's largest entry is below this
    ftol: float = 1e-12  # stop when the objective is at or below this (all windows met)
    stop_when_met: bool = True  # stop once every target is met with its margin (see done())


def parse_settings(sec: Section) -> Settings:
    allowed = SETTINGS_KEYS + ("variable", "target", "loadcase", "box", "link", "bushing")
    sec.check_keys(allowed)
    d = Settings()
    it = sec.data.get("iterations", d.iterations)
    if isinstance(it, bool) or not isinstance(it, int) or it < 0:
        raise sec.error("iterations", f"expected an integer >= 0, got {it!r}")
    ce = sec.data.get("checkpoint_every", d.checkpoint_every)
    if isinstance(ce, bool) or not isinstance(ce, int) or ce < 1:
        raise sec.error("checkpoint_every", f"expected an integer >= 1, got {ce!r}")
    mem = sec.data.get("memory", d.memory)
    if isinstance(mem, bool) or not isinstance(mem, int) or mem < 1:
        raise sec.error("memory", f"expected an integer >= 1, got {mem!r}")
    margin = sec.number("margin", default=d.margin, min=0.0)
    if margin >= 0.5:
        raise sec.error("margin", f"expected a fraction below 0.5, got {margin:g}")
    max_step = sec.number("max_step", default=d.max_step, positive=True)
    if max_step > 1.0:
        raise sec.error("max_step", f"expected a fraction of the range <= 1, got {max_step:g}")
    return Settings(
        method=sec.string("method", default=d.method, choices=METHODS),
        iterations=it,
        learning_rate=sec.number("learning_rate", default=d.learning_rate, positive=True),
        max_step=max_step,
        memory=mem,
        margin=margin,
        constraint_weight=sec.number("constraint_weight", default=d.constraint_weight, min=0.0),
        checkpoint_every=ce,
        gtol=sec.number("gtol", default=d.gtol, min=0.0),
        ftol=sec.number("ftol", default=d.ftol, min=0.0),
        stop_when_met=sec.boolean("stop_when_met", d.stop_when_met),
    )


def _np(tree):
    return jax.tree_util.tree_map(np.asarray, tree)


def targets_met(problem, aux) -> list:
    """Per target: True / False, or None for a value target without a tolerance."""
    return [
        t.assess(np.asarray(v)[np.asarray(m)])[2]
        for t, v, m in zip(problem.targets, aux["values"], problem.masks)
    ]


def projected_gradient(z, g):
    return np.abs(z - np.clip(z - g, 0.0, 1.0))


class Optimizer:
    """Runs `problem` with `settings`; see the module doc."""

    def __init__(self, problem, settings: Settings):
        self.problem = problem
        self.settings = settings
        if settings.method == "lbfgs":
            self.tx = optax.scale_by_lbfgs(memory_size=settings.memory)
        else:
            self.tx = optax.scale_by_adam()
        self._update = plain_jit(self.tx.update)

    def evaluate(self, z):
        (f, aux), g = self.problem.value_and_grad(z)
        return float(f), _np(aux), np.asarray(g)

    def start(self) -> dict:
        """The state at iteration 0 (the initial design evaluated)."""
        z0 = np.asarray(self.problem.design.to_z(jnp.asarray(self.problem.design.x0)))
        z0 = np.clip(z0, 0.0, 1.0)
        t0 = time.perf_counter()
        f, aux, g = self.evaluate(z0)
        state = {
            "iteration": 0,
            "z": z0,
            "f": f,
            "g": g,
            "aux": aux,
            "opt_state": _np(self.tx.init(jnp.asarray(z0))),
            "initial": {"z": z0, "f": f, "aux": aux},
            "best": {"z": z0, "f": f, "aux": aux, "iteration": 0},
            "history": [],
            "evaluations": 1,
            "elapsed_s": time.perf_counter() - t0,
            "status": "running",
        }
        state["history"].append(self._row(state, step=0.0, alpha=0.0))
        return state

    def _row(self, state, step, alpha) -> dict:
        p = self.problem
        aux = state["aux"]
        x = np.asarray(p.design.from_z(jnp.asarray(state["z"])))
        met = targets_met(p, aux)
        viol = np.asarray(aux["violation"])
        row = {
            "iteration": state["iteration"],
            "objective": state["f"],
            "worst_violation": float(viol.max()) if viol.size else 0.0,
            "grad_norm": float(np.linalg.norm(state["g"])),
            "projected_grad_max": float(projected_gradient(state["z"], state["g"]).max()),
            "step": step,
            "alpha": alpha,
            "targets_met": sum(1 for m in met if m),
            "evaluations": state["evaluations"],
            "elapsed_s": state["elapsed_s"],
        }
        for n, t in enumerate(p.targets):
            row[f"term:{t.name}@{t.case}#{n + 1}"] = float(aux["terms"][n])
        for name, v in zip(p.constraint_names, viol):
            row[f"violation:{name}"] = float(v)
        for v, val in zip(p.design.variables, x):
            row[f"x:{v.name} [{v.unit}]"] = float(val)
        return row

    def done(self, state) -> str | None:
        """Why the run stops at `state`, or None."""
        s = self.settings
        if state["f"] <= s.ftol:
            return "objective reached ftol (every window met with its margin)"
        if s.stop_when_met and self.met_with_margin(state["aux"]):
            return "every target met (windows with their margin) and every constraint satisfied"
        hist = state["history"]
        if s.stop_when_met and len(hist) > STALL and self.all_met(state["aux"]):
            f_old = hist[-1 - STALL]["objective"]
            if f_old - state["f"] <= STALL_RTOL * f_old:
                return (
                    f"every target met; the objective fell by less than {100 * STALL_RTOL:g} % "
                    f"over the last {STALL} iterations"
                )
        if projected_gradient(state["z"], state["g"]).max() <= s.gtol:
            return "projected gradient below gtol"
        if state["iteration"] >= s.iterations:
            return f"iteration limit ({s.iterations})"
        return None

    def all_met(self, aux) -> bool:
        met = targets_met(self.problem, aux)
        return all(m is True for m in met) and bool(np.all(np.asarray(aux["violation"]) == 0))

    def met_with_margin(self, aux) -> bool:
        """Every window term zero (inside the window shrunk by the margin), every target with
        a tolerance within it, every constraint satisfied; False if a value target has no
        tolerance (the run then goes on to the optimum)."""
        p = self.problem
        met = targets_met(p, aux)
        for t, term, m in zip(p.targets, np.asarray(aux["terms"]), met):
            if t.window is not None and term > 0.0:
                return False
            if t.window is None and m is not True:
                return False
        return bool(np.all(np.asarray(aux["violation"]) == 0.0))

    def step(self, state) -> dict:
        """One iteration from `state` (not modified); returns the next state."""
        s = self.settings
        z, g, f = state["z"], state["g"], state["f"]
        t0 = time.perf_counter()
        opt_state = jax.tree_util.tree_map(jnp.asarray, state["opt_state"])
        upd, opt_state = self._update(jnp.asarray(g), opt_state, jnp.asarray(z))
        d = -np.asarray(upd) * (s.learning_rate if s.method == "adam" else 1.0)
        evaluations = state["evaluations"]
        accepted = None
        for _ in range(2):
            ascent = s.method == "lbfgs" and float(np.dot(d, g)) >= 0.0
            if ascent or not np.all(np.isfinite(d)):
                # Not a descent direction (a stale curvature pair at a bound): restart the
                # memory and take the projected gradient.
                opt_state = self.tx.init(jnp.asarray(z))
                d = -g
            # Variables at a bound that the direction pushes outward stay there (active set);
            # the rest of the step is taken as if they were fixed.
            d = np.where(((z <= 0.0) & (d < 0.0)) | ((z >= 1.0) & (d > 0.0)), 0.0, d)
            big = float(np.max(np.abs(d))) if d.size else 0.0
            if big > s.max_step:
                d = d * (s.max_step / big)
            alpha = 1.0
            for _ in range(12):
                zn = np.clip(z + alpha * d, 0.0, 1.0)
                dz = zn - z
                if not np.any(dz):
                    break
                fn, auxn, gn = self.evaluate(zn)
                evaluations += 1
                ok = bool(auxn["ok"]) and math.isfinite(fn) and np.all(np.isfinite(gn))
                if ok and (s.method == "adam" or fn <= f + 1e-4 * float(np.dot(g, dz))):
                    accepted = (zn, fn, auxn, gn, alpha)
                    break
                alpha *= 0.5
            if accepted is not None or s.method == "adam":
                break
            # L-BFGS found no decrease along its direction: retry once along the gradient.
            d = -g
            opt_state = self.tx.init(jnp.asarray(z))
        new = dict(state)
        new["iteration"] = state["iteration"] + 1
        new["evaluations"] = evaluations
        new["elapsed_s"] = state["elapsed_s"] + time.perf_counter() - t0
        new["opt_state"] = _np(opt_state)
        if accepted is None:
            new["status"] = "stalled: no step along the search direction improves the objective"
            new["history"] = state["history"] + [self._row(new, step=0.0, alpha=0.0)]
            return new
        zn, fn, auxn, gn, alpha = accepted
        new.update(z=zn, f=fn, aux=auxn, g=gn)
        if fn < state["best"]["f"]:
            new["best"] = {"z": zn, "f": fn, "aux": auxn, "iteration": new["iteration"]}
        step = float(np.max(np.abs(zn - z)))
        new["history"] = state["history"] + [self._row(new, step=step, alpha=alpha)]
        return new

    def run(self, state=None, *, callback=None, checkpoint=None) -> dict:
        """Iterate from `state` (default: :meth:`start`) until :meth:`done`.

        `callback(state)` is called after every iteration; `checkpoint(state)` every
        ``checkpoint_every`` iterations and when the run ends. Ctrl-C (``KeyboardInterrupt``)
        ends the run at the last completed iteration with status ``"interrupted"``.
        """
        if state is None:
            state = self.start()
        try:
            while state["status"] == "running":
                why = self.done(state)
                if why is not None:
                    state = {**state, "status": "converged: " + why}
                    break
                state = self.step(state)
                if callback is not None:
                    callback(state)
                if (
                    checkpoint is not None
                    and state["iteration"] % self.settings.checkpoint_every == 0
                ):
                    checkpoint(state)
        except KeyboardInterrupt:
            state = {**state, "status": "interrupted"}
        if checkpoint is not None:
            checkpoint(state)
        return state


def save_checkpoint(state: dict, path: Path, digest: str):
    with replacing(path, "wb", sync=True) as fh:
        pickle.dump({"version": 1, "digest": digest, "state": state}, fh)


def load_checkpoint(path: Path, digest: str) -> dict:
    """The state in a checkpoint written by :func:`save_checkpoint` for `digest`; a
    ValueError (or an OSError) for anything else."""
    try:
        with open(path, "rb") as fh:
            data = pickle.load(fh)
    except OSError:
        raise
    except Exception as exc:  # pickle raises many kinds for a file that is not a pickle
        raise ValueError(f"not a checkpoint of jaxsusp.optimize ({type(exc).__name__})") from None
    if not isinstance(data, dict):
        raise ValueError("not a checkpoint of jaxsusp.optimize")
    if data.get("version") != 1 or data.get("digest") != digest:
        raise ValueError("checkpoint was written for a different config or [optimize] section")
    return data["state"]
