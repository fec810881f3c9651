"""``python -m jaxsusp.view CONFIG``: the axle in front, side, top and isometric view.

The command lives in :mod:`jaxsusp.cli.view`; this module is what ``python -m jaxsusp.view``
runs (also ``python -m jaxsusp view`` and the ``jaxsusp-view`` script).
"""

from jaxsusp.cli._common import run_command
from jaxsusp.cli.view import main  # noqa: F401

if __name__ == "__main__":
    run_command(main)
