"""The 3D views (``jaxsusp.view``): what is drawn is where the solver put it, Adams/Car's
steer axis of a kinematic double wishbone passes through its ball joints (and the C-based
kinematic axis with it), the command writes its figure and never over a file, and an
animation has one frame per step.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import jaxsusp
from jaxsusp._model import Distance, Spherical

ROOT = Path(__file__).resolve().parents[1]
DW = ROOT / "configs" / "double_wishbone.toml"
TRAVEL, RACK = (30.0, 24.0), 10.0


@pytest.fixture(scope="module")
def dw():
    model = jaxsusp.load(DW, mode="kinematic")
    state = jaxsusp.solve(model, wheel_travel=TRAVEL, rack_travel=RACK)
    values = jaxsusp.characteristics(model, state)
    g = jaxsusp.axle_geometry(model, state, values)
    return model, state, values, g


def _distance_to_line(q, p0, e):
    return float(np.linalg.norm(np.cross(q - p0, e)))


@pytest.mark.slow
def test_steer_axes_pass_through_the_ball_joints(dw):
    """Kinematic double wishbone, wheels at 30 / 24 mm, rack 10 mm: Adams/Car's steer axis is
    the line through the ball joints (to 1e-6 mm); so is the C-based kinematic axis, drawn
    from r_k, n_k, KPI_k and caster_k, to 0.05 mm (its inclinations match to 1e-3 deg)."""
    model, state, values, g = dw
    for side, s in (("left", "L"), ("right", "R")):
        for key, tol in (("adams", 1e-6), ("kinematic", 0.05)):
            p0, e = g["axes"][side][key]
            for joint in ("lca_outer", "uca_outer"):
                d = _distance_to_line(g["points"][f"{s}.{joint}"], p0, e)
                assert d < tol, (side, key, joint, d)
        # The tie rod's outer point is off the axis (it steers the wheel about it).
        p0, e = g["axes"][side]["adams"]
        assert _distance_to_line(g["points"][f"{s}.tierod_outer"], p0, e) > 50.0


@pytest.mark.slow
def test_drawn_points_are_the_solved_positions(dw):
    model, state, values, g = dw
    # The wheel centres against the characteristic values' own (another path).
    for side in ("left", "right"):
        wc = g["wheels"][side]["center"]
        want = [float(values[side][f"wheel_center_{a}_mm"]) for a in "xyz"]
        np.testing.assert_allclose(wc, want, atol=1e-9)
    # Every point a joint shares between two bodies lies at one place on both (the solve's
    # constraints), and every two-force link keeps its design length.
    from jaxsusp._view import _world

    for j in model.joints:
        if isinstance(j, Distance):
            p = _world(model, state.poses, j.i, j.key_i)
            q = _world(model, state.poses, j.j, j.key_j)
            L0 = 1e3 * np.linalg.norm(np.asarray(model.points[j.key_i] - model.points[j.key_j]))
            assert abs(np.linalg.norm(p - q) - L0) < 1e-6, j.name
        elif isinstance(j, Spherical):
            p, q = _world(model, state.poses, j.i, j.key), _world(model, state.poses, j.j, j.key)
            np.testing.assert_allclose(p, q, atol=1e-6, err_msg=j.name)
    # Moved: the left wheel centre is 30 mm up, the right 24 mm.
    z0 = 1e3 * float(model.points["L.wheel_center"][2])
    assert abs(g["wheels"]["left"]["center"][2] - z0 - TRAVEL[0]) < 1e-6
    assert abs(g["wheels"]["right"]["center"][2] - z0 - TRAVEL[1]) < 1e-6


@pytest.mark.slow
def test_figure_data_hold_the_solved_points(dw):
    """Every hardpoint of the geometry is a vertex of the front, side and top views' lines
    (projected), and the 3D view holds its 3D position."""
    import matplotlib

    matplotlib.use("Agg")
    model, state, values, g = dw
    fig = jaxsusp.view_figure(model, state, values, g=g)
    front, side, top, iso = fig.axes[:4]

    def vertices(ax):
        out = [np.column_stack(ln.get_data()) for ln in ax.get_lines() if len(ln.get_xdata())]
        return np.vstack(out)

    for ax, (a, b) in ((front, (1, 2)), (top, (1, 0))):
        V = vertices(ax)
        for key, p in g["points"].items():
            d = np.min(np.linalg.norm(V - p[[a, b]], axis=1))
            assert d < 1e-9, (ax.get_title(), key, d)
    V = vertices(side)
    for key, p in g["points"].items():
        if p[1] <= 1.0:  # the side view draws the left (near) corner
            assert np.min(np.linalg.norm(V - p[[0, 2]], axis=1)) < 1e-9, key
    V3 = np.vstack([np.column_stack(ln.get_data_3d()) for ln in iso.get_lines()])
    for key, p in g["points"].items():
        assert np.min(np.linalg.norm(V3 - p, axis=1)) < 1e-9, key
    texts = " ".join(t.get_text() for ax in fig.axes for t in ax.texts)
    for word in ("scrub radius", "caster trail", "KPI", "caster", "r_k", "n_k", "r_e", "n_e"):
        assert word in texts, word


@pytest.mark.slow
def test_view_command_writes_and_never_overwrites(dw, tmp_path, capsys):
    from jaxsusp.cli.view import main

    out = tmp_path / "dw.png"
    argv = [str(DW), "--mode", "kinematic", "--travel", "30", "24", "--rack", "10"]
    assert main([*argv, "--out", str(out)]) == 0
    assert out.stat().st_size > 20_000
    assert "KPI" in capsys.readouterr().out
    assert main([*argv, "--out", str(out)]) == 2
    assert "not overwritten" in capsys.readouterr().err
    assert main([*argv, "--out", str(tmp_path / "x.txt")]) == 2


@pytest.mark.slow
def test_animation_has_one_frame_per_step(tmp_path):
    from PIL import Image

    from jaxsusp.cli.view import main

    gif = tmp_path / "travel.gif"
    argv = [str(DW), "--mode", "kinematic", "--loadcase", "parallel_travel", "--steps", "3"]
    assert main([*argv, "--animate", str(gif)]) == 0
    with Image.open(gif) as im:
        assert im.n_frames == 3
    assert main([*argv, "--animate", str(gif)]) == 2  # not over the first
    assert main([str(DW), "--animate", str(tmp_path / "b.gif")]) == 2  # no --loadcase
