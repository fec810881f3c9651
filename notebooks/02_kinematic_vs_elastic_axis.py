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
# # 02 · The kinematic and the elastic steering axis
#
# The compliance matrix C gives every wheel two steering axes (Buechner et al., Section III):
#
# - the **kinematic steering axis**: the screw axis of the wheel carrier when the *rack* moves
#   (column 14 of C). A force at the contact patch produces a rack force through its lever arms
#   about this axis: scrub radius **r_k** (braking force Fx), caster trail **n_k** (lateral
#   force Fy), wheel load arm **p_k** (Fz); divided by the steering ratio i_steer they are the
#   rack force per wheel force (eq. 10). They decide **steering feel**: torque steer, pull under
#   one-sided braking, self-centring.
# - the **elastic steering axis** and its toe neutral point **(r_e, n_e)**: the point at which a
#   horizontal force produces no toe change with the steering wheel held (row 6 of C). A force
#   off that point turns the wheel by its lever arm times the rotational compliance c6,6
#   (eq. 15). They decide **toe behaviour**: braking and lateral-force steer, hence stability.
#
# This notebook runs the paper's two load cases on the bundled five-link axle (parallel wheel
# travel ±50 mm, and 0–5 kN braking force at the left contact patch with the wheel load and
# the steering wheel held), puts the two axes side by side, draws both neutral points in top
# view, and checks eq. 10 and 15 against the simulation.
#
# `JAXSUSP_SMOKE=1` runs 5 steps per sweep instead of 21.

# %%
import os
from pathlib import Path

import jax
import matplotlib.pyplot as plt
import numpy as np

jax.config.update("jax_enable_x64", True)  # jaxsusp computes in float64

import jaxsusp  # noqa: E402

SMOKE = os.environ.get("JAXSUSP_SMOKE") == "1"  # quick run: fewer steps
ROOT = next(p for p in (Path.cwd(), *Path.cwd().parents) if (p / "configs").is_dir())
OUT = Path(os.environ.get("JAXSUSP_NOTEBOOK_OUT", ROOT / "notebooks" / "output"))
OUT = OUT / "02_kinematic_vs_elastic_axis"
OUT.mkdir(parents=True, exist_ok=True)
CONFIG = ROOT / "configs" / "multilink_front.toml"
STEPS = 5 if SMOKE else 21

# %%
model = jaxsusp.load(CONFIG)
travel_case = jaxsusp.loadcase("travel", "parallel_travel", -50.0, 50.0, STEPS)
braking_case = jaxsusp.loadcase("braking", "braking", 0.0, 5000.0, STEPS, side="left")
travel = jaxsusp.run(model, travel_case)
braking = jaxsusp.run(model, braking_case)


def left(res, key):
    return np.asarray(res.values["left"][key])


x = np.asarray(travel_case.values)
F = np.asarray(braking_case.values) / 1e3  # kN
i0 = int(np.argmin(np.abs(x)))

# %% [markdown]
# ## Lever arms side by side
#
# Lateral (r), longitudinal (n) and vertical (p) lever arms of the kinematic axis (solid) and of
# the toe neutral point (dashed), over wheel travel (top) and one-sided braking (bottom). Signs:
# r + inboard of the contact patch, n + ahead of it (n_e in the sign convention of n_k, see the
# README); p is the lever arm of the wheel load Fz (p_k = −c14,3 / c14,6, p_e = −c6,3 / c6,6).

# %%
pairs = (
    ("r_k_mm", "r_e_mm", "lateral r"),
    ("n_k_mm", "n_e_mm", "longitudinal n"),
    ("p_k_mm", "p_e_mm", "vertical p"),
)
fig, axes = plt.subplots(2, 3, figsize=(13, 7))
for col, (k, e, label) in enumerate(pairs):
    for row, (res, xs, xlabel) in enumerate(
        ((travel, x, "wheel travel [mm]"), (braking, F, "braking force, left patch [kN]"))
    ):
        ax = axes[row, col]
        ax.plot(xs, left(res, k), "-o", ms=3, color="C0", label=f"{k[:3]} kinematic axis")
        ax.plot(xs, left(res, e), "--s", ms=3, color="C3", label=f"{e[:3]} toe neutral point")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(f"{label} lever arm [mm]")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
fig.suptitle("kinematic vs elastic steering axis, left wheel")
fig.tight_layout()
fig.savefig(OUT / "lever_arms.png", dpi=110)

# %% [markdown]
# ## Neutral points in top view
#
# The steering-torque neutral point (r_k, n_k), where a horizontal force at ground height puts
# no force on the rack, and the toe neutral point (r_e, n_e), where it causes no toe change,
# seen from above relative to the left contact patch (+ inboard to the right, + ahead up). The
# rectangle is the tyre's outline in top view (205 mm wide, 660 mm diameter) for scale; lines
# trace each point over the sweep, the large markers are at design height (travel) and at zero
# braking force.

