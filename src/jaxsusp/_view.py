"""The axle in 3D at an operating point: its geometry as numbers, and matplotlib views.

:func:`geometry` places everything that is drawn in the global Adams frame (mm) at a solved
state: each body as lines from its reference point to the points where its joints and
elements act, the links, springs and stops as lines of their own, the points joined to the
body, each bushing with its local axes, the wheels with their spin axis, contact point and
tyre outline, and per wheel the three steering axes of the paper (SPEC section 4):

- Adams/Car's steer axis (``kpi_deg``, ``caster_deg``, ``scrub_radius_mm``,
  ``caster_trail_mm``), a line through its ground point;
- the kinematic axis from C (``kpi_k_deg``, ``caster_k_deg``, ``r_k_mm``, ``n_k_mm``);
- the toe neutral point (``r_e_mm``, ``n_e_mm``) on the ground: the elastic axis's.

Ground points: ``+ inboard`` for the offsets along y, ``+ ahead`` (toward -x) for the
trails; Adams/Car's from the contact point (``R`` down in the wheel plane), the C-based ones
(r_k, n_k, r_e, n_e) from the point ``R`` straight below the wheel centre, as the paper's
formulas take them (the lever ``R`` of the contact forces). The views (:func:`view_figure`) are
front, side, top and isometric, with the axes labelled and the scrub radius and caster trail
dimensioned on the ground.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ._model import CHASSIS, Bushing

AXIS_STYLE = {  # label, colour, line style
    "adams": ("Adams/Car steer axis", "C3", "-"),
    "kinematic": ("kinematic axis (C-based: r_k, n_k)", "C0", "--"),
}
ELASTIC_STYLE = ("toe neutral point (r_e, n_e)", "C2")
TYRE_WIDTH = 205.0  # mm, for the outline only
AXIS_ABOVE = 420.0  # mm: how far above the ground the drawn axes reach


def _np(x):
    return np.asarray(x, float)


def _structure(model):
    """(keys per moving body, lines (key_i, body_i, key_j, body_j, kind), keys on the body),
    from the joints and elements (an unsteered axle's placeholder rack left out)."""
    placeholder = () if model.steered else (model.rack,)
    attached: dict = {b: set() for b in range(model.n_bodies) if b not in placeholder}
    lines, to_body = [], set()
    for it in list(model.joints) + list(model.elements):
        if getattr(it, "i", None) in placeholder:
            continue
        ends = []
        for end, key in (("i", "key_i"), ("j", "key_j")):
            if hasattr(it, key):
                ends.append((getattr(it, end), getattr(it, key)))
        if not ends and hasattr(it, "key"):
            ends = [(it.i, it.key), (it.j, it.key)]
        if len(ends) == 2 and ends[0][1] != ends[1][1]:
            (bi, ki), (bj, kj) = ends
            lines.append((ki, bi, kj, bj, type(it).__name__))
        for body, key in ends:
            if body == CHASSIS:
                to_body.add(key)
            elif body in attached and key in model.points:
                attached[body].add(key)
    return attached, lines, sorted(to_body)


def _world(model, poses, body, key):
    X = _np(model.points[key])
    if body == CHASSIS:
        return X * 1e3
    ref = _np(model.points[model.body_ref[body]])
    return (_np(poses.p[body]) + _np(poses.R[body]) @ (X - ref)) * 1e3


def _axis_line(cp, side: str, offset, trail, kpi, caster):
    """Ground point and unit direction (upward) of a steering axis of wheel `side` from its
    offsets at the ground (mm: + inboard, + ahead) and inclinations (deg: + top inboard,
    + top rearward), in the global frame."""
    inboard = 1.0 if side == "left" else -1.0  # the left wheel lies at -y
    g = cp + np.array([-trail, inboard * offset, 0.0])
    e = np.array([np.tan(np.radians(caster)), inboard * np.tan(np.radians(kpi)), 1.0])
    return g, e / np.linalg.norm(e)


def geometry(model, state=None, values=None, poses=None) -> dict:
    """Everything :func:`view_figure` draws, at `state` (default: design), as numpy arrays in
    mm (global Adams frame). `values`: :func:`jaxsusp.characteristics` at `state` (computed
    when not given; it gives the loaded radius and the steering axes). `poses`: the bodies'
    poses in place of a state (a step of a sweep, with that step's `values`). ``values =
    False``: the design position without solving, no steering axes (the loaded radius at
    design), e.g. to compare two designs' layouts.

    Keys: ``points`` (hardpoint key -> position, each on the body it moves with),
    ``bodies`` (per moving body: its reference point and the points it carries), ``lines``
    ((p, q, kind) of links, springs, stops, bars), ``to_body`` (points joined to the body),
    ``bushings`` ((position, 3 x 3 local axes as columns, name)), ``wheels`` (per side:
    ``center``, ``spin`` (outboard unit), ``contact``, ``tyre`` (two (n, 3) outlines)) and
    ``axes`` (per side: ``adams`` and ``kinematic`` as (ground point, unit direction),
    ``neutral`` the toe neutral point; absent on an unsteered axle, which has the neutral
    point alone), ``values`` (the characteristic values used).
    """
    from ._characteristics import characteristics, contact_point
    from ._model import bushing_frame, extended

    layout_only = values is False
    if layout_only:
        if state is not None or poses is not None:
            raise ValueError("geometry: values=False draws the design position only")
        values = {"left": {}, "right": {}}
    elif values is None:
        from ._equilibrium import solve

        if poses is not None:
            raise ValueError("geometry: give the values of the step with its poses")
        state = solve(model) if state is None else state
        values = characteristics(model, state)
    if poses is None:
        poses = model.design_poses() if state is None else state.poses
    attached, lines, to_body = _structure(model)
    points: dict = {}
    bodies = []
    for body, keys in attached.items():
        ref = _world(model, poses, body, model.body_ref[body])
        pts = {k: _world(model, poses, body, k) for k in sorted(keys)}
        bodies.append((model.body_names[body], ref, pts))
        for k, v in pts.items():
            points.setdefault(k, v)
    for k in to_body:
        points.setdefault(k, _world(model, poses, CHASSIS, k))
    drawn = [
        (_world(model, poses, bi, ki), _world(model, poses, bj, kj), kind)
        for ki, bi, kj, bj, kind in lines
    ]
    ext = extended(model, poses)
    bushings = []
    for e in model.elements:
        if not isinstance(e, Bushing) or (not model.steered and e.i == model.rack):
            continue
        from ._model import axis_of

        z = _np(axis_of(model, e.axis))
        xr = _np(axis_of(model, e.x_ref))
        F = _np(bushing_frame(z[None], xr[None])[0])
        Rj = _np(ext[1][e.j])
        bushings.append((_world(model, poses, e.j, e.key), Rj @ F, e.name))
    wheels, axes = {}, {}
    for i, w in enumerate(model.wheels):
        wc = _world(model, poses, w.carrier, w.center_key)
        s = _np(poses.R[w.carrier]) @ _np(w.spin_axis_design())
        v = values[w.side]
        R = 1e3 * float(w.loaded_radius) if layout_only else float(v["loaded_radius_mm"])
        cp = _np(contact_point(jnp.asarray(wc), jnp.asarray(s), jnp.asarray(R)))
        down = np.array([0.0, 0.0, -1.0])
        u = down - (down @ s) * s
        u /= np.linalg.norm(u)
        t = np.cross(s, u)
        ang = np.linspace(0.0, 2.0 * np.pi, 73)
        ring = R * (np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * t)
        half = 0.5 * TYRE_WIDTH * s
        tyre = (wc + ring + half, wc + ring - half)
        wheels[w.side] = {"center": wc, "spin": s, "contact": cp, "tyre": tyre, "radius": R}
        below = wc - np.array([0.0, 0.0, R])
        wheels[w.side]["below"] = below
        a = {}
        if "kpi_deg" in v:
            a["adams"] = _axis_line(
                cp,
                w.side,
                v["scrub_radius_mm"],
                v["caster_trail_mm"],
                v["kpi_deg"],
                v["caster_deg"],
            )
            # The C-based values are measured from the point R below the wheel centre (the
            # paper's contact point: the lever R of the wheel forces, camber neglected).
            a["kinematic"] = _axis_line(
                below, w.side, v["r_k_mm"], v["n_k_mm"], v["kpi_k_deg"], v["caster_k_deg"]
            )
        inboard = 1.0 if w.side == "left" else -1.0
        if layout_only:
            axes[w.side] = a
            continue
        a["neutral"] = below + np.array([-float(v["n_e_mm"]), inboard * float(v["r_e_mm"]), 0.0])
        axes[w.side] = a
        del i
    return {
        "points": points,
        "bodies": bodies,
        "lines": drawn,
        "to_body": [points[k] for k in to_body],
        "bushings": bushings,
        "wheels": wheels,
        "axes": axes,
        "values": values,
    }


# --------------------------------------------------------------------------- drawing

VIEWS = {
    # name: (horizontal axis, vertical axis, invert horizontal, labels)
    "front": (1, 2, True, ("y (right) [mm]", "z (up) [mm]")),
    "side": (0, 2, False, ("x (rearward) [mm]", "z (up) [mm]")),
    "top": (1, 0, False, ("y (right) [mm]", "x (rearward) [mm]")),
}
TITLES = {
    "front": "front view (from ahead: the left wheel on the right)",
    "side": "side view (from the left: the left corner)",
    "top": "top view (front up)",
}


def _draw(ax, g: dict, a: int, b: int, *, threed: bool = False, label: bool = True, near=None):
    """Draw geometry `g` on `ax`: a 2D view onto axes (a, b) or, with `threed`, in 3D.
    `near`: ``"left"`` draws only what lies on the left half (y <= 0), the side view's near
    side, so that the far corner does not cover it."""

    def P(*pts):
        arr = np.asarray(pts)
        if threed:
            return arr[:, 0], arr[:, 1], arr[:, 2]
        if near == "left" and np.any(arr[:, 1] > 1.0):
            return [], []
        return arr[:, a], arr[:, b]

    colours = [f"C{k}" for k in (4, 5, 6, 8, 9, 1, 7)]
    for n, (_, ref, pts) in enumerate(g["bodies"]):
        c = colours[n % len(colours)]
        for p in pts.values():
            ax.plot(*P(ref, p), "-", color=c, lw=2)
    for p, q, kind in g["lines"]:
        style = ":" if kind in ("CoilSpring", "Stop") else "--"
        ax.plot(*P(p, q), style, color="0.3", lw=1.2)
    if g["to_body"]:
        ax.plot(*P(*g["to_body"]), "s", color="k", ms=4, ls="none")
    for p, F, _ in g["bushings"]:
        for k, c in enumerate(("r", "g", "b")):
            ax.plot(*P(p, p + 25.0 * F[:, k]), "-", color=c, lw=0.8)
    for side, w in g["wheels"].items():
        for ring in w["tyre"]:
            ax.plot(*P(*ring), "-", color="0.55", lw=0.8)
        ax.plot(*P(w["center"]), "o", color="k", ms=5, mfc="none")
        ax.plot(*P(w["contact"]), "x", color="k", ms=6)
        ax.plot(*P(w["center"], w["center"] + 120.0 * w["spin"]), "-", color="k", lw=0.8)
        first = label and side == "left"
        for key, (name, c, ls) in AXIS_STYLE.items():
            if key not in g["axes"][side]:
                continue
            p0, e = g["axes"][side][key]
            p1 = p0 + e * AXIS_ABOVE / e[2]
            ax.plot(*P(p0, p1), ls, color=c, lw=1.8, label=name if first else None)
            ax.plot(*P(p0), "o", color=c, ms=4)
        if "neutral" in g["axes"][side]:
            name, c = ELASTIC_STYLE
            ne = g["axes"][side]["neutral"]
            ax.plot(*P(ne), "*", color=c, ms=11, label=name if first else None)


def _dimension(ax, p, q, a: int, b: int, text: str, offset: float, colour: str):
    """A dimension line from `p` to `q` (projected on axes a, b) drawn `offset` below them,
    with its value."""
    pa, qa = np.array([p[a], p[b] - offset]), np.array([q[a], q[b] - offset])
    ax.annotate("", xy=qa, xytext=pa, arrowprops={"arrowstyle": "<->", "color": colour, "lw": 0.9})
    for end, src in ((pa, p), (qa, q)):
        ax.plot([src[a], end[0]], [src[b], end[1]], "-", color=colour, lw=0.5)
    mid = 0.5 * (pa + qa)
    ax.text(mid[0], mid[1] - 0.35 * offset, text, color=colour, fontsize=7, ha="center", va="top")


def view_figure(
    model, state=None, values=None, title: str = "", g: dict | None = None, poses=None, fig=None
):
    """Front, side, top and isometric views of the axle at `state` (default: design) with
    both steering axes and the toe neutral points; the front and side views carry KPI,
    caster, scrub radius and caster trail of the left wheel (Adams/Car's axis and the
    C-based one), the top view the neutral points' r_e and n_e."""
    from ._plots import _plt

    plt = _plt()
    g = geometry(model, state, values, poses) if g is None else g
    fig = plt.figure(figsize=(15, 11)) if fig is None else fig
    axes = {
        "front": fig.add_subplot(2, 2, 1),
        "side": fig.add_subplot(2, 2, 2),
        "top": fig.add_subplot(2, 2, 3),
    }
    iso = fig.add_subplot(2, 2, 4, projection="3d")
    v = g["values"]["left"]
    wl = g["wheels"]["left"]
    steered = "adams" in g["axes"]["left"]
    for name, ax in axes.items():
        a, b, invert, (xl, yl) = VIEWS[name]
        _draw(ax, g, a, b, label=name == "front", near="left" if name == "side" else None)
        ax.set_title(TITLES[name], fontsize=10)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        if invert:
            ax.invert_xaxis()
    axes["top"].invert_yaxis()  # front (-x) at the top
    cp = wl["contact"]
    if steered:
        ga = g["axes"]["left"]["adams"][0]
        gk = g["axes"]["left"]["kinematic"][0]
        _dimension(
            axes["front"], cp, ga, 1, 2, f"scrub radius {v['scrub_radius_mm']:.1f} mm", 30.0, "C3"
        )
        _dimension(axes["front"], wl["below"], gk, 1, 2, f"r_k {v['r_k_mm']:.1f} mm", 75.0, "C0")
        _dimension(
            axes["side"], cp, ga, 0, 2, f"caster trail {v['caster_trail_mm']:.1f} mm", 30.0, "C3"
        )
        _dimension(axes["side"], wl["below"], gk, 0, 2, f"n_k {v['n_k_mm']:.1f} mm", 75.0, "C0")
        top = ga + g["axes"]["left"]["adams"][1] * AXIS_ABOVE / g["axes"]["left"]["adams"][1][2]
        axes["front"].text(
            top[1],
            top[2] + 15,
            f"KPI {v['kpi_deg']:.2f}° (C-based {v['kpi_k_deg']:.2f}°)",
            color="C3",
            fontsize=7,
            ha="center",
        )
        axes["side"].text(
            top[0],
            top[2] + 15,
            f"caster {v['caster_deg']:.2f}° (C-based {v['caster_k_deg']:.2f}°)",
            color="C3",
            fontsize=7,
            ha="center",
        )
    ne = g["axes"]["left"].get("neutral")
    if ne is not None:
        axes["top"].annotate(
            f"r_e {v['r_e_mm']:.1f} mm, n_e {v['n_e_mm']:.1f} mm",
            xy=(ne[1], ne[0]),
            xytext=(ne[1] + 60, ne[0] - 120),
            fontsize=7,
            color="C2",
            arrowprops={"arrowstyle": "-", "color": "C2", "lw": 0.6},
        )
    _draw(iso, g, 0, 1, threed=True, label=False)
    pts = np.array(list(g["points"].values()) + [w["center"] for w in g["wheels"].values()])
    lo = np.concatenate([pts, *[np.vstack(w["tyre"]) for w in g["wheels"].values()]]).min(0)
    hi = np.concatenate([pts, *[np.vstack(w["tyre"]) for w in g["wheels"].values()]]).max(0)
    c, r = 0.5 * (lo + hi), 0.5 * float((hi - lo).max())
    iso.set_xlim(c[0] - r, c[0] + r)
    iso.set_ylim(c[1] - r, c[1] + r)
    iso.set_zlim(c[2] - r, c[2] + r)
    iso.set_box_aspect((1, 1, 1))
    iso.view_init(elev=22, azim=-130)
    iso.set_xlabel("x [mm]")
    iso.set_ylabel("y [mm]")
    iso.set_zlabel("z [mm]")
    iso.set_title("isometric", fontsize=10)
    axes["front"].legend(loc="upper center", fontsize=7, ncol=3)
    fig.suptitle(
        (title + ": " if title else "")
        + "bodies (coloured), links (dashed), springs and stops (dotted), points on the body "
        "(squares), bushing axes (x red, y green, z blue), wheel centres (o), contact points "
        "(x)",
        fontsize=9,
    )
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.97))
    return fig


