"""Plots like the Adams/Car post-processor's: a value against the swept input, left and right
overlaid, units on the axes. matplotlib with the Agg backend (files only, no display)."""

from __future__ import annotations

import numpy as np

from ._files import save_figure
from ._outputs import BY_KEY, PANEL_KINDS, panels

# Panels of the K&C figures: (group, key, label with unit), from the output registry.
PANELS = {kind: panels(kind) for kind in PANEL_KINDS}


def _plt():
    """pyplot; with the Agg backend (files only) unless pyplot was imported already, so that
    the figures of :func:`kc_figure` and friends show inline in a notebook."""
    import sys

    import matplotlib

    if "matplotlib.pyplot" not in sys.modules:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_case(values: dict, x, xlabel: str, title: str, path, kind: str):
    """A grid of panels (see :data:`PANELS`) for one load case, saved to `path`."""
    plt = _plt()
    fig = case_figure(values, x, xlabel, title, kind)
    save_figure(fig, path, dpi=110)
    plt.close(fig)


def panel_kind(case) -> str:
    """Which panel set (:data:`PANELS`) suits a load case."""
    from ._loadcases import TRAVEL_TYPES

    if case.type in TRAVEL_TYPES:
        return "travel"
    return "steering" if case.type == "steering" else "force"


def kc_figure(case, res, title: str | None = None):
    """The standard K&C plot of one load case (a matplotlib Figure, not saved): every value
    against the swept input, left and right overlaid. `res`: the case's :class:`SweepResult`
    (or its ``values``)."""
    values = getattr(res, "values", res)
    values = {g: {k: np.asarray(v) for k, v in d.items()} for g, d in values.items()}
    return case_figure(values, case.values, case.input_label, title or case.name, panel_kind(case))


def case_figure(values: dict, x, xlabel: str, title: str, kind: str):
    """The Figure behind :func:`plot_case`."""
    plt = _plt()
    # The values the axle has (an unsteered one has no steering axis and no rack).
    panels = [
        (group, key, label)
        for group, key, label in PANELS[kind]
        if key in values["left" if group == "side" else group]
    ]
    ncol = 4
    nrow = -(-len(panels) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.0 * ncol, 2.9 * nrow), squeeze=False)
    x = np.asarray(x)
    for ax, (group, key, label) in zip(axes.flat, panels):
        shown = [values[g][key] for g in (("left", "right") if group == "side" else (group,))]
        if not np.any(np.isfinite(np.asarray(shown, float))):
            # A value this case does not define (bump caster outside parallel travel, the
            # Ackermann values without a turn): say so instead of empty axes.
            ax.text(
                0.5,
                0.5,
                "not defined\nfor this load case",
                ha="center",
                va="center",
                transform=ax.transAxes,
                color="0.4",
                fontsize=9,
            )
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_ylabel(label)
            ax.set_xlabel(xlabel)
            continue
        finite = np.asarray(shown, float)[np.isfinite(np.asarray(shown, float))]
        mid = float(np.mean(finite))
        if np.ptp(finite) < 1e-9 * max(1.0, abs(mid)):
            # Constant to rounding (the rack under opposed loads): a flat line, not the
            # rounding noise magnified to fill the axes.
            ax.set_ylim(mid - max(1.0, abs(mid)) * 0.01, mid + max(1.0, abs(mid)) * 0.01)
        if group == "side":
            # The left wheel wider and under the right one: both show where they agree (a
            # symmetric axle in a symmetric case).
            ax.plot(x, np.asarray(values["left"][key]), "-o", ms=4, lw=2.6, alpha=0.6, label="left")
            ax.plot(x, np.asarray(values["right"][key]), "--s", ms=2.5, lw=1.2, label="right")
        else:
            ax.plot(x, np.asarray(values[group][key]), "-o", ms=2.5, color="k")
        ax.set_ylabel(label)
        ax.set_xlabel(xlabel)
        ax.grid(True, alpha=0.3)
    for ax in axes.flat[len(panels) :]:
        ax.axis("off")
    axes.flat[0].legend(loc="best", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0, 1, 0.985))  # the title above the first row, not over it
    return fig


RACK_FORCE_LABEL = BY_KEY["rack_force_N"].label
"""The one sign convention of every rack-force plot: the force of the steering system on the
rack, + toward +y (the CSV column ``rack_force_N``, and that of ``Loads.rack_force``)."""


