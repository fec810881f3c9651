"""The 3D views of every shipped config at design render, with the steering axes of a steered
axle and the toe neutral points alone of an unsteered one (its own file: one compile per
template, beside test_view.py on another worker)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import jaxsusp

SHIPPED = sorted((Path(__file__).resolve().parents[1] / "configs").glob("*.toml"))


@pytest.mark.slow
@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_config_views_render(path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    model = jaxsusp.load(path)
    g = jaxsusp.axle_geometry(model)  # design: solved, with its characteristic values
    assert ("adams" in g["axes"]["left"]) == model.steered
    for side in ("left", "right"):
        assert np.all(np.isfinite(g["axes"][side]["neutral"]))
    assert all(np.all(np.isfinite(p)) for p in g["points"].values())
    fig = jaxsusp.view_figure(model, g=g, title=path.stem)
    assert len(fig.axes) == 4
    plt.close(fig)