def _moved(before: dict, after: dict) -> list:
    return [
        k
        for k in after["points"]
        if k in before["points"] and np.linalg.norm(after["points"][k] - before["points"][k]) > 0.01
    ]


def _compare_row(axs, before: dict, after: dict, titles: bool = True) -> list:
    """`before` grey and `after` in colour on three axes (front, side, top); the moved
    hardpoints circled in red. Returns the moved points' names."""
    moved = _moved(before, after)
    for ax, name in zip(axs, ("front", "side", "top")):
        a, b, invert, (xl, yl) = VIEWS[name]
        near = "left" if name == "side" else None
        _draw_plain(ax, before, a, b, "0.7", near)
        _draw(ax, after, a, b, label=False, near=near)
        for k in moved:
            p, q = before["points"][k], after["points"][k]
            if near == "left" and q[1] > 1.0:
                continue
            ax.plot([p[a], q[a]], [p[b], q[b]], "-", color="r", lw=1.0)
            ax.plot(q[a], q[b], "o", ms=9, mfc="none", mec="r", mew=1.5)
        if titles:
            ax.set_title(TITLES[name], fontsize=10)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        if invert:
            ax.invert_xaxis()
    axs[2].invert_yaxis()
    return sorted({k.split(".", 1)[-1] for k in moved})


