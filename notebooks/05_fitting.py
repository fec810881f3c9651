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
# # 05 · Fitting the axle to K&C rig data
#
# A model is trusted for design once it reproduces the car's K&C measurements. Here the
# "measured car" is the five-link front axle with six rates changed by 24–50 % and three
# hardpoints moved by 1.5–3 mm (`data/knc/make_multilink_front.py`); its five rig tests
# (bounce, roll, lateral and longitudinal compliance, aligning torque) were simulated and
# written as the rig's CSV files with realistic noise. The fit starts from the drawing
# (`configs/multilink_front.toml`) and uses the config's `[fit]` section. This is what
# `python -m jaxsusp.fit configs/multilink_front.toml data/knc/multilink_front` runs; here it
# is step by step: the data, the fit, the covariance, and what each test can identify.
#
# `JAXSUSP_SMOKE=1` stops after 2 iterations (the fit is not converged then; the run only
# shows that every part works).

# %%
import os
import time
from pathlib import Path

import jax
import matplotlib.pyplot as plt
import numpy as np

jax.config.update("jax_enable_x64", True)  # jaxsusp computes in float64

import jaxsusp  # noqa: E402
from jaxsusp._fit import test_rows, theta_errors  # noqa: E402

SMOKE = os.environ.get("JAXSUSP_SMOKE") == "1"
ROOT = next(p for p in (Path.cwd(), *Path.cwd().parents) if (p / "configs").is_dir())
OUT = Path(os.environ.get("JAXSUSP_NOTEBOOK_OUT", ROOT / "notebooks" / "output")) / "05_fitting"
OUT.mkdir(parents=True, exist_ok=True)
CONFIG = ROOT / "configs" / "multilink_front.toml"
DATA = ROOT / "data" / "knc" / "multilink_front"

# %% [markdown]
# ## The data and the parameters
#
# `knc.toml` maps each CSV file to a load case (the file's input column gives the steps) and
# each column to a jaxsusp output, with its unit, the wheel, the rig's repeatability `sigma`
# and whether its zero is the rig's own (`offset`: the wheel-centre transducers). `load_fit`
# reads and checks both, and the `[fit]` variables (the `[optimize]` kinds).

# %%
cfg, design, kc, problem, settings = jaxsusp.load_fit(CONFIG, DATA)
if SMOKE:
    import dataclasses

    settings = dataclasses.replace(settings, iterations=2)
for t in kc.tests:
    cols = ", ".join(
        f"{c.column} → {c.output}" + (f" ({c.side})" if c.side else "") for c in t.channels
    )
    print(
        f"{t.name:16s} {t.case.type:16s} {t.case.n:2d} steps of {t.input_column} "
        f"[{t.input_unit}]: {cols}"
    )
print(f"\n{problem.n_data} measured points, {problem.n} parameters:")
for v in design.variables:
    print(f"  {v.name:34s} {v.init:10.5g} {v.unit:9s} bounds [{v.lo:g}, {v.hi:g}]")

# %% [markdown]
# ## The fit
#
# Levenberg–Marquardt (optimistix) on the weighted residuals `(model − measured) / sigma` of
# every channel; the Jacobian comes from forward-mode derivatives of every test's sweep,
# through the implicit adjoint of every equilibrium solve.

# %%
fitter = jaxsusp.Fitter(problem, settings)
t0 = time.perf_counter()
state = fitter.start()
print(f"initial chi² = {2 * state['cost']:.6g} ({time.perf_counter() - t0:.0f} s with compiling)")
t0 = time.perf_counter()
state = fitter.run(
    state, callback=lambda s: print(f"  iteration {s['iteration']:2d}: chi² = {2 * s['cost']:.6g}")
)
print(
    f"{state['status']} after {state['iteration']} iterations "
    f"({time.perf_counter() - t0:.0f} s, the first step's compile included)"
)
done = fitter.finish(state)
a = jaxsusp.analyse_fit(problem, settings, done, state["initial"]["aux"]["values"])
print(
    f"chi²/dof = {a.chi2 / a.dof:.3f} ({a.dof} degrees of freedom): "
    "the residuals are the rig's noise"
)

# %% [markdown]
# ## Parameters against the truth
#
# The true values are those of `true_config.toml`. Each fitted value has a standard error from
# the Gauss–Newton covariance `s² (JᵀJ)⁻¹`; rates are fitted in log space, so their 95 %
# intervals are log-normal.

# %%
import sys  # noqa: E402

sys.path.insert(0, str(ROOT / "tests"))
from test_fit import true_values  # noqa: E402

