"""Make the synthetic K&C data set in data/knc/multilink_front/ (run from the repository root).

The "measured car" is configs/multilink_front.toml with the changes in CHANGES (rates by
24-50 %, hardpoints by 1.5-3 mm), written as true_config.toml; its tests (knc.toml, each at its
`simulate` steps) are run with jaxsusp and written as the rig's CSV files with Gaussian noise
of each channel's sigma (seed 0). `python -m jaxsusp.fit configs/multilink_front.toml
data/knc/multilink_front` should recover CHANGES within the reported intervals.

    python data/knc/make_multilink_front.py           # refuses to overwrite
    python data/knc/make_multilink_front.py --force   # write again
"""

from __future__ import annotations

import copy
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent / "multilink_front"
BASE = Path(__file__).resolve().parents[2] / "configs" / "multilink_front.toml"

# (config table path, index or None, new value): the measured car against the design.
CHANGES = [
    ("spring.rate", None, 65.0 * 1.24),  # +24 %
    ("bushings.lower.stiffness", 0, 4500.0 * 0.65),  # radial, -35 %
    ("bushings.upper_front.stiffness", 2, 4900.0 * 1.50),  # axial, +50 %
    ("bushings.upper_rear.stiffness", 2, 1000.0 * 1.30),  # axial, +30 %
    ("steering.torsion_bar_rate", None, 2000.0 * 0.60),  # -40 %
    ("bushings.strut.curve_z", "scale", 1.45),  # hydro bushing's force curve, +45 %
    ("hardpoints.tierod_inner", 2, 282.1 + 2.0),  # mm
    ("hardpoints.lower_inner", 2, 165.3 - 1.5),
    ("hardpoints.upper_rear_outer", 0, 76.7 + 3.0),
]


def true_config_data(data: dict) -> dict:
    data = copy.deepcopy(data)
    for path, index, value in CHANGES:
        *parents, key = path.split(".")
        table = data
        for p in parents:
            table = table[p]
        if index is None:
            table[key] = value
        elif index == "scale":
            table[key] = [[x, y * value] for x, y in table[key]]
        else:
            table[key][index] = value
    for k in ("optimize", "doe", "fit"):
        data.pop(k, None)
    return data


def main(argv) -> int:
    import jaxsusp
    from jaxsusp._config import read_toml
    from jaxsusp._fit import simulate
    from jaxsusp._kcdata import read_mapping
    from jaxsusp._toml import dumps
    from jaxsusp.cli.fit import write_test_csvs

    force = "--force" in argv
    true = HERE / "true_config.toml"
    if true.exists() and not force:
        print(f"{true} exists; pass --force to write the data set again", file=sys.stderr)
        return 2
    data = true_config_data(read_toml(BASE).data)
    header = (
        "The measured car of data/knc/multilink_front: configs/multilink_front.toml with the\n"
        "changes of data/knc/make_multilink_front.py (CHANGES). Written by that script."
    )
    true.write_text(dumps(data, header=header), encoding="utf-8")
    kc = read_mapping(HERE, read_files=False)
    tables = simulate(jaxsusp.load(true), kc, seed=0)
    write_test_csvs(kc, tables, HERE, note=f"synthetic: {true.name}, rig noise seed 0", force=True)
    print(f"wrote {true} and {len(kc.tests)} test files in {HERE}/")
    return 0


if __name__ == "__main__":
    import jax

    jax.config.update("jax_enable_x64", True)  # jaxsusp computes in float64
    sys.exit(main(sys.argv[1:]))
