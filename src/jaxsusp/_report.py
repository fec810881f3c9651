"""The sweep's interactive report: one self-contained HTML file (plotly, its JavaScript
embedded: no server, no network, opens by double-click).

For every load case of the run: a rotatable 3D view of the axle (:func:`jaxsusp._view.geometry`
at each step: bodies, links, springs, wheels and tyres, Adams/Car's steer axis, the C-based
kinematic axis and the toe neutral points) with a slider over the steps, and every K&C curve
of the case's panel set with left and right overlaid, hover values with units. At the top, a
table of the characteristic values at design (the first case's step nearest its base).

The page records its own JavaScript errors (``window.onerror``, rejected promises) in the
body's ``data-js-errors`` and sets ``data-ready="1"`` once every figure has rendered,
so that a headless browser can check it (``tests/test_report.py``).
"""

from __future__ import annotations

import html

import numpy as np

MAX_FRAMES = 21  # steps of a case drawn in its 3D view (evenly picked when it has more)


def available() -> bool:
    try:
        import plotly  # noqa: F401
    except ImportError:
        return False
    return True


MISSING = (
    "report.html not written: it needs plotly, a dependency of jaxsusp that is not "
    "installed here (pip install plotly); the PNG figures and CSV files are complete "
    "without it"
)


def _segments(g: dict) -> dict:
    """The geometry as a few polylines (NaN-separated): (n, 3) arrays per kind."""
    out: dict = {k: [] for k in ("bodies", "links", "springs", "tyres", "adams", "kinematic")}
    for _, ref, pts in g["bodies"]:
        for p in pts.values():
            out["bodies"] += [ref, p, [np.nan] * 3]
    for p, q, kind in g["lines"]:
        out["springs" if kind in ("CoilSpring", "Stop") else "links"] += [p, q, [np.nan] * 3]
    for side, w in g["wheels"].items():
        for ring in w["tyre"]:
            out["tyres"] += list(ring[::3]) + [ring[0], [np.nan] * 3]
        for key in ("adams", "kinematic"):
            if key in g["axes"][side]:
                p0, e = g["axes"][side][key]
                out[key] += [p0, p0 + e * 420.0 / e[2], [np.nan] * 3]
    arr = {k: np.asarray(v, float).reshape(-1, 3) for k, v in out.items()}
    arr["points"] = np.asarray(list(g["points"].values()), float)
    arr["neutral"] = np.asarray(
        [a["neutral"] for a in g["axes"].values() if "neutral" in a], float
    ).reshape(-1, 3)
    arr["contact"] = np.asarray([w["contact"] for w in g["wheels"].values()], float)
    return arr


STYLE = {
    # kind: (name, mode, colour, width or marker size, dash)
    "bodies": ("bodies", "lines", "#1f77b4", 5, None),
    "links": ("links", "lines", "#555555", 3, "dash"),
    "springs": ("springs and stops", "lines", "#9467bd", 3, "dot"),
    "tyres": ("tyres", "lines", "#aaaaaa", 2, None),
    "adams": ("Adams/Car steer axis", "lines", "#d62728", 5, None),
    "kinematic": ("kinematic axis (C-based)", "lines", "#1f77b4", 4, "dash"),
    "points": ("hardpoints", "markers", "#000000", 3, None),
    "neutral": ("toe neutral points", "markers", "#2ca02c", 6, None),
    "contact": ("contact points", "markers", "#ff7f0e", 4, None),
}


def _traces(arr: dict) -> list:
    import plotly.graph_objects as go

    out = []
    for kind, (name, mode, colour, size, dash) in STYLE.items():
        a = arr[kind]
        kw: dict = {"x": a[:, 0], "y": a[:, 1], "z": a[:, 2], "mode": mode, "name": name}
        if mode == "lines":
            kw["line"] = {"color": colour, "width": size, **({"dash": dash} if dash else {})}
            kw["hoverinfo"] = "skip"
        else:
            kw["marker"] = {"color": colour, "size": size}
            kw["hovertemplate"] = "x %{x:.1f} mm<br>y %{y:.1f} mm<br>z %{z:.1f} mm"
        out.append(go.Scatter3d(**kw))
    return out