# %%
fig, axes = plt.subplots(1, 2, figsize=(11, 5.4))
for ax, res, title in (
    (axes[0], travel, "over ±50 mm wheel travel"),
    (axes[1], braking, "over 0–5 kN one-sided braking"),
):
    j = i0 if res is travel else 0
    ax.add_patch(plt.Rectangle((-102.5, -330.0), 205.0, 660.0, fill=False, color="0.5"))
    ax.plot(left(res, "r_k_mm"), left(res, "n_k_mm"), "-", color="C0", lw=1)
    ax.plot(left(res, "r_e_mm"), left(res, "n_e_mm"), "-", color="C3", lw=1)
    ax.plot(
        left(res, "r_k_mm")[j],
        left(res, "n_k_mm")[j],
        "o",
        color="C0",
        ms=8,
        label="steering-torque neutral point (r_k, n_k)",
    )
    ax.plot(
        left(res, "r_e_mm")[j],
        left(res, "n_e_mm")[j],
        "s",
        color="C3",
        ms=8,
        label="toe neutral point (r_e, n_e)",
    )
    ax.plot(0, 0, "k+", ms=14, label="contact patch")
    lim = 1.25 * max(
        110.0, *(np.max(np.abs(left(res, k))) for k in ("r_k_mm", "n_k_mm", "r_e_mm", "n_e_mm"))
    )
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("lateral, + inboard [mm]")
    ax.set_ylabel("longitudinal, + ahead [mm]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
fig.suptitle("neutral points, left wheel, top view")
fig.tight_layout()
fig.savefig(OUT / "neutral_points_top_view.png", dpi=110)

# %% [markdown]
# ## What the two axes predict
#
# Eq. 10: with the rack held, the rack force change under the braking force is
# ∫ r_k / i_steer dF (the kinematic axis; what the driver feels in the steering wheel).
# Eq. 15: with the steering wheel held, the wheel's rotation about z changes by
# ∫ r_e · c6,6 dF (the elastic axis; the toe change the car sees). Both are compared with the
# simulation.

# %%
eq = jaxsusp.eq10_15(model, braking_case, braking)
fig, axes = plt.subplots(1, 2, figsize=(11, 4))
axes[0].plot(F, eq["rack_force_sim_N"], "-o", ms=3, label="simulated (rack held)")
axes[0].plot(F, eq["rack_force_eq10_N"], "--x", label="eq. 10: ∫ r_k / i_steer dF")
axes[0].set_ylabel("rack force change [N]")
axes[1].plot(F, eq["rz_change_sim_deg"], "-o", ms=3, label="simulated (steering wheel held)")
axes[1].plot(F, eq["rz_change_eq15_deg"], "--x", label="eq. 15: ∫ r_e c6,6 dF")
axes[1].set_ylabel("wheel rotation about z [deg]")
for ax in axes:
    ax.set_xlabel("braking force, left patch [kN]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(OUT / "eq10_eq15.png", dpi=110)


def rel(a, b):
    return float(np.max(np.abs(a - b)) / np.ptp(b))


err10 = rel(eq["rack_force_eq10_N"], eq["rack_force_sim_N"])
err15 = rel(eq["rz_change_eq15_deg"], eq["rz_change_sim_deg"])
print(f"eq. 10 vs simulation: {100 * err10:.2f} % of the rack force's range")
print(f"eq. 15 vs simulation: {100 * err15:.2f} % of the toe change's range")
assert err10 < 0.02 and err15 < 0.02, "eq. 10 / 15 disagree with the simulation"

# %% [markdown]
# ## Reading the numbers: steering feel and toe
#
# The statements below are computed from the sweeps, signs included, so they stay true when the
# config changes.

# %%
rk, re = left(braking, "r_k_mm"), left(braking, "r_e_mm")
nk, ne = left(travel, "n_k_mm")[i0], left(travel, "n_e_mm")[i0]
rack = float(eq["rack_force_sim_N"][-1])
toe = left(braking, "toe_deg")
dtoe = float(toe[-1] - toe[0])
print("Steering feel (kinematic axis):")
print(
    f"  scrub radius r_k = {rk[0]:+.1f} mm at design, {rk[-1]:+.1f} mm at {F[-1]:.0f} kN: "
    f"{'inboard' if rk[0] > 0 else 'outboard'} of the contact patch"
)
print(
    f"  -> {F[-1]:.0f} kN of one-sided braking puts {rack:+.0f} N on a held rack; the "
    "driver holds it against the pull"
)
print(
    f"  caster trail n_k = {nk:+.1f} mm: a lateral force at the patch "
    f"{'centres' if nk > 0 else 'de-centres'} the steering"
)
print("Toe behaviour (elastic axis):")
print(
    f"  toe neutral point r_e = {re[0]:+.1f} mm, {re[0] - rk[0]:+.1f} mm from the kinematic "
    f"axis ({'outboard' if re[0] < rk[0] else 'inboard'} of it); n_e = {ne:+.1f} mm"
)
print(
    f"  -> with the steering wheel held, {F[-1]:.0f} kN of braking changes the toe by "
    f"{dtoe:+.4f} deg ({'toe-in' if dtoe > 0 else 'toe-out'})"
)
print(
    f"  c6,6 = {left(braking, 'c66_deg_per_kNm')[0]:.3f} deg/kN·m, "
    f"r_e · c6,6 = {re[0] * left(braking, 'c66_deg_per_kNm')[0] / 1e3:.4f} deg/kN"
)