def compare_figure(before, after, title: str = "", labels=("before", "after")):
    """Two designs' layouts at design (:func:`geometry` with ``values=False``, or any two
    geometries) overlaid in front, side and top view: `before` grey, `after` in colour, the
    hardpoints that moved by more than 0.01 mm circled and listed."""
    from ._plots import _plt

    plt = _plt()
    fig, axs = plt.subplots(1, 3, figsize=(16, 5.6))
    names = _compare_row(axs, before, after)
    fig.suptitle(
        (title + ": " if title else "")
        + f"{labels[0]} (grey) and {labels[1]} (coloured); moved hardpoints circled red: "
        + (", ".join(names) if names else "none"),
        fontsize=9,
    )
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.95))
    return fig


def best_samples_figure(design, rows: list, n: int = 3, title: str = ""):
    """The `n` lowest-objective samples of a DOE (its result rows, ``x:NAME [unit]``
    columns) each overlaid on the initial design, one row of front, side and top view per
    sample."""
    import jax.numpy as jnp

    from ._plots import _plt

    plt = _plt()
    ok = sorted((r for r in rows if r["status"] == "ok"), key=lambda r: float(r["objective"]))
    best = ok[:n]
    base = geometry(design.apply(jnp.asarray(design.x0)), values=False)
    fig, axs = plt.subplots(max(len(best), 1), 3, figsize=(16, 5.0 * max(len(best), 1)))
    axs = np.atleast_2d(axs)
    for i, r in enumerate(best):
        x = np.array([float(r[f"x:{v.name} [{v.unit}]"]) for v in design.variables])
        g = geometry(design.apply(jnp.asarray(x)), values=False)
        names = _compare_row(axs[i], base, g)
        axs[i][0].set_title(
            f"sample {r['sample']}: objective {float(r['objective']):.4g}, "
            f"{r['targets_met']} targets met",
            fontsize=9,
        )
        axs[i][1].set_title(f"moved: {', '.join(names) or 'none'}", fontsize=7, wrap=True)
    if not best:
        for ax in axs[0]:
            ax.set_visible(False)
    fig.suptitle(
        (title + ": " if title else "")
        + f"the {len(best)} lowest-objective samples (coloured) on the initial design (grey), "
        "moved hardpoints circled red",
        fontsize=9,
    )
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.97))
    return fig


