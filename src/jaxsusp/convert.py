"""``python -m jaxsusp.convert chrono FILE -o CONFIG.toml``: other tools' data -> jaxsusp TOML.

The command lives in :mod:`jaxsusp.cli.convert`; this module is what ``python -m jaxsusp.convert``
runs (also ``python -m jaxsusp convert`` and the ``jaxsusp-convert`` script).
"""

from jaxsusp.cli._common import run_command
from jaxsusp.cli.convert import main

if __name__ == "__main__":
    run_command(main)