def eq10_15_side_sign(e: dict) -> float:
    """+1 for a left-side :func:`jaxsusp.eq10_15` result, -1 for a right-side one: its rack
    force columns are the tie rods' force on the held rack in the loaded side's frame, the
    opposite of the held sweep's steering force ``rack_force_N`` (global) times this sign.
    Read from ``side`` when given, else from the held sweep in ``rack_held``; +1 without
    either."""
    if "side" in e:
        return -1.0 if e["side"] == "right" else 1.0
    held = e.get("rack_held")
    if held is None:
        return 1.0
    f = np.asarray(getattr(held, "values", held)["rack"]["rack_force_N"], float)
    return -1.0 if float(np.dot(np.asarray(e["rack_force_sim_N"], float), f - f[0])) > 0 else 1.0


def _eq10_15_levers(xlabel: str) -> tuple:
    """``(k, e, sign)``: the lever arms of eq. 10 / 15 for the force the x label names
    (braking: r_k, r_e; lateral: n_k, n_e; vertical: p_k, p_e with sign -1), or generic names."""
    low = xlabel.lower()
    if "braking" in low:
        return "r_k", "r_e", 1.0
    if "lateral" in low:
        return "n_k", "n_e", 1.0
    if "vertical" in low:
        return "p_k", "p_e", -1.0
    return "lever_k", "lever_e", 1.0


def eq10_15_columns(e: dict) -> dict:
    """The CSV columns of a :func:`jaxsusp.eq10_15` result, in the sign of the table's
    ``rack_force_N`` (the steering system's force on the rack, + toward +y): the change of
    the held rack's force, simulated and from eq. 10 (the negative of the tie rods' force
    that :func:`jaxsusp.eq10_15` returns for a left-side case), and the wheel's rotation about
    z from the first step, simulated and from eq. 15 (as returned)."""
    out = {}
    if "rack_force_sim_N" in e:  # not on an unsteered axle (no rack: eq. 15 alone)
        s = -eq10_15_side_sign(e)
        out["held_rack_force_change_N"] = s * np.asarray(e["rack_force_sim_N"], float)
        out["eq10_rack_force_change_N"] = s * np.asarray(e["rack_force_eq10_N"], float)
    out["sim_rz_change_deg"] = np.asarray(e["rz_change_sim_deg"], float)
    out["eq15_rz_change_deg"] = np.asarray(e["rz_change_eq15_deg"], float)
    return out


def eq10_15_figure(e: dict, xlabel: str, title: str):
    """Eq. 10 and 15 beside the simulation, in the sign conventions of the K&C figure: the
    rack force as the steering's force on the rack (+ toward +y, :data:`RACK_FORCE_LABEL`;
    the change of the steering force that holds the rack, the opposite of the tie rods'
    force that :func:`jaxsusp.eq10_15` returns for a left-side case), the wheel's rotation as
    a toe change (+ toe-in, the loaded wheel: -r_z in that side's frame). `e`: the dict of
    :func:`jaxsusp.eq10_15`; `xlabel` names the force (it picks the levers in the legend)."""
    plt = _plt()
    steered = "rack_force_sim_N" in e  # an unsteered axle (no rack) has eq. 15 alone
    fig, axes = plt.subplots(1, 2 if steered else 1, figsize=(10 if steered else 5.5, 4.0))
    axes = np.atleast_1d(axes)
    F = np.asarray(e["force_N"])
    k, el, lever_sign = _eq10_15_levers(xlabel)

    def signed(sign):
        return "−" if sign < 0 else ""

    if steered:
        s = -eq10_15_side_sign(e)  # tie rods' force (loaded side's frame) -> steering's
        a = axes[0]
        a.plot(F, s * np.asarray(e["rack_force_sim_N"]), "-o", ms=3, label="simulated (rack held)")
        a.plot(
            F,
            s * np.asarray(e["rack_force_eq10_N"]),
            "--x",
            ms=5,
            label=f"eq. 10: {signed(s * lever_sign)}∫ {k} / i_steer dF",
        )
        a.set_ylabel("change of " + RACK_FORCE_LABEL)
    b = axes[-1]
    b.plot(F, -np.asarray(e["rz_change_sim_deg"]), "-o", ms=3, label="simulated, −r_z")
    b.plot(
        F,
        -np.asarray(e["rz_change_eq15_deg"]),
        "--x",
        ms=5,
        label=f"eq. 15: {signed(-lever_sign)}∫ {el} · c6,6 dF",
    )
    if "toe_change_sim_deg" in e:
        b.plot(
            F,
            np.asarray(e["toe_change_sim_deg"]),
            "-",
            lw=0.8,
            color="0.5",
            label="simulated toe angle",
        )
    b.set_ylabel("toe change of the loaded wheel\n(+ toe-in) [deg]")
    for ax in axes:
        ax.set_xlabel(xlabel)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_eq10_15(e: dict, xlabel: str, title: str, path):
    """:func:`eq10_15_figure`, saved to `path`."""
    plt = _plt()
    fig = eq10_15_figure(e, xlabel, title)
    save_figure(fig, path, dpi=110)
    plt.close(fig)


