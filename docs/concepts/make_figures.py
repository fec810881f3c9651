"""Draw the frame and sign conventions of the left wheel: ``python docs/concepts/make_figures.py``
writes ``docs/concepts/conventions.png`` (schematic, not to scale; the views of
:func:`jaxsusp.view_figure` look at the axle the same way)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).resolve().parent
BLUE, RED, GREEN, GREY = "#1f5fa8", "#c0392b", "#2e8b57", "#777777"


def arrow(ax, x0, y0, x1, y1, color, text="", **kw):
    ax.annotate(
        "",
        xy=(x1, y1),
        xytext=(x0, y0),
        arrowprops={"arrowstyle": "-|>", "color": color, "lw": 1.8},
    )
    if text:
        ax.text(x1, y1, text, color=color, **kw)


def wheel(ax, cx, cy, w, h, angle_deg, **kw):
    """A wheel drawn as a rectangle of width `w` and height `h` turned by `angle_deg`
    (counter-clockwise in the picture) about (cx, cy)."""
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)
    pts = [(-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2), (-w / 2, -h / 2)]
    xs = [cx + c * x - s * y for x, y in pts]
    ys = [cy + s * x + c * y for x, y in pts]
    ax.plot(xs, ys, color="black", lw=1.6, **kw)
    ax.plot(
        [cx + s * h * 0.6, cx - s * h * 0.6],
        [cy - c * h * 0.6, cy + c * h * 0.6],
        color=GREY,
        lw=0.8,
        ls=":",
    )


def setup(ax, title):
    ax.set_title(title, fontsize=10)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])
    for s in ax.spines.values():
        s.set_color("#cccccc")


def top_view(ax):
    setup(ax, "top view (front up): frame, toe")
    # Vehicle outline and the two wheels; the left wheel (y < 0) on the left.
    ax.add_patch(plt.Rectangle((-0.9, -1.6), 1.8, 3.2, fill=False, ec=GREY, ls="--"))
    wheel(ax, -1.0, -0.9, 0.22, 0.7, 8)  # left front, toe-in: front toward the centre
    wheel(ax, 1.0, -0.9, 0.22, 0.7, -8)
    wheel(ax, -1.0, 1.0, 0.22, 0.7, 0)
    wheel(ax, 1.0, 1.0, 0.22, 0.7, 0)
    ax.text(0, -1.85, "front", ha="center", color=GREY)
    # Adams frame: x rearward (down the page), y to the right, z up (out of the page).
    arrow(ax, 0, 0, 0, 0.7, BLUE, " x (rearward)", va="center")
    arrow(ax, 0, 0, 0.7, 0, BLUE, " y (right)", va="bottom")
    ax.plot(0, 0, "o", ms=9, mfc="white", mec=BLUE)
    ax.plot(0, 0, ".", color=BLUE)
    ax.text(-0.1, -0.15, "z up", color=BLUE, ha="right")
    ax.text(
        -1.0,
        -1.45,
        "toe + toe-in:\nthe front turned\ntoward the centre",
        ha="center",
        color=RED,
        fontsize=8,
    )
    ax.text(-1.05, -0.2, "left wheel\ny < 0", ha="center", fontsize=8)
    ax.set_xlim(-1.8, 1.8)
    ax.set_ylim(1.8, -2.1)  # front up


def front_view(ax):
    setup(ax, "front view (from ahead: the left wheel on the right)")
    ax.axhline(0, color=GREY, lw=1)
    ax.text(-1.25, 0.03, "ground", color=GREY, fontsize=8)
    # Camber + top outward: the left wheel's top toward the picture's right (clockwise).
    wheel(ax, 0.55, 0.32, 0.22, 0.64, -6.0)
    ax.text(0.95, 0.62, "camber +\ntop outward", color=RED, fontsize=8)
    # Steer axis: top inboard (toward the picture's left) = KPI +.
    k = math.radians(12)
    x_ground = 0.30
    ax.plot([x_ground, x_ground - 0.9 * math.tan(k)], [0.0, 0.9], color=BLUE, lw=2)
    ax.plot([x_ground, x_ground], [0, 0.9], color=GREY, lw=0.8, ls=":")
    ax.text(x_ground - 0.35, 0.95, "KPI +\ntop inboard", color=BLUE, fontsize=8, ha="center")
    ax.plot(0.55, 0.0, "x", color="black")
    ax.annotate(
        "",
        xy=(x_ground, -0.08),
        xytext=(0.55, -0.08),
        arrowprops={"arrowstyle": "<->", "color": BLUE},
    )
    ax.text(
        0.42,
        -0.2,
        "scrub radius +\naxis inboard of\nthe contact point",
        ha="center",
        fontsize=8,
        color=BLUE,
        va="top",
    )
    arrow(ax, -0.9, 0.3, -1.3, 0.3, GREY, "+y", va="bottom", fontsize=8)
    ax.text(-0.35, 0.55, "centre line\nside", color=GREY, fontsize=8, ha="center")
    ax.set_xlim(-1.5, 1.5)
    ax.set_ylim(-0.6, 1.2)


def side_view(ax):
    setup(ax, "side view (from the left: front to the left)")
    ax.axhline(0, color=GREY, lw=1)
    c = plt.Circle((0, 0.32), 0.32, fill=False, color="black", lw=1.6)
    ax.add_patch(c)
    cst = math.radians(8)
    x_ground = -0.12  # axis meets the ground ahead of the contact point: caster trail +
    ax.plot([x_ground, x_ground + 0.9 * math.tan(cst)], [0, 0.9], color=BLUE, lw=2)
    ax.plot([x_ground, x_ground], [0, 0.9], color=GREY, lw=0.8, ls=":")
    ax.text(x_ground + 0.2, 0.95, "caster +\ntop rearward", color=BLUE, fontsize=8)
    ax.plot(0, 0, "x", color="black")
    ax.annotate(
        "", xy=(x_ground, -0.08), xytext=(0, -0.08), arrowprops={"arrowstyle": "<->", "color": BLUE}
    )
    ax.text(
        -0.06,
        -0.2,
        "caster trail +\naxis ahead of\nthe contact point",
        ha="center",
        fontsize=8,
        color=BLUE,
        va="top",
    )
    arrow(ax, 0.55, 0.15, 0.95, 0.15, GREY, " +x", va="center", fontsize=8)
    arrow(ax, 0.55, 0.15, 0.55, 0.5, GREY, " +z, + bump", va="bottom", fontsize=8)
    ax.text(-0.75, 0.1, "front", color=GREY, fontsize=8)
    ax.set_xlim(-1.0, 1.3)
    ax.set_ylim(-0.6, 1.2)


def loads_panel(ax):
    setup(ax, "other signs (left wheel)")
    lines = [
        ("wheel travel", "+ bump (wheel centre up)"),
        ("rack travel, rack force", "+ toward +y (the rack moving right)"),
        ("toe, bump / roll steer", "+ toe-in"),
        ("force / torque steer", "rotation about +z: + toe-out"),
        ("camber (all)", "+ top outward"),
        ("r_k, r_e, kingpin offsets", "+ axis point inboard"),
        ("n_k, n_e, caster offsets", "+ axis point ahead"),
        ("right wheel", "the left's formulas on the mirrored axle"),
        ("C's DOFs", "1–6 left wheel, 7–12 right, 13–18 rack (SI)"),
    ]
    for i, (a, b) in enumerate(lines):
        y = 0.92 - i * 0.105
        ax.text(0.02, y, a, fontsize=8.5, weight="bold", va="top", transform=ax.transAxes)
        ax.text(0.46, y, b, fontsize=8.5, va="top", transform=ax.transAxes)


def main() -> None:
    fig, axs = plt.subplots(2, 2, figsize=(11, 8.5))
    top_view(axs[0, 0])
    front_view(axs[0, 1])
    side_view(axs[1, 0])
    loads_panel(axs[1, 1])
    fig.suptitle("jaxsusp's frame (Adams/Car: x rearward, y right, z up) and signs, left wheel")
    fig.tight_layout()
    out = HERE / "conventions.png"
    fig.savefig(out, dpi=110)
    print(out)


if __name__ == "__main__":
    main()
