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
# # 03 · Hardpoint and bushing-rate sensitivity
#
# Which hardpoint coordinate or rate moves the scrub radius, the caster trail, the toe neutral
# point, bump steer or toe compliance, and by how much, at every wheel travel? jaxsusp
# differentiates the whole pipeline (equilibrium by implicit differentiation, the compliance
# matrix, the characteristic-value formulas), so the complete Jacobian comes from one
# forward-mode pass through the sweep: one tangent per design variable, every value and every
# step at once.
#
# Variables: every hardpoint coordinate of the config, left and right tied by symmetry (moving
# `lower_outer.z` moves both lower ball joints), and every rate: bushing translational and
# torsional rates (a scale factor on the force curve where a curve replaces a rate), spring,
# stops, steering. The sensitivities are of the left wheel's values.
#
# Shown as value change per 1 mm of a coordinate and per +10 % of a rate (first order), in
# heatmaps and ranked tables; a finite-difference spot check of the same sweep is printed
# beside the gradients. `JAXSUSP_SMOKE=1` runs 5 travel steps instead of 11 and spot-checks
# fewer columns.

# %%
import os
import time
from pathlib import Path

import jax
import matplotlib.pyplot as plt
import numpy as np

jax.config.update("jax_enable_x64", True)  # jaxsusp computes in float64

import jaxsusp  # noqa: E402

SMOKE = os.environ.get("JAXSUSP_SMOKE") == "1"  # quick run: fewer steps and checks
ROOT = next(p for p in (Path.cwd(), *Path.cwd().parents) if (p / "configs").is_dir())
OUT = Path(os.environ.get("JAXSUSP_NOTEBOOK_OUT", ROOT / "notebooks" / "output"))
OUT = OUT / "03_hardpoint_sensitivity"
OUT.mkdir(parents=True, exist_ok=True)
CONFIG = ROOT / "configs" / "multilink_front.toml"
STEPS = 5 if SMOKE else 11

# %%
design = jaxsusp.design_variables(CONFIG)
kinds = np.asarray([v.kind for v in design.variables])
print(
    f"{len(design.variables)} variables: {np.sum(kinds == 'hardpoint')} hardpoint "
    f"coordinates, {np.sum(kinds == 'rate')} rates, {np.sum(kinds == 'curve')} curve scales"
)

VALUES = {
    "r_k_mm": "scrub radius r_k [mm]",
    "n_k_mm": "caster trail n_k [mm]",
    "p_k_mm": "wheel load arm p_k [mm]",
    "r_e_mm": "toe neutral point r_e [mm]",
    "n_e_mm": "toe neutral point n_e [mm]",
    "p_e_mm": "toe neutral arm p_e [mm]",
    "bump_steer_deg_per_mm": "bump steer [deg/mm]",
    "lateral_force_steer_deg_per_kN": "lateral-force steer [deg/kN]",
    "braking_force_steer_deg_per_kN": "braking-force steer [deg/kN]",
}
case = jaxsusp.loadcase("travel", "parallel_travel", -50.0, 50.0, STEPS)

t0 = time.perf_counter()
S = jaxsusp.sensitivity(design, case, values=tuple(VALUES))
print(
    f"Jacobian of {len(VALUES)} values x {case.n} steps w.r.t. {len(S.names)} variables: "
    f"{time.perf_counter() - t0:.0f} s (tracing and compiling included)"
)
assert S.converged.all()
x = S.x
i0 = int(np.argmin(np.abs(x)))
P = S.per_change()  # {value: (steps, variables)}: per mm / per +10 %
np.savez(
    OUT / "sensitivity.npz",
    travel_mm=x,
    names=np.asarray(S.names),
    kinds=kinds,
    **{f"d_{k}": S.jacobian[k] for k in VALUES},
    **{k: S.values[k] for k in VALUES},
)

# %% [markdown]
# ## At design height: every variable against every value
#
# Each column is scaled by its largest entry (the number under the value name), so the colours
# compare variables within a value; red raises the value, blue lowers it.

