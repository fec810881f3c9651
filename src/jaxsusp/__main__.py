"""``python -m jaxsusp <command> ...``: see :mod:`jaxsusp.cli`."""

from jaxsusp.cli import main
from jaxsusp.cli._common import run_command

if __name__ == "__main__":
    run_command(main)
