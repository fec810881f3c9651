"""The figures and printed tables of the commands, on synthetic data (no sweep is compiled):
the sweep's table (width, readable heads with units, which wheel), the optimiser's target
panels (every window inside its panel, a target at one input value drawn) and its printed
table, the DOE's margins with units, and one sign convention for the rack force in the K&C
and the eq. 10/15 figures."""

from __future__ import annotations

import types

import numpy as np
import pytest

from jaxsusp import _plots
from jaxsusp._objective import Target
from jaxsusp._outputs import BY_KEY, COLUMNS, panels

WIDTH = 120  # the most characters a printed table line may take


# --------------------------------------------------------------------------- the sweep table


def _side_values(n: int, scale: float = 1.0) -> dict:
    rng = np.random.default_rng(0)
    return {k: scale * rng.uniform(-150.0, 150.0, n) for k, _, _ in COLUMNS}


@pytest.mark.parametrize(
    "xname, x",
    [
        ("braking_force_N", np.linspace(0.0, 5000.0, 6)),
        ("steering_wheel_angle_deg", np.linspace(-540.0, 540.0, 6)),
        ("wheel_travel_mm", np.linspace(-50.0, 50.0, 6)),
    ],
)
def test_sweep_table_width_heads_units(xname, x):
    from jaxsusp.cli.sweep import format_table

    values = {"left": _side_values(len(x)), "right": _side_values(len(x), 2.0)}
    values["left"]["toe_deg"][2] = np.nan  # a NaN keeps its column
    values["left"]["i_steer_mm_per_deg"][0] = 12345.678  # a large value keeps the width
    text = format_table(values, x, xname)
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= WIDTH, text
    assert text.startswith("left wheel"), text
    words = xname.rsplit("_", 1)[0].split("_")
    head = next(i for i, line in enumerate(lines) if line.lstrip().startswith(words[0]))
    units = next(i for i, line in enumerate(lines) if "[deg/kNm]" in line)
    # The input's name whole (not cut to nine characters), wrapped over the head lines.
    assert [line.split()[0] for line in lines[head:units]] == words or (
        " ".join(line.split()[0] for line in lines[head:units]) == " ".join(words)
    ), text
    assert f"[{xname.rsplit('_', 1)[1]}]" in lines[units]
    for _, short, unit in COLUMNS:
        assert f" {short}" in lines[units - 1], (short, text)
        assert f"[{unit}]" in lines[units], unit
    rows = lines[units + 1 :]
    assert len(rows) == len(x)
    assert all(len(r.split()) == 1 + len(COLUMNS) for r in rows), rows
    assert "nan" in rows[2].split()
    # The legend names what the short heads mean.
    for phrase in ("scrub radius", "caster trail", "toe neutral point", "toe compliance"):
        assert phrase in " ".join(lines[:head]), phrase


def test_sweep_table_other_wheel_and_no_rack():
    from jaxsusp.cli.sweep import format_table

    x = np.linspace(0.0, 1.0, 3)
    right = _side_values(3)
    right["toe_deg"] = np.array([1.111, 2.222, 3.333])
    text = format_table({"left": _side_values(3), "right": right}, x, "lateral_force_N", "right")
    assert text.startswith("right wheel")
    assert "3.333" in text
    # An axle without a rack has no kinematic-axis values: their columns are left out.
    bare = {k: v for k, v in _side_values(3).items() if not k.startswith(("r_k", "n_k", "p_k"))}
    bare.pop("i_steer_mm_per_deg")
    text = format_table({"left": bare}, x, "vertical_force_N")
    assert " r_k" not in text and " toe" in text
    assert max(len(line) for line in text.splitlines()) <= WIDTH


# --------------------------------------------------------------------------- rack force sign


def _force_values(n: int, rack_force) -> dict:
    """Values for every panel of the force figure, the rack force given."""
    out: dict = {"left": {}, "right": {}, "rack": {}, "axle": {}}
    ramp = np.linspace(0.0, 1.0, n)
    for group, key, _ in panels("force"):
        for g in ("left", "right") if group == "side" else (group,):
            out[g][key] = ramp.copy()
    out["rack"]["rack_force_N"] = np.asarray(rack_force, float)
    return out


def _line_of(fig, ylabel: str):
    ax = next(a for a in fig.axes if a.get_ylabel() == ylabel)
    return ax, np.asarray(ax.get_lines()[0].get_ydata(), float)


