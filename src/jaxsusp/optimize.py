"""``python -m jaxsusp.optimize CONFIG``: move hardpoints and rates until targets are met.

The command lives in :mod:`jaxsusp.cli.optimize`; this module is what ``python -m jaxsusp.optimize``
runs (also ``python -m jaxsusp optimize`` and the ``jaxsusp-optimize`` script).
"""

from jaxsusp.cli._common import run_command
from jaxsusp.cli.optimize import main, summary_rows, table_text, variable_rows  # noqa: F401

if __name__ == "__main__":
    run_command(main)