def _draw_plain(ax, g: dict, a: int, b: int, colour: str, near=None):
    """`g`'s bodies, links and wheels in one colour (the reference design of a comparison)."""
    for _, ref, pts in g["bodies"]:
        for p in pts.values():
            if near == "left" and (p[1] > 1.0 or ref[1] > 1.0):
                continue
            ax.plot([ref[a], p[a]], [ref[b], p[b]], "-", color=colour, lw=3, alpha=0.8)
    for p, q, _ in g["lines"]:
        if near == "left" and (p[1] > 1.0 or q[1] > 1.0):
            continue
        ax.plot([p[a], q[a]], [p[b], q[b]], "--", color=colour, lw=1.5)


def step_values(values: dict, k: int) -> dict:
    """Step `k` of a sweep's values (``res.values``: leaves with a leading step axis)."""
    return {g: {key: np.asarray(v)[k] for key, v in d.items()} for g, d in values.items()}


def step_poses(poses, k: int):
    """Step `k` of a sweep's poses (``res.states.poses``)."""
    from ._model import Poses

    return Poses(jnp.asarray(poses.p)[k], jnp.asarray(poses.R)[k])


def animate(model, res, case, path, title: str = "", fps: int = 4, progress=None) -> int:
    """The views over every step of load case `case` solved as `res` (:func:`jaxsusp.run`),
    one frame per step with the step's input and values, written to `path` (``.gif`` with
    matplotlib's Pillow writer; ``.mp4`` with ffmpeg, if installed). Returns the frame
    count. `progress(k, n)` after each frame."""
    from pathlib import Path

    import matplotlib.animation as animation

    from ._plots import _plt

    plt = _plt()
    path = Path(path)
    writer: animation.AbstractMovieWriter
    if path.suffix.lower() == ".mp4":
        if not animation.writers.is_available("ffmpeg"):
            raise ValueError(f"{path}: writing MP4 needs ffmpeg, which is not installed; use .gif")
        writer = animation.FFMpegWriter(fps=fps)
    elif path.suffix.lower() == ".gif":
        writer = animation.PillowWriter(fps=fps)
    else:
        raise ValueError(f"{path}: an animation is written as .gif or .mp4")
    fig = plt.figure(figsize=(15, 11))
    n = case.n
    tmp = path.with_name(path.name + ".tmp" + path.suffix)
    try:
        with writer.saving(fig, str(tmp), dpi=70):
            for k in range(n):
                fig.clf()
                v = step_values(res.values, k)
                left = v["left"]
                text = (
                    f"{title + ': ' if title else ''}{case.name}, step {k + 1} of {n}: "
                    f"{case.input_label} = {case.values[k]:g}; left toe "
                    f"{float(left['toe_deg']):.3f}°, camber {float(left['camber_deg']):.3f}°"
                )
                view_figure(model, values=v, poses=step_poses(res.states.poses, k), fig=fig)
                fig.suptitle(text, fontsize=10)
                writer.grab_frame()
                if progress is not None:
                    progress(k + 1, n)
        tmp.replace(path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        plt.close(fig)
    return n


axle_geometry = geometry
animate_views = animate

__all__ = [
    "geometry",
    "axle_geometry",
    "view_figure",
    "compare_figure",
    "best_samples_figure",
    "animate",
    "animate_views",
    "step_values",
    "step_poses",
]
