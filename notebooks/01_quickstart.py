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
# # 01 · Quick start: one axle, one operating point, the standard K&C suite
#
# Loads the bundled five-link front axle (`configs/multilink_front.toml`), solves one operating
# point, reads its 18 × 18 compliance matrix and the characteristic values of both steering
# axes, then runs the standard K&C load cases and draws the usual plots (every value against
# the swept input, left and right wheel overlaid).
#
# Set `JAXSUSP_SMOKE=1` for a quick run (5 steps per load case instead of 21). Figures are
# saved under `notebooks/output/01_quickstart/` (or `$JAXSUSP_NOTEBOOK_OUT`).

# %%
import os
import time
from pathlib import Path

import jax
import matplotlib.pyplot as plt
import numpy as np

jax.config.update("jax_enable_x64", True)  # jaxsusp computes in float64

import jaxsusp  # noqa: E402

SMOKE = os.environ.get("JAXSUSP_SMOKE") == "1"  # quick run: fewer steps
ROOT = next(p for p in (Path.cwd(), *Path.cwd().parents) if (p / "configs").is_dir())
OUT = Path(os.environ.get("JAXSUSP_NOTEBOOK_OUT", ROOT / "notebooks" / "output")) / "01_quickstart"
OUT.mkdir(parents=True, exist_ok=True)
CONFIG = ROOT / "configs" / "multilink_front.toml"
STEPS = 5 if SMOKE else 21

# %% [markdown]
# ## The model
#
# A config names a template (here `multilink_5`: two upper links, a lower transverse link, a
# tension strut and the tie rod per corner), its hardpoints in the Adams/Car frame (x
# rearward, y right, z up; mm), the bushings, spring, stops and steering. `load` checks every
# key (and refuses to build with float64 off: the first cell switched it on).

# %%
model = jaxsusp.load(CONFIG)
print(CONFIG.name)
print(f"template {model.meta('template')}, {model.n_bodies} bodies, mode {model.meta('mode')}")
print("elements:", ", ".join(e.name for e in model.elements))

# %% [markdown]
# ## One operating point
#
# `solve` finds the quasi-static equilibrium at a wheel travel (mm, + bump) with the steering
# wheel held; `compliance_matrix` is C at that state (SI: m, rad, N, N·m; DOF order left wheel
# centre x y z rx ry rz, right wheel centre, rack); `characteristics` reads every value from it.

# %%
state = jaxsusp.solve(model, wheel_travel=(0.0, 0.0))
C = np.asarray(jaxsusp.compliance_matrix(model, state))
cv = jaxsusp.characteristics(model, state)

rows = [
    ("toe_deg", "toe (+ in)", "deg"),
    ("camber_deg", "camber (+ top out)", "deg"),
    ("caster_deg", "caster", "deg"),
    ("kpi_deg", "kingpin inclination", "deg"),
    ("r_k_mm", "scrub radius r_k", "mm"),
    ("n_k_mm", "caster trail n_k", "mm"),
    ("p_k_mm", "wheel load arm p_k", "mm"),
    ("i_steer_mm_per_deg", "i_steer", "mm/deg"),
    ("r_e_mm", "toe neutral point r_e", "mm"),
    ("n_e_mm", "toe neutral point n_e", "mm"),
    ("p_e_mm", "toe neutral arm p_e", "mm"),
    ("c66_deg_per_kNm", "c6,6", "deg/kN·m"),
    ("wheel_rate_N_per_mm", "wheel rate", "N/mm"),
    ("bump_steer_deg_per_mm", "bump steer", "deg/mm"),
]
print(f"{'value':<24}{'left':>11}{'right':>11}  unit")
for key, label, unit in rows:
    left, right = float(cv["left"][key]), float(cv["right"][key])
    print(f"{label:<24}{left:>11.4f}{right:>11.4f}  {unit}")
print(f"rack force {float(cv['rack']['rack_force_N']):.1f} N")

# %% [markdown]
# At this state C is symmetric; under dead moments (a braking or lateral force at the contact
# patch) it becomes slightly unsymmetric, as the paper notes. The log-magnitude map shows which
# wheel and rack DOFs are coupled.