def plot_targets(problem, before: dict, after: dict, title: str, path):
    """:func:`targets_figure`, saved to `path`."""
    plt = _plt()
    fig = targets_figure(problem, before, after, title)
    save_figure(fig, path, dpi=110)
    plt.close(fig)


def target_unit(t) -> str:
    """The unit of an optimisation target's value (that of its terms, from the output
    registry); ``""`` when unknown."""
    units = []
    for term in t.terms:
        o = BY_KEY.get(term[-1])
        u = o.unit if o is not None else ""
        if u not in units:
            units.append(u)
    return units[0] if len(units) == 1 else " / ".join(u for u in units if u)


def target_quantity(t) -> str:
    """An axis label for a target's value: its registry label for a single value (with unit),
    else the expression with the unit."""
    if len(t.terms) == 1 and t.terms[0][-1] in BY_KEY:
        return BY_KEY[t.terms[0][-1]].label
    unit = target_unit(t)
    return f"{t.value} [{unit}]" if unit else t.value


def target_window(t) -> tuple:
    """``(lower, upper)`` of what meets a target: its window, or target ± tolerance (the
    target value twice without a tolerance)."""
    if t.window is not None:
        return float(t.window[0]), float(t.window[1])
    tol = float(t.tolerance) if t.tolerance else 0.0
    return float(t.target) - tol, float(t.target) + tol


def target_text(t) -> str:
    """What a target asks, with units: ``in [0, 5] mm`` or ``= 32 ± 1.5 N/mm``."""
    unit = target_unit(t)
    u = f" {unit}" if unit else ""
    if t.window is not None:
        return f"in [{t.window[0]:g}, {t.window[1]:g}]{u}"
    return f"= {t.target:g}" + (f" ± {t.tolerance:g}" if t.tolerance else "") + u


def _target_steps(problem, i: int, x) -> np.ndarray:
    """The steps (of the case's ``x``) that target `i` acts on: the problem's mask, else the
    target's range."""
    masks = getattr(problem, "masks", None)
    if masks is not None:
        return np.asarray(masks[i])[: len(x)]
    t = problem.targets[i]
    if t.range is None:
        return np.ones(len(x), bool)
    return (x >= t.range[0] - 1e-9) & (x <= t.range[1] + 1e-9)