truth = true_values(design)
print(
    f"{'parameter':34s} {'initial':>9s} {'fitted':>10s} {'std err':>8s} "
    f"{'95 % interval':>22s} {'true':>9s}  inside"
)
for i, v in enumerate(design.variables):
    inside = a.lo95[i] <= truth[i] <= a.hi95[i]
    print(
        f"{v.name:34s} {v.init:9.5g} {a.x[i]:10.5g} {a.se[i]:8.3g} "
        f"[{a.lo95[i]:9.5g}, {a.hi95[i]:9.5g}] {truth[i]:9.5g}  {'yes' if inside else 'NO'}"
    )

# %%
fig = jaxsusp.fit_figure(
    problem,
    kc,
    state["initial"]["aux"]["values"],
    done["aux"]["values"],
    "measured (dots), before (dashed), after (solid)",
)
fig.savefig(OUT / "fit.png", dpi=90)
plt.show()

# %% [markdown]
# ## Reading the covariance
#
# The correlation matrix says which parameters the data trade against each other. A large
# |correlation| (say above 0.9) means the tests see mostly a combination of the two: each is
# determined only as well as the other is.

# %%
fig, ax = plt.subplots(figsize=(6.5, 5.5))
im = ax.imshow(a.corr, vmin=-1, vmax=1, cmap="RdBu_r")
ax.set_xticks(range(problem.n), [f"p{i + 1}" for i in range(problem.n)])
ax.set_yticks(range(problem.n), [f"p{i + 1} {n}" for i, n in enumerate(a.names)], fontsize=8)
for i in range(problem.n):
    for j in range(problem.n):
        ax.text(j, i, f"{a.corr[i, j]:+.2f}", ha="center", va="center", fontsize=6)
fig.colorbar(im, ax=ax, shrink=0.8)
ax.set_title("parameter correlations at the fit")
fig.tight_layout()
fig.savefig(OUT / "correlation.png", dpi=90)
plt.show()
i, j = np.unravel_index(np.argmax(np.abs(a.corr - np.eye(problem.n))), a.corr.shape)
print(f"strongest pair: {a.names[i]} and {a.names[j]}, correlation {a.corr[i, j]:+.3f}")

# %% [markdown]
# ## What each test identifies
#
# The rows of the Jacobian belong to tests, so what each test can tell is read from its rows
# alone (the stated sigmas taken as exact). Two views, in % for rates (of the log) and mm for
# hardpoints:
#
# - **others known**: the standard error of one parameter with every other one held at its
#   value, `1 / |column|`: how sensitive the test is to it;
# - **others fitted**: the standard error when that test alone had to determine all nine
#   parameters together; `—` where it cannot (no sensitivity, or only a combination with
#   others).

# %%
rows = test_rows(problem)


def show(title, table):
    print(title)
    print(f"{'parameter':34s}" + "".join(f"{n[:12]:>13s}" for n in table))
    for i, v in enumerate(design.variables):
        cells = []
        for se in table.values():
            s = se[i]
            cells.append(
                "—" if not np.isfinite(s) else (f"{100 * s:.2g} %" if v.log else f"{s:.2g} mm")
            )
        print(f"{v.name:34s}" + "".join(f"{c:>13s}" for c in cells))
    print()


known = {n: theta_errors(problem, done["J"], r, others_known=True) for n, r in rows.items()}
fitted = {n: theta_errors(problem, done["J"], r) for n, r in rows.items()}
fitted["all tests"] = theta_errors(problem, done["J"])
show("standard error from each test alone, the other parameters known:", known)
show("standard error from each test alone, all parameters fitted together:", fitted)

# %% [markdown]
# What the tables say, computed from them:

# %%
for i, v in enumerate(design.variables):
    best = min(known, key=lambda n: known[n][i])
    alone = [
        n for n in rows if np.isfinite(fitted[n][i]) and fitted[n][i] < 0.1 * (1 if v.log else 10)
    ]
    print(
        f"{v.name}: most sensitive test {best!r}; "
        + (
            f"determined within 10 % (1 mm) by {', '.join(alone)} alone"
            if alone
            else "no single test determines it with the others free: only the tests together"
        )
    )

# %% [markdown]
# A parameter that no test is sensitive to (a link's torsion about its own axis, free at the
# ball joint), or two that act in series (the hardy disc with the torsion bar: the tests see
# only their series rate), are reported as such instead of being given a confident value:
# see `tests/test_fit_identifiability.py` and the README's "What the data determine".