# %%
dofs = [f"{w} {d}" for w in ("L", "R", "rack") for d in ("x", "y", "z", "rx", "ry", "rz")]
fig, ax = plt.subplots(figsize=(6.2, 5.4))
im = ax.imshow(np.log10(np.abs(C) + 1e-16), cmap="viridis", vmin=-12)
ax.set_xticks(range(18), dofs, rotation=90, fontsize=7)
ax.set_yticks(range(18), dofs, fontsize=7)
fig.colorbar(im, ax=ax, label="log10 |c_ij| (SI)")
ax.set_title("compliance matrix at design")
fig.tight_layout()
fig.savefig(OUT / "compliance_matrix.png", dpi=110)
asym = np.max(np.abs(C - C.T)) / np.max(np.abs(C))
print(f"largest |C - C^T| / max |C| = {asym:.1e}")

# %% [markdown]
# ## The standard K&C suite
#
# Thirteen load cases: parallel and opposite wheel travel, roll at a held total vertical force
# (Adams/Car's "roll & vertical force"), steering; the rig's compliance tests:
# braking one-sided and on both wheels, traction, lateral force one-sided, parallel (both
# wheels alike) and opposed (equal and opposite), aligning torque parallel and opposed; one-sided
# vertical force. Each is one continuation sweep, compiled once for all cases (the first call
# pays the compilation): `chunk=STEPS` runs the roll case's sweeps, whose base point is a step
# more, in pieces of that many steps too.

# %%
cases = jaxsusp.default_loadcases(STEPS)
results = {}
for case in cases:
    t0 = time.perf_counter()
    results[case.name] = jaxsusp.run(model, case, chunk=STEPS)
    print(f"{case.name:<22} {case.n} steps  {time.perf_counter() - t0:6.1f} s", flush=True)

# %%
for case in cases:
    fig = jaxsusp.kc_figure(case, results[case.name], title=f"{CONFIG.stem}: {case.name}")
    fig.savefig(OUT / f"{case.name}.png", dpi=90)

# %% [markdown]
# ## A few numbers from the sweeps
#
# Bump steer and camber gain over the travel, the wheel rate at design, the roll-centre height,
# and the toe change under one-sided braking (the elastic steering axis at work).

# %%
by_type = {}
for c in cases:  # the first case of each type (the one-sided braking case)
    by_type.setdefault(c.type, c)
travel = results[by_type["parallel_travel"].name].values
x = np.asarray(by_type["parallel_travel"].values)
i0 = int(np.argmin(np.abs(x)))
toe = np.asarray(travel["left"]["toe_deg"])
camber = np.asarray(travel["left"]["camber_deg"])
print(f"parallel travel {x[0]:+.0f} .. {x[-1]:+.0f} mm (left wheel):")
print(
    f"  toe    {toe[0]:+.3f} .. {toe[-1]:+.3f} deg  (bump steer at design "
    f"{float(travel['left']['bump_steer_deg_per_mm'][i0]) * 1e3:+.2f} deg/m)"
)
print(f"  camber {camber[0]:+.3f} .. {camber[-1]:+.3f} deg")
print(
    f"  wheel rate at design {float(travel['left']['wheel_rate_N_per_mm'][i0]):.1f} N/mm, "
    f"roll centre {float(travel['axle']['roll_center_height_mm'][i0]):.0f} mm"
)

braking_case = by_type["braking"]
braking = results[braking_case.name].values
F = np.asarray(braking_case.values)
dtoe = float(braking["left"]["toe_deg"][-1] - braking["left"]["toe_deg"][0])
print(
    f"one-sided braking 0 .. {F[-1] / 1e3:.0f} kN at the left contact patch: toe changes "
    f"{dtoe:+.4f} deg ({'toe-in' if dtoe > 0 else 'toe-out'}), "
    f"r_k {float(braking['left']['r_k_mm'][0]):.2f} -> "
    f"{float(braking['left']['r_k_mm'][-1]):.2f} mm"
)

# %% [markdown]
# Eq. 10 and 15 of the paper predict the rack force (rack held) and the toe angle (steering
# wheel held) under one-sided braking from r_k / i_steer and r_e · c6,6; the simulation is the
# check.

# %%
eq = jaxsusp.eq10_15(model, braking_case, results[braking_case.name])
span = np.ptp(eq["rack_force_sim_N"])
err10 = np.max(np.abs(eq["rack_force_eq10_N"] - eq["rack_force_sim_N"])) / span
err15 = np.max(np.abs(eq["rz_change_eq15_deg"] - eq["rz_change_sim_deg"])) / np.ptp(
    eq["rz_change_sim_deg"]
)
print(f"eq. 10 vs simulated rack force: {100 * err10:.2f} % of its range")
print(f"eq. 15 vs simulated toe change: {100 * err15:.2f} % of its range")
assert err10 < 0.02 and err15 < 0.02, "eq. 10 / 15 disagree with the simulation"
print(f"figures in {OUT}")
