"""The command-line tools: ``python -m jaxsusp <command> ...`` (or ``jaxsusp <command>``).

========  ==========================================================================
sweep     run an axle's load cases: CSV, compliance matrices, plots (:mod:`.sweep`)
optimize  move hardpoints and rates until targets are met (:mod:`.optimize`)
doe       a design of experiments over the design variables (:mod:`.doe`)
fit       rates and hardpoints fitted to measured K&C rig data (:mod:`.fit`)
view      the axle in 3D with both steering axes, or animated over a load case (:mod:`.view`)
convert   other tools' data (Project Chrono) -> a jaxsusp config (:mod:`.convert`)
paper     the paper's section IV with the five-link example (:mod:`.paper`)
========  ==========================================================================

``python -m jaxsusp.<command>`` runs the same code. Each command's module has ``main(argv)``
returning its exit code (:mod:`._common`: 0 done, 1 a target not met, 2 bad input with a
one-line message, 130 interrupted); the tests call it in-process.
"""

from __future__ import annotations

import importlib
import sys

COMMANDS = {
    "sweep": "run an axle's load cases: CSV, compliance matrices, plots",
    "optimize": "move hardpoints and rates until targets are met",
    "doe": "a design of experiments over the [optimize] design variables",
    "fit": "fit rates and hardpoints to measured K&C rig data",
    "view": "the axle in front, side, top and 3D view with both steering axes; animations",
    "convert": "other tools' data (Project Chrono) -> a jaxsusp config",
    "paper": "the paper's section IV with the five-link example",
}


def _usage() -> str:
    lines = ["usage: python -m jaxsusp <command> [options]   (<command> --help for its own)", ""]
    lines += [f"  {name:<9} {text}" for name, text in COMMANDS.items()]
    return "\n".join(lines)


def main(argv=None) -> int:
    """``python -m jaxsusp <command> ...``: dispatch to the command's ``main``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0 if argv else 2
    name, rest = argv[0], argv[1:]
    if name not in COMMANDS:
        print(f"error: unknown command {name!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    return command(name)(rest)


def command(name: str):
    """The ``main`` of a command."""
    return importlib.import_module(f"jaxsusp.cli.{name}").main


def _script(name):
    def run() -> None:
        from jaxsusp.cli._common import run_command

        run_command(lambda: command(name)(sys.argv[1:]))

    run.__name__ = f"{name}_script"
    return run


# Console scripts (pyproject.toml): jaxsusp-sweep, jaxsusp-optimize, ...
sweep_script = _script("sweep")
optimize_script = _script("optimize")
doe_script = _script("doe")
fit_script = _script("fit")
view_script = _script("view")
convert_script = _script("convert")
paper_script = _script("paper")
