# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 04 · Optimisation toward target windows
#
# The `[optimize]` section of `configs/multilink_front.toml` asks for ten target windows on
# both steering axes (scrub radius and caster trail, toe neutral point relative to the
# kinematic axis, bump steer, braking-force steer, wheel rate) over ±50 mm of wheel travel and a
# 0–5 kN braking sweep, with packaging and link-length constraints. The design variables are
# 13 hardpoint coordinates and rates. This is what `python -m jaxsusp.optimize
# configs/multilink_front.toml` runs; here it is step by step: the problem, the iterations,
# the history, and the curves before and after.
#
# `JAXSUSP_SMOKE=1` stops after 2 iterations (not every target is met yet; the run only shows
# that every part works).

# %%
import os
import time
from pathlib import Path

import jax
import matplotlib.pyplot as plt
import numpy as np

jax.config.update("jax_enable_x64", True)  # jaxsusp computes in float64

import jaxsusp  # noqa: E402
from jaxsusp.cli.optimize import summary_rows, table_text, variable_rows  # noqa: E402

SMOKE = os.environ.get("JAXSUSP_SMOKE") == "1"  # quick run: 2 iterations, fewer steps
ROOT = next(p for p in (Path.cwd(), *Path.cwd().parents) if (p / "configs").is_dir())
OUT = (
    Path(os.environ.get("JAXSUSP_NOTEBOOK_OUT", ROOT / "notebooks" / "output")) / "04_optimisation"
)
OUT.mkdir(parents=True, exist_ok=True)
CONFIG = ROOT / "configs" / "multilink_front.toml"
STEPS = 5 if SMOKE else 21

# %% [markdown]
# ## The problem
#
# `load_problem` reads the design variables (with their bounds), the optimisation load cases,
# the targets and the constraints, each checked against the model.

# %%
cfg, model, design, problem, settings = jaxsusp.load_problem(
    CONFIG, settings_override={"iterations": 2} if SMOKE else None
)
print(f"{settings.method}, at most {settings.iterations} iterations")
print(f"{problem.n} design variables:")
for v in design.variables:
    print(f"  {v.name:<36} {v.init:>10.4g} {v.unit:<8} bounds [{v.lo:.4g}, {v.hi:.4g}]")
print(f"{len(problem.targets)} targets over {', '.join(c.name for c in problem.cases)}:")
for t in problem.targets:
    want = t.window if t.window is not None else (t.target, t.tolerance)
    print(f"  {t.value:<36} @ {t.case:<12} {want}")

# %% [markdown]
# ## Iterations
#
# Each iteration evaluates the objective and its gradient with respect to every variable by
# reverse mode through both sweeps (the implicit adjoint of every equilibrium). The first
# evaluation traces and compiles it (minutes on a 2-core CPU, less with the persistent cache);
# the iterations then take seconds.

# %%
opt = jaxsusp.Optimizer(problem, settings)
t0 = time.perf_counter()
state = opt.start()
print(
    f"initial objective {state['f']:.4g} ({time.perf_counter() - t0:.0f} s, compilation included)"
)


def show(st):
    row = st["history"][-1]
    print(
        f"  iteration {st['iteration']:>3}  objective {row['objective']:.4e}  "
        f"targets met {row['targets_met']}/{len(problem.targets)}  "
        f"worst violation {row['worst_violation']:.2e}",
        flush=True,
    )


state = opt.run(state, callback=show)
print(state["status"])
best = state["best"]
print(f"objective {state['initial']['f']:.4g} -> {best['f']:.4g} (iteration {best['iteration']})")
assert best["f"] < state["initial"]["f"], "the optimiser did not improve the design"

# %% [markdown]
# ## History

# %%
hist = state["history"]
it = [h["iteration"] for h in hist]
fig, axes = plt.subplots(1, 3, figsize=(14, 3.8))
axes[0].semilogy(it, [max(h["objective"], 1e-16) for h in hist], "-o", ms=3)
axes[0].set_ylabel("objective")
axes[1].plot(it, [h["targets_met"] for h in hist], "-o", ms=3)
axes[1].set_ylabel(f"targets met (of {len(problem.targets)})")
xs = np.array([[h[f"x:{v.name} [{v.unit}]"] for v in design.variables] for h in hist])
span = np.array([v.hi - v.lo for v in design.variables])
for j, v in enumerate(design.variables):
    axes[2].plot(it, (xs[:, j] - xs[0, j]) / span[j], lw=1, label=v.name)
axes[2].set_ylabel("variable change / bound range")
axes[2].legend(fontsize=5, ncol=2)
for ax in axes:
    ax.set_xlabel("iteration")
    ax.grid(True, alpha=0.3)
fig.tight_layout()
fig.savefig(OUT / "history.png", dpi=110)

# %% [markdown]
# ## Targets before and after
#
# Each panel: a target's value over its load case before (dashed) and after (solid), the
# window shaded.

# %%
fig = jaxsusp.targets_figure(
    problem,
    state["initial"]["aux"],
    best["aux"],
    f"{CONFIG.name}: before (dashed) and after (solid)",
)
fig.savefig(OUT / "targets.png", dpi=110)

rows = summary_rows(problem, state["initial"]["aux"], best["aux"])
print(
    table_text(
        [
            {k: r[k] for k in ("value", "load case", "window", "before", "after", "met after")}
            for r in rows
        ]
    )
)
print()
print(table_text(variable_rows(design, state["initial"]["z"], best["z"])))

# %% [markdown]
# ## The optimised design at full resolution
#
# The targets act on the optimisation cases' 11 steps; the optimised axle is checked here over
# the full travel, beside the initial one. The design is written as a new config (the input is
# never overwritten) that `jaxsusp.load` and `python -m jaxsusp.sweep` read.

# %%
x_best = np.asarray(design.from_z(best["z"]))
optimised = design.apply(x_best)
travel = jaxsusp.loadcase("travel", "parallel_travel", -50.0, 50.0, STEPS)
res0 = jaxsusp.run(model, travel)
res1 = jaxsusp.run(optimised, travel)
keys = (
    ("r_k_mm", "scrub radius r_k [mm]"),
    ("n_k_mm", "caster trail n_k [mm]"),
    ("r_e_mm", "toe neutral point r_e [mm]"),
    ("toe_deg", "toe [deg]"),
    ("camber_deg", "camber [deg]"),
    ("wheel_rate_N_per_mm", "wheel rate [N/mm]"),
)
fig, axes = plt.subplots(2, 3, figsize=(13, 6.5))
for ax, (k, label) in zip(axes.flat, keys):
    ax.plot(travel.values, res0.values["left"][k], "--", label="initial")
    ax.plot(travel.values, res1.values["left"][k], "-", label="optimised")
    ax.set_xlabel("wheel travel [mm]")
    ax.set_ylabel(label)
    ax.grid(True, alpha=0.3)
axes.flat[0].legend()
fig.suptitle("left wheel, parallel travel: initial vs optimised")
fig.tight_layout()
fig.savefig(OUT / "before_after.png", dpi=110)

path = OUT / f"{CONFIG.stem}_optimized.toml"
design.write(x_best, path, header=f"Optimised in notebooks/04_optimisation from {CONFIG.name}.")
reloaded = jaxsusp.load(path)
r_k = jaxsusp.characteristics(reloaded, jaxsusp.solve(reloaded, (0.0, 0.0)))["left"]["r_k_mm"]
print(f"wrote {path}; reloaded, r_k at design = {float(r_k):.3f} mm")
