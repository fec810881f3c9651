"""``python -m jaxsusp.view CONFIG``: the axle in front, side, top and isometric view.

At one operating point (``--travel``, ``--rack`` or ``--steering-wheel-angle``; default the
design position), with Adams/Car's steer axis, the C-based kinematic axis and the toe
neutral points drawn and dimensioned (KPI, caster, scrub radius, caster trail, r_k, n_k,
r_e, n_e): written as a PNG (``--out``, default ``views/<config name>.png``, ``-2``, ...
after earlier ones). ``--animate FILE.gif`` (or ``.mp4`` with ffmpeg) draws the views over
the steps of ``--loadcase NAME`` (the config's or the standard suite's), one frame per
step. Exit codes: 0 written; 2 bad input (one-line message); 130 interrupted.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from jaxsusp.cli._common import Bar, error, in_worker, run_command, start, ticking


def _parser():
    p = argparse.ArgumentParser(
        prog="python -m jaxsusp.view",
        description="Front, side, top and isometric views of an axle with both steering "
        "axes and the toe neutral points, at one operating point or animated over a load "
        "case.",
    )
    p.add_argument("config", help="axle config (TOML) or Chrono suspension file (JSON)")
    p.add_argument(
        "--travel",
        type=float,
        nargs="+",
        default=[0.0],
        metavar="MM",
        help="wheel travel (mm, + bump): one value for both wheels or left and right",
    )
    p.add_argument("--rack", type=float, default=0.0, metavar="MM", help="rack travel (mm)")
    p.add_argument(
        "--steering-wheel-angle", type=float, default=None, metavar="DEG", help="in place of --rack"
    )
    p.add_argument("--mode", choices=("elastokinematic", "kinematic"), default=None)
    p.add_argument("--out", type=Path, default=None, help="PNG file (default views/<name>.png)")
    p.add_argument("--loadcase", default=None, help="with --animate: the load case to animate")
    p.add_argument("--animate", type=Path, default=None, metavar="FILE", help=".gif or .mp4")
    p.add_argument("--steps", type=int, default=None, help="with --animate: steps of the case")
    p.add_argument("--fps", type=int, default=4, help="frames per second of --animate")
    return p


def _free(path: Path) -> Path:
    """`path`, or ``stem-2``, ``-3``, ... beside it: the first that does not exist."""
    if not path.exists():
        return path
    for k in range(2, 10_000):
        p = path.with_name(f"{path.stem}-{k}{path.suffix}")
        if not p.exists():
            return p
    raise FileExistsError(path)


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    start()
    import numpy as np

    import jaxsusp
    from jaxsusp._equilibrium import EquilibriumError
    from jaxsusp.cli._paths import check_out_file

    if len(args.travel) not in (1, 2):
        return error("--travel takes one value (both wheels) or two (left, right)")
    travel = tuple(args.travel) * (2 if len(args.travel) == 1 else 1)
    try:
        model = jaxsusp.load(args.config, mode=args.mode)
    except jaxsusp.ConfigError as exc:
        return error(str(exc))
    stem = Path(args.config).stem
    if args.animate is not None:
        out = args.animate
        if out.suffix.lower() not in (".gif", ".mp4"):
            return error(f"--animate {out}: write a .gif (or an .mp4, with ffmpeg)")
        if out.exists():
            return error(f"--animate {out}: exists; not overwritten (choose another name)")
    else:
        out = args.out if args.out is not None else _free(Path("views") / f"{stem}.png")
        if args.out is not None and out.exists():
            return error(f"--out {out}: exists; not overwritten (choose another name)")
        if out.suffix.lower() not in (".png", ".pdf", ".svg"):
            return error(f"--out {out}: write a .png, .pdf or .svg")
    if (msg := check_out_file(out, "--animate" if args.animate else "--out")) is not None:
        return error(msg)
    out.parent.mkdir(parents=True, exist_ok=True)
    from jaxsusp._view import animate, view_figure

    if args.animate is not None:
        from jaxsusp._loadcase_config import check_loadcase_names
        from jaxsusp.templates import load_loadcases

        if args.loadcase is None:
            return error("--animate needs --loadcase NAME (the load case whose steps it draws)")
        try:
            cases = load_loadcases(args.config) if Path(args.config).suffix == ".toml" else None
            if cases is None:
                cases = jaxsusp.default_loadcases(steered=model.steered)
            (case,) = check_loadcase_names(cases, [args.loadcase], args.config)
        except jaxsusp.ConfigError as exc:
            return error(str(exc))
        if args.steps is not None:
            if not 2 <= args.steps <= 200:
                return error("--steps: expected 2 to 200 frames")
            vals = np.linspace(case.values[0], case.values[-1], args.steps).tolist()
            case = case.replace(values=tuple(vals))
        with ticking(f"solving load case {case.name} ({case.n} steps)"):
            try:
                res = in_worker(lambda: jaxsusp.run(model, case))
            except EquilibriumError as exc:
                return error(f"{args.config}: {exc}")
        bar = Bar("frames")
        n = animate(model, res, case, out, stem, fps=args.fps, progress=lambda k, n: bar.draw(k, n))
        bar.close()
        print(f"wrote {out} ({n} frames, one per step of {case.name})")
        return 0
    with ticking("solving the operating point and its compliance matrix"):
        try:
            state = in_worker(
                lambda: jaxsusp.solve(
                    model,
                    wheel_travel=travel,
                    rack_travel=args.rack,
                    steering_wheel_angle=args.steering_wheel_angle,
                )
            )
            values = in_worker(lambda: jaxsusp.characteristics(model, state))
        except (EquilibriumError, jaxsusp.InputError) as exc:
            return error(f"{args.config}: {exc}")
    where = f"travel {travel[0]:g}/{travel[1]:g} mm" + (
        f", steering wheel {args.steering_wheel_angle:g}°"
        if args.steering_wheel_angle is not None
        else (f", rack {args.rack:g} mm" if model.steered else "")
    )
    from jaxsusp._files import save_figure
    from jaxsusp._plots import _plt

    fig = view_figure(model, state, values, title=f"{stem} ({model.meta('mode')}), {where}")
    save_figure(fig, out, dpi=90)
    _plt().close(fig)
    v = values["left"]
    if model.steered:
        print(
            f"left wheel: KPI {float(v['kpi_deg']):.2f}°, caster {float(v['caster_deg']):.2f}°, "
            f"scrub radius {float(v['scrub_radius_mm']):.1f} mm, caster trail "
            f"{float(v['caster_trail_mm']):.1f} mm; r_k {float(v['r_k_mm']):.1f}, n_k "
            f"{float(v['n_k_mm']):.1f}, r_e {float(v['r_e_mm']):.1f}, n_e "
            f"{float(v['n_e_mm']):.1f} mm"
        )
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    run_command(main)