# %%
hp = np.flatnonzero(kinds == "hardpoint")
rt = np.flatnonzero(kinds != "hardpoint")
fig, axes = plt.subplots(1, 2, figsize=(14, 11), gridspec_kw={"width_ratios": [1, 1]})
for ax, cols, what in (
    (axes[0], hp, "per 1 mm of the coordinate"),
    (axes[1], rt, "per +10 % of the rate"),
):
    M = np.stack([P[k][i0, cols] for k in VALUES], axis=1)
    scale = np.max(np.abs(M), axis=0)
    ax.imshow(M / np.where(scale > 0, scale, 1.0), cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
    ax.set_yticks(range(len(cols)), [S.names[j] for j in cols], fontsize=7)
    ax.set_xticks(
        range(len(VALUES)),
        [f"{k}\n{s:.2g}" for k, s in zip(VALUES, scale)],
        rotation=90,
        fontsize=7,
    )
    ax.set_title(f"change {what}, at design height", fontsize=10)
fig.tight_layout()
fig.savefig(OUT / "heatmap_design.png", dpi=110)

# %% [markdown]
# ## Along the wheel travel
#
# For each value, the twelve variables with the largest effect anywhere in the travel, and how
# their effect changes from rebound to bump.

# %%
fig, axes = plt.subplots(3, 3, figsize=(16, 13))
for ax, (key, label) in zip(axes.flat, VALUES.items()):
    top = [S.names.index(r[0]) for r in S.ranked(key, 12)]
    M = P[key][:, top].T
    lim = np.max(np.abs(M))
    im = ax.imshow(M, cmap="RdBu_r", vmin=-lim, vmax=lim, aspect="auto")
    ax.set_yticks(
        range(len(top)),
        [S.names[j] + (" /mm" if kinds[j] == "hardpoint" else " /10%") for j in top],
        fontsize=6,
    )
    ax.set_xticks(range(len(x)), [f"{v:+.0f}" for v in x], fontsize=6)
    ax.set_xlabel("wheel travel [mm]", fontsize=8)
    ax.set_title(label, fontsize=9)
    fig.colorbar(im, ax=ax, shrink=0.8)
fig.tight_layout()
fig.savefig(OUT / "heatmap_travel.png", dpi=110)

# %% [markdown]
# ## Ranked tables
#
# The strongest hardpoint coordinates and rates per value: change at full rebound, at design
# and at full bump (first order), per 1 mm or per +10 %.

# %%
for key, label in VALUES.items():
    print(f"\n{label}: {S.values[key][i0]:+.4g} at design")
    print(f"  {'variable':<36}{'per':>10}{x[0]:>+11.0f}{x[i0]:>+11.0f}{x[-1]:>+11.0f}  mm travel")
    for kind, n in (("hardpoint", 5), ("rate", 3), ("curve", 1)):
        for name, unit, _, col in S.ranked(key, n, kind=kind):
            print(f"  {name:<36}{unit:>10}{col[0]:>+11.3g}{col[i0]:>+11.3g}{col[-1]:>+11.3g}")

# %% [markdown]
# ## Finite-difference spot check
#
# Central differences of the same sweep (±0.001 mm for coordinates, ±0.01 % for rates) for the
# variables that matter most to four of the values, printed beside the gradient. The error is
# relative to the largest gradient entry of that value.

# %%
checks = ("r_k_mm", "r_e_mm", "bump_steer_deg_per_mm", "braking_force_steer_deg_per_kN")
cols = []
for key in checks[: 2 if SMOKE else 4]:
    for kind in ("hardpoint", "rate"):
        name = S.ranked(key, 1, kind=kind)[0][0]
        if name not in cols:
            cols.append(name)
cols = cols[:2] if SMOKE else cols
t0 = time.perf_counter()
fd = jaxsusp.sensitivity_fd(design, case, cols, values=checks)
print(f"{2 * len(cols)} more sweeps in {time.perf_counter() - t0:.1f} s")
worst = 0.0
print(
    f"{'value':<32}{'variable':<34}{'travel':>8}{'gradient':>14}{'finite diff.':>14}"
    f"{'rel. err':>10}"
)
for key in checks:
    scale = np.nanmax(np.abs(S.jacobian[key]))
    for n, name in enumerate(cols):
        j = S.names.index(name)
        for i in sorted({0, i0, len(x) - 1}):
            ad, fdv = S.jacobian[key][i, j], fd[key][i, n]
            err = abs(ad - fdv) / scale
            worst = max(worst, err)
            print(f"{key:<32}{name:<34}{x[i]:>+8.0f}{ad:>14.6g}{fdv:>14.6g}{err:>10.1e}")
print(f"largest relative difference {worst:.1e}")
assert worst < 1e-5, "gradient and finite differences disagree"