def targets_figure(problem, before: dict, after: dict, title: str):
    """One panel per optimisation target: the value over its load case before (dashed) and
    after (solid), left wheel blue (drawn wider, under the right one) and right wheel red,
    what meets the target shaded green over the target's range of the swept input (a window,
    or target ± tolerance with the target drawn). A target at a single input value (``range
    = [0, 0]``) gets a bar with caps at that input and its band across the panel, the y axis
    zoomed to the band and the values there, which a note gives. Every band lies inside its
    panel's limits; the panel's title says what is asked, with units, and whether it is met
    before and after. `before`, `after`: the objective's ``aux`` at the two designs."""
    plt = _plt()
    n = len(problem.targets)
    cols = min(3, n)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.8 * cols, 3.6 * rows), squeeze=False)
    green = "tab:green"
    for i, t in enumerate(problem.targets):
        ax = axes[i // cols][i % cols]
        case = problem.cases[problem.case_index[i]]
        x = np.asarray(case.values, float)
        steps = _target_steps(problem, i, x)
        a, b = (float(t.range[0]), float(t.range[1])) if t.range is not None else (x.min(), x.max())
        lo, hi = target_window(t)
        point = b - a < 1e-9 * (float(np.ptp(x)) or 1.0)
        unit = target_unit(t)
        vals = {}
        for aux, style, lab in ((before, "--", "before"), (after, "-", "after")):
            v = np.asarray(aux["values"][i], float)[: case.n]
            vals[lab] = v[steps]
            for k, side in enumerate(t.sides):
                left = side == "left"
                ax.plot(
                    x,
                    v[:, k],
                    style,
                    marker=".",
                    ms=4,
                    color="tab:blue" if left else "tab:red",
                    lw=2.6 if left else 1.2,
                    alpha=0.75 if left else 1.0,
                    zorder=2 if left else 3,
                    label=f"{lab} {side}",
                )
        if point:  # one input value: a bar with caps there, the band across the panel
            ax.axhspan(lo, hi, color=green, alpha=0.12, lw=0, zorder=0)
            mid = 0.5 * (lo + hi) if t.window is not None else float(t.target)
            ax.errorbar(
                [a],
                [mid],
                yerr=[[mid - lo], [hi - mid]],
                fmt="none" if t.window is not None else "D",
                color=green,
                ms=6,
                lw=2.5,
                capsize=8,
                capthick=2,
                zorder=5,
            )
            shown = np.concatenate([vals["before"].ravel(), vals["after"].ravel(), [lo, hi]])
            shown = shown[np.isfinite(shown)]
            pad = 0.4 * max(float(np.ptp(shown)), hi - lo, 1e-9 * max(1.0, abs(mid)))
            ax.set_ylim(float(shown.min()) - pad, float(shown.max()) + pad)
            u = f" {unit}" if unit else ""
            ax.text(
                0.02,
                0.97,
                f"at {a:g}: before {_span(vals['before'])}, after {_span(vals['after'])}{u}"
                "\n(y zoomed to the target)",
                transform=ax.transAxes,
                va="top",
                fontsize=7,
                bbox={"fc": "white", "ec": "0.8", "alpha": 0.9},
                zorder=6,
            )
        else:
            ax.fill_between([a, b], lo, hi, color=green, alpha=0.18, lw=0, zorder=0)
            for y in {lo, hi}:
                ax.plot([a, b], [y, y], color=green, lw=1.0, ls=":" if t.window else "-")
            if t.window is None:
                ax.plot([a, b], [t.target, t.target], color=green, lw=1.5)
            # The band inside the limits even where the values are far from it.
            y0, y1 = ax.get_ylim()
            pad = 0.05 * max(hi - lo, y1 - y0)
            ax.set_ylim(min(y0, lo - pad), max(y1, hi + pad))
        ax.set_xlabel(case.input_label)
        ax.set_ylabel(target_quantity(t), fontsize=8)
        where = ""
        if t.range is not None:
            where = f" at {a:g}" if point else f" over [{a:g}, {b:g}]"
        sides = "both wheels" if len(t.sides) == 2 else f"{t.sides[0]} wheel"
        met = [t.assess(vals[k])[2] if vals[k].size else None for k in ("before", "after")]
        word = {True: "yes", False: "NO", None: "-"}
        ax.set_title(
            f"{t.name} @ {t.case}\n{target_text(t)}{where}, {sides}; "
            f"met: {word[met[0]]} -> {word[met[1]]}",
            fontsize=8.5,
        )
        ax.grid(True, lw=0.3)
        if i == 0:
            ax.legend(fontsize=7)
    for j in range(n, rows * cols):
        axes[j // cols][j % cols].axis("off")
    fig.suptitle(
        title + "  (green: what meets the target, over its steps; blue left, red right wheel)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def _span(v) -> str:
    v = np.asarray(v, float)
    v = v[np.isfinite(v)]
    if not v.size:
        return "-"
    lo, hi = float(v.min()), float(v.max())
    return f"{lo:.4g}" if abs(hi - lo) < 5e-4 * max(abs(lo), 1.0) else f"{lo:.4g} .. {hi:.4g}"


def _ranks(a):
    a = np.asarray(a, float)
    r = np.empty(len(a))
    r[np.argsort(a, kind="stable")] = np.arange(len(a))
    return r


def rank_correlation(table: list, xcols: list, ycols: list) -> np.ndarray:
    """Spearman rank correlation (ties broken by order) of every `ycols` column with every
    `xcols` column over the rows of `table` whose values are finite; NaN where a column is
    constant or fewer than three rows remain."""
    out = np.full((len(ycols), len(xcols)), np.nan)
    for i, yc in enumerate(ycols):
        y = np.array([r[yc] for r in table], float)
        for j, xc in enumerate(xcols):
            x = np.array([r[xc] for r in table], float)
            ok = np.isfinite(x) & np.isfinite(y)
            if ok.sum() < 3 or np.ptp(x[ok]) == 0 or np.ptp(y[ok]) == 0:
                continue
            out[i, j] = np.corrcoef(_ranks(x[ok]), _ranks(y[ok]))[0, 1]
    return out


def plot_doe(problem, design, table: list, title: str, out):
    """``margins.png`` (each target's margin over the samples that assembled, met share in the
    title) and ``correlation.png`` (rank correlation of each margin with each variable)."""
    from pathlib import Path

    from ._doe import target_labels

    plt = _plt()
    out = Path(out)
    labels = target_labels(problem)
    ok = [r for r in table if r["status"] == "ok"]
    n = len(labels)
    cols = min(3, n)
    nrows = -(-n // cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4.6 * cols, 3.0 * nrows), squeeze=False)
    for i, lab in enumerate(labels):
        ax = axes[i // cols][i % cols]
        m = np.array([r[f"margin:{lab}"] for r in ok], float)
        m = m[np.isfinite(m)]
        if m.size:
            ax.hist(m, bins=min(40, max(5, m.size // 4)), color="tab:blue", alpha=0.8)
        ax.axvline(0.0, color="tab:red", lw=1.0)
        x0, x1 = ax.get_xlim()
        if x1 > 0:  # the margins that meet the target: shaded
            ax.axvspan(0.0, x1, color="tab:green", alpha=0.1, lw=0, zorder=0)
            ax.set_xlim(x0, x1)
        met = sum(r[f"met:{lab}"] == "true" for r in ok)
        t = problem.targets[i]
        unit = f" [{target_unit(t)}]" if target_unit(t) else ""
        meets = f"met in {met}/{len(ok)}" if t.window or t.tolerance else "nothing to meet"
        ax.set_title(f"{lab}\n{target_text(t)}: {meets}", fontsize=8)
        ax.set_xlabel(f"margin{unit} (> 0: inside, < 0: outside by)", fontsize=8)
        ax.set_ylabel("samples", fontsize=8)
        ax.tick_params(labelsize=7)
    for j in range(n, nrows * cols):
        axes[j // cols][j % cols].set_visible(False)
    fig.suptitle(f"{title}: {len(ok)} assembled, {len(table) - len(ok)} failed", fontsize=10)
    fig.tight_layout()
    save_figure(fig, out / "margins.png", dpi=110)
    plt.close(fig)

    xcols = [f"x:{v.name} [{v.unit}]" for v in design.variables]
    ycols = [f"margin:{lab}" for lab in labels]
    rho = rank_correlation(ok, xcols, ycols)
    width = min(16.0, max(7.0, 4.5 + 0.55 * len(xcols)))
    fig, ax = plt.subplots(figsize=(width, max(4.0, 2.8 + 0.4 * len(ycols))))
    im = ax.imshow(np.nan_to_num(rho), cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
    ax.set_xticks(
        range(len(xcols)),
        [f"{v.name} [{v.unit}]" for v in design.variables],
        rotation=60,
        ha="right",
        fontsize=7,
    )
    ax.set_yticks(range(len(ycols)), labels, fontsize=7)
    for i in range(rho.shape[0]):
        for j in range(rho.shape[1]):
            if np.isfinite(rho[i, j]) and abs(rho[i, j]) >= 0.3:
                ax.text(j, i, f"{rho[i, j]:.1f}", ha="center", va="center", fontsize=6)
    fig.colorbar(im, ax=ax, label="rank correlation (Spearman)")
    ax.set_title(
        f"{title}\nrank correlation of each target's margin with each variable "
        "(+: raising the variable raises the margin; shown where |value| >= 0.3)",
        fontsize=9,
    )
    fig.tight_layout()
    save_figure(fig, out / "correlation.png", dpi=110)
    plt.close(fig)


def layout_figure(model, title: str = ""):
    """The axle's layout at design in three views (side x-z, rear y-z, top x-y; Adams frame,
    mm): each body drawn as lines from its reference point to the points where its joints and
    elements act (a link is the line between its ends), joints to the body as squares,
    springs and two-force links as lines of their own, the wheel centres as circles. Drawn
    from the model itself, so it shows what is simulated, for any template."""
    from ._model import CHASSIS

    plt = _plt()
    pts = {k: np.asarray(v, float) * 1e3 for k, v in model.points.items()}
    attached: dict = {b: set() for b in range(model.n_bodies)}
    to_body, lines = set(), []
    placeholder = () if model.steered else (model.rack,)  # an unsteered axle's (Model.steered)
    items = [
        it
        for it in list(model.joints) + list(model.elements)
        if getattr(it, "i", None) not in placeholder
    ]
    for it in items:
        keys = []
        for end, key in (("i", "key_i"), ("j", "key_j")):
            if hasattr(it, key):
                keys.append((getattr(it, end), getattr(it, key)))
        if not keys and hasattr(it, "key"):
            keys = [(it.i, it.key), (it.j, it.key)]
        if len(keys) == 2 and keys[0][1] != keys[1][1]:
            lines.append((keys[0][1], keys[1][1], type(it).__name__))
        for body, key in keys:
            if body == CHASSIS:
                to_body.add(key)
            elif key in pts:
                attached[body].add(key)
    views = (
        ("side view", 0, 2, "x (rearward) [mm]"),
        ("rear view", 1, 2, "y (right) [mm]"),
        ("top view", 1, 0, "y (right) [mm]"),
    )
    fig, axes = plt.subplots(1, 3, figsize=(15, 5))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, (name, a, b, xl) in zip(axes, views):
        for n, body in enumerate(attached):
            if body in placeholder:
                continue
            ref = pts[model.body_ref[body]]
            c = colours[n % len(colours)]
            for key in sorted(attached[body]):
                ax.plot([ref[a], pts[key][a]], [ref[b], pts[key][b]], "-", color=c, lw=2)
        for ki, kj, kind in lines:
            style = ":" if kind in ("CoilSpring", "Stop") else "--"
            ax.plot([pts[ki][a], pts[kj][a]], [pts[ki][b], pts[kj][b]], style, color="0.3", lw=1)
        for key in sorted(to_body):
            ax.plot(pts[key][a], pts[key][b], "s", color="k", ms=5)
        for w in model.wheels:
            wc = pts[w.center_key]
            ax.plot(wc[a], wc[b], "o", color="k", ms=9, mfc="none", mew=2)
        ax.set_title(name)
        ax.set_xlabel(xl)
        ax.set_ylabel({2: "z (up) [mm]", 0: "x (rearward) [mm]"}[b])
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
    axes[2].invert_yaxis()  # front at the top of the top view
    fig.suptitle(
        (title + ": " if title else "")
        + f"{model.meta('template')} (lines: bodies; squares: to the body; dashed: links "
        "and the beam; dotted: springs and stops; circles: wheel centres)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def fit_figure(problem, kc, before, after, title: str = ""):
    """Measured (dots) against the model before (dashed) and after the fit (solid), one panel
    per channel, in the file's units; a channel with a fitted offset is drawn with it."""
    plt = _plt()
    n = len(problem.channels)
    cols = min(4, n)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.7 * rows), squeeze=False)
    for ax in axes.ravel()[n:]:
        ax.set_visible(False)
    for i, ((k, ch, _), y, b, a) in enumerate(zip(problem.channels, problem.y, before, after)):
        ax = axes.ravel()[i]
        t = kc.tests[k]
        from ._fit import _in_factor

        x = np.asarray(t.case.values) / _in_factor(t)
        y = np.asarray(y)
        for v, style, label in ((b, "--", "before"), (a, "-", "after")):
            v = np.asarray(v)
            if ch.offset:
                v = v + np.mean(y - v)
            ax.plot(x, v / ch.factor, style, color="C0" if label == "after" else "C1", label=label)
        ax.plot(x, y / ch.factor, "k.", ms=4, label="measured")
        side = f" {ch.side}" if ch.side else ""
        ax.set_title(f"{t.name}: {ch.column}", fontsize=9)
        ax.set_xlabel(f"{t.input_column} [{t.input_unit}]", fontsize=8)
        off = " (offset fitted)" if ch.offset else ""
        ax.set_ylabel(f"{ch.output}{side} [{ch.unit}]{off}", fontsize=7)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        if i == 0:
            ax.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.97 if title else 1.0))
    return fig
