"""``python -m jaxsusp.paper --out DIR``: the paper's Section IV with the five-link example.

The command lives in :mod:`jaxsusp.cli.paper`; this module is what ``python -m jaxsusp.paper``
runs (also ``python -m jaxsusp paper`` and the ``jaxsusp-paper`` script).
"""

from jaxsusp.cli._common import run_command
from jaxsusp.cli.paper import (  # noqa: F401  (the Python API of the paper check)
    DEFAULT_CONFIG,
    figures,
    findings,
    findings_markdown,
    main,
    run,
    write_csv,
)

if __name__ == "__main__":
    run_command(main)