@pytest.mark.parametrize("side", ["left", "right"])
def test_rack_force_one_sign_convention(side):
    """The K&C figure's rack force and the eq. 10/15 figure's, given the same rack force of
    the held sweep, are drawn with the same sign and say it in the axis label."""
    plt = _plots._plt()
    F = np.linspace(0.0, 5000.0, 6)
    steering = -0.138 * F - 3.0  # the steering system's force on the held rack (+y), global
    mirror = 1.0 if side == "left" else -1.0
    tie_rods = -(steering - steering[0]) * mirror  # what eq10_15 returns: the tie rods' force
    rz = -1.7e-4 * F
    eq = {
        "force_N": F,
        "rack_force_sim_N": tie_rods,
        "rack_force_eq10_N": tie_rods * 1.001,
        "rz_change_sim_deg": rz,
        "rz_change_eq15_deg": rz * 0.999,
        "toe_change_sim_deg": -rz * 1.02,
        "rack_held": types.SimpleNamespace(values={"rack": {"rack_force_N": steering}}),
    }
    kc = _plots.case_figure(_force_values(len(F), steering), F, "braking force [N]", "kc", "force")
    e10 = _plots.eq10_15_figure(eq, "braking force at the contact patch [N]", "eq")
    try:
        label = BY_KEY["rack_force_N"].label
        assert "+ pushes the rack toward +y" in label
        _, kc_rack = _line_of(kc, label)
        ax = e10.axes[0]
        assert label in ax.get_ylabel()
        eq_rack = np.asarray(ax.get_lines()[0].get_ydata(), float)
        eq10 = np.asarray(ax.get_lines()[1].get_ydata(), float)
        np.testing.assert_allclose(eq_rack, kc_rack - kc_rack[0])
        assert np.sign(eq10[-1]) == np.sign(kc_rack[-1] - kc_rack[0]) == -1.0
        # Eq. 10 in the loaded side's frame, turned to the steering's force (global).
        sign = "−" if side == "left" else ""
        assert ax.get_lines()[1].get_label() == f"eq. 10: {sign}∫ r_k / i_steer dF"
        # The toe panel: + toe-in, as the K&C figure's toe.
        b = e10.axes[1]
        assert "+ toe-in" in b.get_ylabel() and "+ toe-in" in BY_KEY["toe_deg"].label
        np.testing.assert_allclose(b.get_lines()[0].get_ydata(), -rz)
        assert b.get_lines()[0].get_ydata()[-1] > 0
    finally:
        plt.close(kc)
        plt.close(e10)


def test_eq10_15_side_sign_without_the_held_sweep():
    F = np.linspace(0.0, 1.0, 3)
    e = {"force_N": F, "rack_force_sim_N": F}
    assert _plots.eq10_15_side_sign(e) == 1.0
    assert _plots.eq10_15_side_sign({**e, "side": "right"}) == -1.0


# --------------------------------------------------------------------------- the optimiser


def _target(value, case, window=None, target=None, tolerance=None, rng=None, sides=None):
    terms = []
    for n, part in enumerate(value.replace(" - ", " -").replace(" + ", " +").split(" ")):
        sign = -1.0 if part.startswith("-") else 1.0
        key = part.lstrip("+-")
        terms.append((sign if n else 1.0, BY_KEY[key].group, key))
    return Target(
        value,
        value,
        tuple(terms),
        case,
        sides or ("left", "right"),
        window,
        target,
        tolerance,
        1.0,
        1.0,
        rng,
    )


def _problem():
    travel = types.SimpleNamespace(
        name="opt_travel",
        values=tuple(np.linspace(-50.0, 50.0, 11)),
        n=11,
        input_label="wheel travel [mm]",
    )
    braking = types.SimpleNamespace(
        name="opt_braking",
        values=tuple(np.linspace(0.0, 5000.0, 11)),
        n=11,
        input_label="braking force at the contact patch [N]",
    )
    targets = (
        _target("r_k_mm", "opt_travel", window=(0.0, 5.0)),
        _target("r_e_mm - r_k_mm", "opt_travel", window=(5.0, 25.0), rng=(-20.0, 20.0)),
        _target(
            "braking_force_steer_deg_per_kN", "opt_braking", window=(0.0, 0.04), sides=("left",)
        ),
        _target("wheel_rate_N_per_mm", "opt_travel", target=32.0, tolerance=1.5, rng=(0.0, 0.0)),
    )
    cases = (travel, braking)
    index = (0, 0, 1, 0)
    masks = []
    for t, k in zip(targets, index):
        x = np.asarray(cases[k].values)
        lo, hi = t.range if t.range is not None else (-np.inf, np.inf)
        masks.append((x >= lo - 1e-9) & (x <= hi + 1e-9))
    problem = types.SimpleNamespace(
        targets=targets, cases=cases, case_index=index, masks=tuple(masks)
    )
    x = np.linspace(-50.0, 50.0, 11)
    stops = 30.0 + 130.0 * (np.abs(x) > 35)  # the stops dwarf the wheel-rate window
    before = {
        "values": [
            np.stack([x / 10 + 6, x / 10 + 6], 1),
            np.stack([x, x], 1),
            np.full((11, 1), 1.5),  # far above its window [0, 0.04]
            np.stack([stops + 5, stops + 5], 1),
        ]
    }
    after = {
        "values": [
            np.stack([x / 20 + 2, x / 20 + 2], 1),
            np.stack([x / 4 + 15, x / 4 + 15], 1),
            np.full((11, 1), 0.02),
            np.stack([stops + 2, stops + 2], 1),
        ]
    }
    return problem, before, after


