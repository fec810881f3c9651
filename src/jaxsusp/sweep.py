"""``python -m jaxsusp.sweep CONFIG``: a parallel-wheel-travel sweep with its K&C table.

Prints the characteristic values of the left wheel at every step (the right wheel's are
compared and printed too when they differ), and with ``--out DIR`` writes them as CSV.
Exit code 2 with a one-line message for a bad config or an axle that does not assemble.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

COLUMNS = (
    ("wheel_travel_mm", "travel", "mm"),
    ("toe_deg", "toe", "deg"),
    ("camber_deg", "camber", "deg"),
    ("caster_deg", "caster", "deg"),
    ("kpi_deg", "KPI", "deg"),
    ("r_k_mm", "r_k", "mm"),
    ("n_k_mm", "n_k", "mm"),
    ("p_k_mm", "p_k", "mm"),
    ("i_steer_mm_per_deg", "i_steer", "mm/deg"),
    ("r_e_mm", "r_e", "mm"),
    ("n_e_mm", "n_e", "mm"),
    ("p_e_mm", "p_e", "mm"),
    ("c66_deg_per_kNm", "c66", "deg/kNm"),
    ("vertical_force_N", "Fz", "N"),
)


def _parser():
    p = argparse.ArgumentParser(
        prog="python -m jaxsusp.sweep",
        description="Parallel wheel travel sweep: characteristic values of both steering axes.",
    )
    p.add_argument("config", help="axle config (TOML)")
    p.add_argument(
        "--travel",
        nargs=2,
        type=float,
        default=(-50.0, 50.0),
        metavar=("MIN", "MAX"),
        help="wheel travel range in mm (default -50 50)",
    )
    p.add_argument("--steps", type=int, default=21, help="number of operating points (default 21)")
    p.add_argument("--rack-travel", type=float, default=0.0, help="rack travel held in mm")
    p.add_argument(
        "--mode",
        choices=("elastokinematic", "kinematic"),
        default=None,
        help="override the config's mode",
    )
    p.add_argument("--out", type=Path, default=None, help="write sweep.csv into this folder")
    return p


def format_table(values: dict, side: str) -> str:
    head = "  ".join(f"{label:>9}" for _, label, _ in COLUMNS)
    units = "  ".join(f"{'[' + unit + ']':>9}" for _, _, unit in COLUMNS)
    rows = []
    v = {k: np.asarray(values[side][k]) for k, _, _ in COLUMNS}
    for i in range(len(v["wheel_travel_mm"])):
        rows.append("  ".join(f"{v[k][i]:9.3f}" for k, _, _ in COLUMNS))
    return "\n".join([head, units, *rows])


def write_csv(path: Path, values: dict):
    keys = [k for k in values["left"]]
    n = len(np.asarray(values["left"][keys[0]]))
    header = ["step"] + [f"{s}_{k}" for s in ("left", "right") for k in keys] + list(values["rack"])
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for i in range(n):
            row = [i + 1]
            row += [float(np.asarray(values[s][k])[i]) for s in ("left", "right") for k in keys]
            row += [float(np.asarray(values["rack"][k])[i]) for k in values["rack"]]
            w.writerow(row)


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    import jaxsusp
    from jaxsusp._equilibrium import EquilibriumError

    if args.steps < 2:
        print("error: --steps must be at least 2", file=sys.stderr)
        return 2
    try:
        model = jaxsusp.load(args.config, mode=args.mode)
    except jaxsusp.ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    travel = np.linspace(args.travel[0], args.travel[1], args.steps)
    print(
        f"{args.config}: {model.meta('template')} ({model.meta('mode')}), "
        f"parallel wheel travel {travel[0]:g} .. {travel[-1]:g} mm in {args.steps} steps",
        flush=True,
    )
    try:
        res = jaxsusp.sweep(model, travel, args.rack_travel, name=f"{args.config}: parallel travel")
    except EquilibriumError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    values = {s: {k: np.asarray(v) for k, v in d.items()} for s, d in res.values.items()}
    print("\nleft wheel")
    print(format_table(values, "left"))
    diff = max(
        float(np.max(np.abs(values["left"][k] - values["right"][k])))
        for k in values["left"]
        if not k.startswith("wheel_center_y")
    )
    if diff > 1e-6:
        print("\nright wheel (mirrored to left-wheel conventions)")
        print(format_table(values, "right"))
    else:
        print(f"\nright wheel: equal to the left (max difference {diff:.1e})")
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        path = args.out / "sweep.csv"
        write_csv(path, values)
        print(f"\nwrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
