"""``python -m jaxsusp.paper --out DIR``: the paper's Section IV with the five-link example.

Runs ``configs/multilink_front.toml`` (or ``--config``) through the two load cases of the
paper (Buechner et al., Section IV) and writes the equivalents of its figures:

- ``fig04_neutral_points.png``: steering-torque and toe neutral points in top view (left wheel,
  contact patch height), at design and along the wheel travel;
- ``fig05_r_k_r_e.png``, ``fig06_n_k_n_e.png``, ``fig07_p_k_p_e.png``: the lateral,
  longitudinal and vertical lever arms of both axes over parallel wheel travel;
- ``fig08_r_k_braking.png`` ... ``fig13_toe_braking.png``: r_k, i_steer, the rack force
  (simulated with the rack held, beside eq. 10), r_e, c6,6 and the toe (simulated, beside
  eq. 15) over a 0-5 kN one-sided braking sweep at the left contact patch, wheel load held,
  steering wheel held;
- ``findings.json`` / ``findings.md``: each of the paper's findings, what was measured, and
  whether the example reproduces it; ``paper_travel.csv`` and ``paper_braking.csv``.

Exit code 2 with a one-line message for a bad config or an axle that does not assemble.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from jaxsusp._files import save_figure, write_text
from jaxsusp.cli._common import INTERRUPTED, error, in_worker, run_command, start, ticking

DEFAULT_CONFIG = Path(__file__).resolve().parents[3] / "configs" / "multilink_front.toml"
TRAVEL = (-50.0, 50.0)
BRAKING = (0.0, 5000.0)
STEPS = 21


def _cases():
    from jaxsusp._loadcases import loadcase

    travel = loadcase("paper_travel", "parallel_travel", *TRAVEL, STEPS)
    braking = loadcase("paper_braking", "braking", *BRAKING, STEPS, side="left")
    return travel, braking


def _np(values):
    return {g: {k: np.asarray(v) for k, v in d.items()} for g, d in values.items()}


def _stop_forces(model, res, name):
    import jax

    try:
        stop = model.element(name)
    except KeyError:
        return None
    return np.asarray(
        jax.vmap(lambda poses: stop.stop_force(stop.deflection(model, poses)[0]))(res.states.poses)
    )


def run(config=DEFAULT_CONFIG) -> dict:
    """Both load cases and the eq. 10 / 15 check; numpy data for the figures and findings."""
    import jaxsusp

    model = jaxsusp.load(config)
    if not model.steered:
        raise jaxsusp.ConfigError(
            f"{config}: the paper's analysis needs a steered axle (the kinematic steering "
            "axis r_k, n_k, p_k and i_steer, the rack force of eq. 10); this one has toe links "
            "and no rack: run python -m jaxsusp.sweep on it for its elastic axis and eq. 15"
        )
    travel, braking = _cases()
    tr = jaxsusp.run(model, travel)
    br = jaxsusp.run(model, braking)
    eq = jaxsusp.eq10_15(model, braking, br)
    return {
        "config": str(config),
        "travel_mm": np.asarray(travel.values),
        "force_N": np.asarray(braking.values),
        "travel": _np(tr.values),
        "braking": _np(br.values),
        "eq": {k: np.asarray(v) for k, v in eq.items() if k != "rack_held"},
        "braking_rack_held": _np(eq["rack_held"].values),
        "bump_stop_N": _stop_forces(model, tr, "L.bump_stop"),
        "rebound_stop_N": _stop_forces(model, tr, "L.rebound_stop"),
    }


# --------------------------------------------------------------------------- findings


def _rel_err(a, b):
    return float(np.max(np.abs(a - b)) / np.ptp(b))


def _step_near(p, x, force):
    """Whether ``p`` has a step (kink) where ``force`` (a stop's) engages or lets go.

    The kink is the second difference of ``p`` at the engagement's edges (within one step),
    against the median second difference over the sweep.
    """
    if force is None:
        return False, "no stop in the model"
    engaged = np.flatnonzero(force > 1.0)
    if engaged.size == 0:
        return False, "does not engage in the sweep"
    d2 = np.abs(np.diff(p, 2))  # d2[i] belongs to point i + 1
    med = max(float(np.median(d2)), 1e-12)
    edges = {int(engaged[0]), int(engaged[-1])} - {0, len(x) - 1}
    if not edges:
        return False, "engaged over the whole sweep"
    ratio = max(float(d2[max(k - 2, 0) : min(k + 1, len(d2))].max()) / med for k in sorted(edges))
    span = f"{x[engaged[0]]:+.0f}..{x[engaged[-1]]:+.0f} mm"
    return ratio > 5.0, f"engaged over {span}, kink there {ratio:.0f}x the median"


def findings(d: dict) -> list:
    """The paper's Section IV findings, each measured on the run (dicts)."""
    x = d["travel_mm"]
    t = d["travel"]["left"]
    b = d["braking"]["left"]
    eq = d["eq"]
    i0 = int(np.argmin(np.abs(x)))
    bump = x > 0
    out = []

    def add(key, text, ok, measured):
        out.append({"id": key, "statement": text, "reproduced": bool(ok), "measured": measured})

    rk, re = t["r_k_mm"], t["r_e_mm"]
    add(
        "rk_const_re_varies",
        "over parallel wheel travel r_k is nearly constant while r_e varies widely",
        np.ptp(re) > 3.0 * np.ptp(rk),
        f"r_k range {np.ptp(rk):.1f} mm, r_e range {np.ptp(re):.1f} mm over "
        f"{x[0]:+.0f}..{x[-1]:+.0f} mm",
    )
    add(
        "rk_below_re_in_bump",
        "in bump the scrub radius r_k is smaller than r_e",
        bool(np.all(rk[bump] < re[bump])),
        f"r_k - r_e in bump from {np.min(rk[bump] - re[bump]):+.1f} to "
        f"{np.max(rk[bump] - re[bump]):+.1f} mm",
    )
    vals = {k: float(t[k][i0]) for k in ("r_k_mm", "n_k_mm", "r_e_mm", "n_e_mm")}
    add(
        "inboard_and_ahead",
        "at design both neutral points lie inboard of and ahead of the contact patch",
        all(v > 0 for v in vals.values()),
        ", ".join(f"{k[:-3]} = {v:+.1f} mm" for k, v in vals.items()),
    )
    nk, ne = t["n_k_mm"], t["n_e_mm"]
    add(
        "n_rise_in_bump",
        "n_k and n_e increase in bump and decrease in rebound, varying less than r_e",
        nk[-1] > nk[i0] > nk[0]
        and ne[-1] > ne[i0] > ne[0]
        and max(np.ptp(nk), np.ptp(ne)) < np.ptp(re),
        f"n_k {nk[0]:+.1f} / {nk[i0]:+.1f} / {nk[-1]:+.1f} mm, n_e {ne[0]:+.1f} / "
        f"{ne[i0]:+.1f} / {ne[-1]:+.1f} mm (rebound / design / bump)",
    )
    pk, pe = t["p_k_mm"], t["p_e_mm"]
    # The trend, apart from the steps the stops cause: compare design with the full bump and
    # with the deepest rebound step before a stop acts.
    stops = [f for f in (d["bump_stop_N"], d["rebound_stop_N"]) if f is not None]
    free = np.ones_like(x, bool)
    for f in stops:
        free &= f <= 1.0
    reb = np.flatnonzero(free & (x < 0))
    j = int(reb[0]) if reb.size else 0
    add(
        "p_rise_in_bump",
        "p_k and p_e increase in bump and decrease in rebound (apart from the steps at the "
        "stops), p_e varying more than p_k",
        pk[-1] > pk[i0] > pk[j] and pe[-1] > pe[i0] > pe[j] and np.ptp(pe) > np.ptp(pk),
        f"p_k {pk[j]:+.1f} / {pk[i0]:+.1f} / {pk[-1]:+.1f} mm, p_e {pe[j]:+.1f} / "
        f"{pe[i0]:+.1f} / {pe[-1]:+.1f} mm at {x[j]:+.0f} / 0 / {x[-1]:+.0f} mm",
    )
    ok_b, m_b = _step_near(pe, x, d["bump_stop_N"])
    ok_r, m_r = _step_near(pe, x, d["rebound_stop_N"])
    add(
        "pe_steps_at_stops",
        "the stops cause steps in p_e (at least one of bump and rebound stop)",
        ok_b or ok_r,
        f"bump stop: {m_b}; rebound stop: {m_r}",
    )
    F = d["force_N"]
    rkb = b["r_k_mm"]
    add(
        "rk_falls_braking",
        "r_k falls under one-sided braking (the tension-strut bushing stiffens)",
        rkb[-1] < rkb[0],
        f"r_k {rkb[0]:+.2f} mm at 0 N, {rkb[-1]:+.2f} mm at {F[-1]:.0f} N",
    )
    ist = b["i_steer_mm_per_deg"]
    add(
        "i_steer_const",
        "i_steer is nearly constant under braking (within 5 %)",
        np.ptp(ist) / np.mean(np.abs(ist)) < 0.05,
        f"i_steer {ist.min():.3f}..{ist.max():.3f} mm/deg "
        f"({100 * np.ptp(ist) / np.mean(np.abs(ist)):.1f} %)",
    )
    reb = b["r_e_mm"]
    add(
        "re_rises_braking",
        "r_e rises under braking: the toe neutral point moves away from the contact patch",
        reb[-1] > reb[0] > 0,
        f"r_e {reb[0]:+.1f} mm at 0 N, {reb[-1]:+.1f} mm at {F[-1]:.0f} N",
    )
    e10 = _rel_err(eq["rack_force_eq10_N"], eq["rack_force_sim_N"])
    add(
        "eq10_matches",
        "the rack force from eq. 10 matches the simulated rack force (within 1 % of its range)",
        e10 < 0.01,
        f"largest difference {100 * e10:.2f} % of the range "
        f"({np.ptp(eq['rack_force_sim_N']):.0f} N)",
    )
    e15 = _rel_err(eq["rz_change_eq15_deg"], eq["rz_change_sim_deg"])
    add(
        "eq15_matches",
        "the toe change from eq. 15 matches the simulated toe apart from the static toe "
        "(within 1 % of its range)",
        e15 < 0.01,
        f"largest difference {100 * e15:.2f} % of the range "
        f"({np.ptp(eq['rz_change_sim_deg']):.3f} deg); static toe "
        f"{b['toe_deg'][0]:+.3f} deg",
    )
    return out


def findings_markdown(items) -> str:
    rows = ["| finding (paper, Section IV) | reproduced | measured |", "| --- | --- | --- |"]
    for f in items:
        rows.append(
            f"| {f['statement']} <!-- {f['id']} --> | {'yes' if f['reproduced'] else 'no'} "
            f"| {f['measured']} |"
        )
    return "\n".join(rows)


# --------------------------------------------------------------------------- figures


def figures(d: dict, out: Path):
    from jaxsusp._plots import _plt

    plt = _plt()
    x = d["travel_mm"]
    t = d["travel"]["left"]
    b = d["braking"]["left"]
    F = d["force_N"] / 1e3
    eq = d["eq"]
    i0 = int(np.argmin(np.abs(x)))

    def save(fig, name):
        fig.tight_layout()
        save_figure(fig, out / name, dpi=120)
        plt.close(fig)

    # Fig. 4: top view, + ahead up, + inboard to the right (left wheel).
    fig, ax = plt.subplots(figsize=(5.2, 5.2))
    w, half = 205.0, 330.0
    ax.add_patch(plt.Rectangle((-w / 2, -half), w, 2 * half, fill=False, lw=1.2, color="0.4"))
    ax.plot(t["r_k_mm"], t["n_k_mm"], "-", color="C0", alpha=0.5, lw=1)
    ax.plot(t["r_e_mm"], t["n_e_mm"], "-", color="C3", alpha=0.5, lw=1)
    ax.plot(
        t["r_k_mm"][i0],
        t["n_k_mm"][i0],
        "o",
        color="C0",
        ms=8,
        label="steering torque neutral point (r_k, n_k)",
    )
    ax.plot(
        t["r_e_mm"][i0],
        t["n_e_mm"][i0],
        "s",
        color="C3",
        ms=8,
        label="toe neutral point (r_e, n_e)",
    )
    ax.plot(0, 0, "k+", ms=12, label="contact patch")
    ax.set_xlabel("lateral, + inboard [mm]")
    ax.set_ylabel("longitudinal, + ahead [mm]")
    ax.set_title("Fig. 4: neutral points, left wheel, top view\n(lines: over ±50 mm wheel travel)")
    ax.set_aspect("equal")
    lim = max(150.0, 1.2 * np.max(np.abs([t["r_e_mm"], t["n_e_mm"], t["r_k_mm"], t["n_k_mm"]])))
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    save(fig, "fig04_neutral_points.png")

    for num, (k, e, label) in enumerate(
        (
            ("r_k_mm", "r_e_mm", "lateral"),
            ("n_k_mm", "n_e_mm", "longitudinal"),
            ("p_k_mm", "p_e_mm", "vertical"),
        ),
        start=5,
    ):
        fig, ax = plt.subplots(figsize=(5.5, 3.8))
        ax.plot(x, t[k], "-o", ms=3, label=f"{k[:3]} (kinematic axis)")
        ax.plot(x, t[e], "-s", ms=3, label=f"{e[:3]} (toe neutral point)")
        ax.set_xlabel("wheel travel [mm]")
        ax.set_ylabel(f"{label} lever arm [mm]")
        ax.set_title(f"Fig. {num}: {k[:3]} and {e[:3]}, parallel wheel travel")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        save(fig, f"fig0{num}_{k[:3]}_{e[:3]}.png")

    def braking_fig(num, name, series, ylabel, title):
        fig, ax = plt.subplots(figsize=(5.5, 3.8))
        for y, style, label in series:
            ax.plot(F, y, style, ms=4, label=label)
        ax.set_xlabel("braking force, left contact patch [kN]")
        ax.set_ylabel(ylabel)
        ax.set_title(f"Fig. {num}: {title}")
        ax.grid(True, alpha=0.3)
        if len(series) > 1:
            ax.legend(fontsize=8)
        save(fig, f"fig{num:02d}_{name}.png")

    braking_fig(
        8,
        "r_k_braking",
        [(b["r_k_mm"], "-o", "r_k")],
        "scrub radius r_k [mm]",
        "scrub radius, one-sided braking",
    )
    braking_fig(
        9,
        "i_steer_braking",
        [(b["i_steer_mm_per_deg"], "-o", "i_steer")],
        "steering linkage ratio i_steer [mm/deg]",
        "i_steer, one-sided braking",
    )
    braking_fig(
        10,
        "rack_force_braking",
        [
            (eq["rack_force_sim_N"], "-o", "simulated (rack held)"),
            (eq["rack_force_eq10_N"], "--x", "eq. 10: ∫ r_k / i_steer dF"),
        ],
        "rack force change [N]\n(the tie rods' force on the held rack, eq. 10's sign)",
        "rack force, one-sided braking",
    )
    braking_fig(
        11,
        "r_e_braking",
        [(b["r_e_mm"], "-o", "r_e")],
        "toe neutral point r_e [mm]",
        "lateral toe neutral point, braking",
    )
    braking_fig(
        12,
        "c66_braking",
        [(b["c66_deg_per_kNm"], "-o", "c6,6")],
        "rotational compliance c6,6 [deg/kN·m]",
        "c6,6, one-sided braking",
    )
    toe0 = b["toe_deg"][0]
    braking_fig(
        13,
        "toe_braking",
        [
            (b["toe_deg"], "-", "simulated toe angle (with static toe)"),
            (toe0 - eq["rz_change_sim_deg"], "-o", "simulated, from r_z"),
            (toe0 - eq["rz_change_eq15_deg"], "--x", "eq. 15: static toe − ∫ r_e c6,6 dF"),
        ],
        "toe angle, + toe-in [deg]",
        "toe angle, one-sided braking",
    )


def write_csv(d: dict, out: Path):
    from jaxsusp._files import write_columns as _write
    from jaxsusp._outputs import table_columns
    from jaxsusp._plots import eq10_15_columns

    cols = {"wheel_travel_mm_input": d["travel_mm"], **table_columns(d["travel"])}
    _write(out / "paper_travel.csv", cols)
    cols = {"braking_force_N_input": d["force_N"], **table_columns(d["braking"])}
    cols.update(eq10_15_columns(d["eq"]))
    _write(out / "paper_braking.csv", cols)


def _parser():
    p = argparse.ArgumentParser(prog="python -m jaxsusp.paper", description=__doc__.split("\n")[0])
    p.add_argument("--config", type=Path, default=DEFAULT_CONFIG, help="axle config (TOML)")
    p.add_argument("--out", type=Path, default=Path("paper"), help="output folder")
    return p


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    start()
    import jaxsusp
    from jaxsusp.cli._paths import check_out_dir

    if (msg := check_out_dir(args.out)) is not None:  # before the sweeps
        return error(msg)
    try:
        print(f"{args.config}: parallel wheel travel and one-sided braking", flush=True)
        with ticking("solving both load cases (the first time: tracing and compiling; cached)"):
            d = in_worker(lambda: run(args.config))
    except (jaxsusp.ConfigError, jaxsusp.EquilibriumError) as exc:
        return error(str(exc))
    except KeyboardInterrupt:
        print("\ninterrupted before anything was written", file=sys.stderr)
        return INTERRUPTED
    args.out.mkdir(parents=True, exist_ok=True)
    try:
        figures(d, args.out)
        write_csv(d, args.out)
        items = findings(d)
        write_text(args.out / "findings.json", json.dumps(items, indent=1))
        md = findings_markdown(items)
        write_text(args.out / "findings.md", md + "\n")
    except KeyboardInterrupt:
        print(
            f"\ninterrupted while writing {args.out}/: the files there are whole, but not all "
            "of them are written; run the command again",
            file=sys.stderr,
        )
        return INTERRUPTED
    print(md)
    n = sum(f["reproduced"] for f in items)
    print(f"\n{n} of {len(items)} findings reproduced; figures in {args.out}/")
    return 0


if __name__ == "__main__":
    run_command(main)
