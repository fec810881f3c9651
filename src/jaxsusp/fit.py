"""``python -m jaxsusp.fit CONFIG DATA``: fit rates and hardpoints to measured K&C rig data.

The command lives in :mod:`jaxsusp.cli.fit`; this module is what ``python -m jaxsusp.fit``
runs (also ``python -m jaxsusp fit`` and the ``jaxsusp-fit`` script).
"""

from jaxsusp.cli._common import run_command
from jaxsusp.cli.fit import main  # noqa: F401

if __name__ == "__main__":
    run_command(main)