def axle_3d(model, case, values, poses) -> object:
    """A plotly figure: the axle at each step of `case` (a slider; every step up to
    :data:`MAX_FRAMES`, evenly picked beyond), from the sweep's `values` and `poses`."""
    import plotly.graph_objects as go

    from ._view import geometry, step_poses, step_values

    n = case.n
    steps = [int(k) for k in np.unique(np.linspace(0, n - 1, min(n, MAX_FRAMES)).round())]
    frames: list = []
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for k in steps:
        g = geometry(model, values=step_values(values, k), poses=step_poses(poses, k))
        arr = _segments(g)
        allp = np.vstack([a for a in arr.values() if a.size])
        allp = allp[np.all(np.isfinite(allp), axis=1)]
        lo, hi = np.minimum(lo, allp.min(0)), np.maximum(hi, allp.max(0))
        frames.append(go.Frame(data=_traces(arr), name=str(k)))
    base = steps[int(np.argmin(np.abs(np.asarray(case.values)[steps])))]
    fig = go.Figure(data=frames[steps.index(base)].data, frames=frames)
    c, r = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
    ranges = {a: [float(c[i] - r), float(c[i] + r)] for i, a in enumerate("xyz")}
    slider = {
        "active": steps.index(base),
        "currentvalue": {"prefix": f"{case.input_label} = "},
        "steps": [
            {
                "label": f"{case.values[k]:g}",
                "method": "animate",
                "args": [[str(k)], {"mode": "immediate", "frame": {"duration": 0}}],
            }
            for k in steps
        ],
    }
    fig.update_layout(
        scene={
            "xaxis": {"title": "x rearward [mm]", "range": ranges["x"]},
            "yaxis": {"title": "y right [mm]", "range": ranges["y"]},
            "zaxis": {"title": "z up [mm]", "range": ranges["z"]},
            "aspectmode": "cube",
            "camera": {"eye": {"x": -1.4, "y": -1.4, "z": 0.8}},
        },
        sliders=[slider],
        height=620,
        margin={"l": 0, "r": 0, "t": 30, "b": 0},
        title=f"{case.name}: the axle at each step",
        legend={"itemsizing": "constant"},
    )
    return fig


