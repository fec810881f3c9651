"""``python -m jaxsusp.convert chrono FILE -o CONFIG.toml``: other tools' data -> jaxsusp TOML.

``chrono``: a Project Chrono::Vehicle suspension JSON file (``DoubleWishbone``,
``MacPhersonStrut``, ``MultiLink`` or ``SemiTrailingArm``), optionally with ``--steering`` a
``RackPinion`` steering file (or ``--unsteered``: a rear suspension, tie rods as toe links),
and ``--loaded-radius`` (mm; Chrono's suspension files have no tyre). The config is checked
by building the model before it is written; what the conversion drops and assumes is printed
as one line and written at the top of the config as comments.

Never overwrites an existing file unless ``--force``, and never the input. Exit code 2 with a
one-line message for a file that cannot be read or converted.
"""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path

from jaxsusp._chrono import DEFAULT_LOADED_RADIUS_MM
from jaxsusp.cli._common import error, run_command, start


def _parser():
    p = argparse.ArgumentParser(
        prog="python -m jaxsusp.convert",
        description="Convert suspension data of other tools into a jaxsusp TOML config.",
    )
    sub = p.add_subparsers(dest="source", required=True)
    c = sub.add_parser("chrono", help="Project Chrono::Vehicle suspension JSON")
    c.add_argument("file", help="Chrono suspension subsystem file (.json)")
    c.add_argument("--steering", help="Chrono RackPinion steering file (.json)")
    c.add_argument(
        "--unsteered",
        action="store_true",
        help="a rear suspension: its tie rods are toe links to the body (no rack)",
    )
    c.add_argument(
        "--loaded-radius",
        type=float,
        help=f"wheel centre to ground at design, mm (default {DEFAULT_LOADED_RADIUS_MM:g})",
    )
    c.add_argument("-o", "--output", required=True, help="the TOML config to write")
    c.add_argument("--force", action="store_true", help="overwrite an existing output file")
    return p


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    start()
    from jaxsusp._chrono import chrono_config
    from jaxsusp._config import ConfigError, Section
    from jaxsusp._files import write_text
    from jaxsusp._toml import dumps
    from jaxsusp.cli._paths import check_out_file
    from jaxsusp.templates import load_config

    out = Path(args.output)
    inputs = [Path(args.file)] + ([Path(args.steering)] if args.steering else [])
    if any(out.resolve() == f.resolve() for f in inputs):
        return error(f"{out}: is an input file; choose another output")
    if (msg := check_out_file(out, "--output")) is not None:
        return error(msg)
    try:
        if out.exists() and not args.force:
            raise ConfigError(f"{out}: exists; pass --force to overwrite it")
        data, note = chrono_config(
            args.file,
            steering=args.steering,
            loaded_radius=args.loaded_radius,
            unsteered=args.unsteered,
        )
        load_config(Section(data, "", str(args.file)))
    except ConfigError as exc:
        return error(str(exc))
    header = "\n".join(
        [
            f"jaxsusp config converted from {Path(args.file).name}"
            + (f" and {Path(args.steering).name}" if args.steering else ""),
            "Source data: Project Chrono::Vehicle (projectchrono.org), BSD-3-Clause licence.",
            "Frame: ISO as in Chrono (converted on load); points in mm, z = 0 on the ground.",
            "",
            *textwrap.wrap(note, 96),
        ]
    )
    write_text(out, dumps(data, header=header))
    print(note, file=sys.stderr)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    run_command(main)
