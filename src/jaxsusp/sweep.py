"""``python -m jaxsusp.sweep CONFIG``: run the config's load cases, write CSV, C and plots.

The command lives in :mod:`jaxsusp.cli.sweep`; this module is what ``python -m jaxsusp.sweep``
runs (also ``python -m jaxsusp sweep`` and the ``jaxsusp-sweep`` script).

Importing this module does not replace the function :func:`jaxsusp.sweep` in the
package namespace (see ``jaxsusp._Package``).
"""

from jaxsusp.cli._common import run_command
from jaxsusp.cli.sweep import main

if __name__ == "__main__":
    run_command(main)