def curves(case, values) -> object:
    """A plotly figure: every K&C value of the case's panel set against its input, left and
    right overlaid, hover values with units."""
    from plotly.subplots import make_subplots

    from ._outputs import BY_KEY
    from ._plots import PANELS, panel_kind

    panels = [
        (g, k, lab)
        for g, k, lab in PANELS[panel_kind(case)]
        if (k in values.get("left", {}) if g == "side" else k in values.get(g, {}))
    ]
    cols = 4
    rows = max(1, -(-len(panels) // cols))
    fig = make_subplots(
        rows=rows,
        cols=cols,
        subplot_titles=[lab.replace("\n", " ") for _, _, lab in panels],
        vertical_spacing=0.6 / rows,
    )
    x = np.asarray(case.values, float)
    import plotly.graph_objects as go

    for i, (group, key, _) in enumerate(panels):
        r, c = i // cols + 1, i % cols + 1
        unit = BY_KEY[key].unit
        sides = (
            (("left", "#1f77b4"), ("right", "#d62728"))
            if group == "side"
            else ((group, "#2ca02c"),)
        )
        for side, colour in sides:
            y = np.asarray(values[side][key], float)
            fig.add_trace(
                go.Scatter(
                    x=x,
                    y=y,
                    mode="lines+markers",
                    marker={"size": 3},
                    line={"color": colour},
                    name=side,
                    legendgroup=side,
                    showlegend=i == 0,
                    hovertemplate=f"{side}: %{{y:.5g}} {unit}<br>input %{{x:g}}<extra></extra>",
                ),
                row=r,
                col=c,
            )
    fig.update_xaxes(title_text=case.input_label, title_font={"size": 9})
    fig.update_layout(
        height=230 * rows + 80,
        title=f"{case.name}: K&C values (left and right overlaid)",
        margin={"t": 70},
        font={"size": 10},
    )
    return fig


def summary_table(case, values) -> str:
    """HTML table of the characteristic values (both wheels) at the case's step nearest its
    base."""
    from ._outputs import OUTPUTS

    k = int(np.argmin(np.abs(np.asarray(case.values))))
    rows = []
    for o in OUTPUTS:
        if o.group != "side" or o.key not in values.get("left", {}):
            continue
        lv, rv = (float(np.asarray(values[s][o.key])[k]) for s in ("left", "right"))
        rows.append(f"<tr><td>{html.escape(o.label)}</td><td>{lv:.5g}</td><td>{rv:.5g}</td></tr>")
    head = (
        f"<p>At {html.escape(case.name)}, {html.escape(case.input_label)} = {case.values[k]:g}.</p>"
    )
    return (
        head
        + "<table><tr><th>value</th><th>left</th><th>right</th></tr>"
        + "".join(rows)
        + "</table>"
    )


PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<script>
window.jsErrors = [];
function noteError(text) {{
  window.jsErrors.push(text);
  if (document.body) {{ document.body.dataset.jsErrors = window.jsErrors.join("; "); }}
}}
window.onerror = function (msg, src, line) {{ noteError(msg + " (line " + line + ")"); }};
window.addEventListener("unhandledrejection", function (e) {{
  noteError("unhandled rejection: " + e.reason);
}});
</script>
<script>{plotly}</script>
<style>
body {{ font-family: sans-serif; margin: 1.5em; }}
table {{ border-collapse: collapse; font-size: 12px; }}
td, th {{ border: 1px solid #ccc; padding: 2px 8px; }}
td:nth-child(n+2) {{ text-align: right; }}
details {{ margin: 1em 0; }}
</style></head>
<body data-js-errors="" data-ready="0">
<h1>{title}</h1>
<p>{subtitle}</p>
{cases}
<details><summary><b>Characteristic values at design</b></summary>{summary}</details>
<script>
var figs = document.querySelectorAll(".plotly-graph-div");
Promise.all(Array.from(figs).map(function (d) {{
  return new Promise(function (ok) {{
    if (d._fullLayout) {{ ok(); }} else {{ d.on("plotly_afterplot", ok); }}
  }});
}})).then(function () {{
  document.body.dataset.jsErrors = window.jsErrors.join("; ");
  document.body.dataset.ready = "1";
}});
</script>
</body></html>
"""


def write_report(path, model, title: str, runs: list, subtitle: str = "") -> None:
    """Write the report of `runs`, ``[(case, values, poses), ...]`` (a sweep's per-case
    values and poses), to `path` (atomically)."""
    import plotly.io as pio
    from plotly.offline import get_plotlyjs

    from ._files import write_text

    parts = []
    for n, (case, values, poses) in enumerate(runs):
        figs = [axle_3d(model, case, values, poses), curves(case, values)]
        divs = "".join(
            pio.to_html(
                f, full_html=False, include_plotlyjs=False, div_id=f"case{n}_{i}", auto_play=False
            )
            for i, f in enumerate(figs)
        )
        parts.append(
            f"<section><h2>{html.escape(case.name)} ({html.escape(case.type)}, {case.n} "
            f"steps)</h2>{divs}</section>"
        )
    case0, values0, _ = runs[0]
    text = PAGE.format(
        title=html.escape(title),
        subtitle=html.escape(subtitle),
        plotly=get_plotlyjs(),
        summary=summary_table(case0, values0),
        cases="\n".join(parts),
    )
    write_text(path, text)


__all__ = ["write_report", "available", "axle_3d", "curves"]