def test_targets_figure_every_window_visible():
    plt = _plots._plt()
    problem, before, after = _problem()
    fig = _plots.targets_figure(problem, before, after, "synthetic")
    try:
        axes = fig.axes[: len(problem.targets)]
        for ax, t in zip(axes, problem.targets):
            lo, hi = _plots.target_window(t)
            y0, y1 = ax.get_ylim()
            assert y0 < lo and hi < y1, (t.name, (y0, y1), (lo, hi))
            # The band is at least a few per cent of the panel's height.
            assert (hi - lo) / (y1 - y0) > 0.02, (t.name, (y0, y1))
            assert f"[{_plots.target_unit(t)}]" in ax.get_ylabel()
            assert _plots.target_text(t) in ax.get_title()
        wheel_rate = axes[3]
        assert "= 32 ± 1.5 N/mm at 0" in wheel_rate.get_title()
        assert "met: NO -> yes" in wheel_rate.get_title()
        # A range of no width: a bar with caps at x = 0, inside the x limits.
        (bar,) = wheel_rate.containers
        (segments,) = bar.lines[2]
        (x0, ylo), (_, yhi) = segments.get_segments()[0]
        assert x0 == 0.0 and (ylo, yhi) == (30.5, 33.5)
        assert wheel_rate.get_xlim()[0] < 0.0 < wheel_rate.get_xlim()[1]
        assert "met: NO -> yes" in axes[2].get_title()
    finally:
        plt.close(fig)


def test_optimiser_table_fits_without_a_duplicate():
    from jaxsusp.cli.optimize import console_rows, table_text

    problem, before, after = _problem()
    rows = console_rows(problem, before, after)
    text = table_text(rows)
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= WIDTH, text
    assert len(lines) == 1 + len(problem.targets)
    columns = {k: tuple(r[k] for r in rows) for k in rows[0]}
    assert len(set(columns.values())) == len(columns), columns  # no column repeats another
    for row, t in zip(rows, problem.targets):
        assert row["unit"] == BY_KEY[t.terms[0][-1]].unit
    assert "r_e - r_k @ opt_travel in [-20, 20]" in text
    assert "braking_force_steer @ opt_braking (left)" in text
    assert "NO -> yes" in text


# --------------------------------------------------------------------------- the DOE


def test_doe_margins_have_units(tmp_path, monkeypatch):
    from jaxsusp._doe import target_labels
    from jaxsusp.cli.doe import write_summary

    problem, _, _ = _problem()
    design = types.SimpleNamespace(
        variables=[
            types.SimpleNamespace(name="lower_outer.x", unit="mm"),
            types.SimpleNamespace(name="spring.rate", unit="N/mm"),
        ]
    )
    labels = target_labels(problem)
    rng = np.random.default_rng(1)
    table = []
    for n in range(8):
        r = {"sample": n, "status": "ok", "objective": float(n), "targets_met": 0}
        r.update({"all_met": "false", "x:lower_outer.x [mm]": rng.uniform(-5, 5)})
        r["x:spring.rate [N/mm]"] = rng.uniform(50, 90)
        for lab in labels:
            r[f"margin:{lab}"] = rng.uniform(-3, 1)
            r[f"met:{lab}"] = "true" if r[f"margin:{lab}"] >= 0 else "false"
        table.append(r)
    trows = write_summary(tmp_path, "x.toml", problem, table, 8, {"method": "sobol", "seed": 0})
    assert [r["unit"] for r in trows] == ["mm", "mm", "deg/kN", "N/mm"]
    assert "| unit |" in (tmp_path / "summary.md").read_text()

    figures = []
    monkeypatch.setattr(_plots, "save_figure", lambda fig, path, dpi: figures.append(fig))
    plt = _plots._plt()
    monkeypatch.setattr(plt, "close", lambda fig=None: None)
    _plots.plot_doe(problem, design, table, "synthetic", tmp_path)
    try:
        margins, correlation = figures
        for ax, t in zip(margins.axes, problem.targets):
            assert f"margin [{_plots.target_unit(t)}]" in ax.get_xlabel()
            assert _plots.target_text(t) in ax.get_title()
        ticks = [tick.get_text() for tick in correlation.axes[0].get_xticklabels()]
        assert ticks == ["lower_outer.x [mm]", "spring.rate [N/mm]"]
    finally:
        monkeypatch.undo()
        for fig in figures:
            plt.close(fig)


def test_panel_labels_end_with_their_unit_and_state_signs():
    for kind in ("travel", "steering", "force"):
        for _, key, label in panels(kind):
            assert label.endswith(f"[{BY_KEY[key].unit}]".replace("kNm", "kN·m")) or label.endswith(
                "]"
            ), label
    assert "(+ toe-in)" in BY_KEY["toe_deg"].label
    assert "(+ top out)" in BY_KEY["camber_deg"].label
    assert "(+ toward +y)" in BY_KEY["rack_travel_mm"].label
