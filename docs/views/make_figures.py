"""The README's pictures of the views: ``python docs/views/make_figures.py`` (from the
repository root) writes docs/views/multilink_front.png (the five-link front axle at 20 mm
bump and 5 mm rack travel) and docs/views/multilink_front_frame.png (the last of five frames
of the parallel-travel animation, as ``python -m jaxsusp.view ... --animate`` draws them)."""

from __future__ import annotations

from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)  # jaxsusp computes in float64

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import jaxsusp  # noqa: E402
from jaxsusp._view import step_poses, step_values  # noqa: E402

HERE = Path(__file__).resolve().parent
CONFIG = HERE.parents[1] / "configs" / "multilink_front.toml"


def main():
    model = jaxsusp.load(CONFIG)
    state = jaxsusp.solve(model, wheel_travel=(20.0, 20.0), rack_travel=5.0)
    fig = jaxsusp.view_figure(
        model, state, title="multilink_front (elastokinematic), travel 20 mm, rack 5 mm"
    )
    fig.savefig(HERE / "multilink_front.png", dpi=80)
    plt.close(fig)
    case = jaxsusp.loadcase("parallel_travel", "parallel_travel", -50.0, 50.0, 5)
    res = jaxsusp.run(model, case)
    k = case.n - 1
    fig = jaxsusp.view_figure(
        model, values=step_values(res.values, k), poses=step_poses(res.states.poses, k)
    )
    left = step_values(res.values, k)["left"]
    fig.suptitle(
        f"multilink_front: parallel_travel, step {k + 1} of {case.n}: {case.input_label} = "
        f"{case.values[k]:g}; left toe {float(left['toe_deg']):.3f}°, camber "
        f"{float(left['camber_deg']):.3f}°",
        fontsize=10,
    )
    fig.savefig(HERE / "multilink_front_frame.png", dpi=80)
    plt.close(fig)
    print(f"wrote {HERE}/multilink_front.png and multilink_front_frame.png")


if __name__ == "__main__":
    main()
