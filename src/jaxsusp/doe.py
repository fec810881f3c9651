"""``python -m jaxsusp.doe CONFIG``: a design of experiments over the ``[optimize]`` variables.

The command lives in :mod:`jaxsusp.cli.doe`; this module is what ``python -m jaxsusp.doe``
runs (also ``python -m jaxsusp doe`` and the ``jaxsusp-doe`` script).
"""

from jaxsusp._doe import (  # noqa: F401  (the Python API of the DOE)
    DoeSettings,
    Evaluator,
    Study,
    columns,
    rows,
    study_meta,
    target_labels,
    unit_samples,
    unsharded,
)
from jaxsusp.cli._common import run_command
from jaxsusp.cli.doe import main, run_study, write_summary  # noqa: F401

if __name__ == "__main__":
    run_command(main)
