"""``python -m jaxsusp <command> ...``: see :mod:`jaxsusp.cli`."""

import sys

from jaxsusp.cli import main

if __name__ == "__main__":
    sys.exit(main())
