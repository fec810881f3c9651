"""Write ``tests/data/core_reference.npz``: values and C of every shipped and Chrono config.

The stored file holds the results of the first solver core (the coordinates of every body
plus joint multipliers, solved by Newton on the whole residual); ``tests/test_core_reference.py``
compares the present core with it. It was written at commit cf7b194 (the first core); the
shipped MacPherson has had an explicit bushing frame since (``x_point`` of ``lca_rear``), so
rerunning this script now writes the present core's results, not the first core's. Run from
the repository root::

    python tests/make_core_reference.py

Per config: a +-50 mm parallel-travel sweep (11 steps); for the shipped configs also a
one-sided braking sweep 0-5 kN at constant wheel load and a +-30 mm rack-travel sweep.
"""

import dataclasses
import sys
import warnings
from pathlib import Path

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

import jaxsusp  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "tests" / "data" / "core_reference.npz"

SHIPPED = ["double_wishbone.toml", "macpherson.toml", "multilink_front.toml"]
CHRONO = [
    "generic_suspension_DoubleWishbone.json",
    "sedan_suspension_Sedan_DoubleWishbone.json",
    "generic_suspension_DoubleWishboneCurve.json",
    "hmmwv_suspension_HMMWV_DoubleWishboneFront.json",
    "hmmwv_suspension_HMMWV_DoubleWishboneRear.json",
    "hmmwv_suspension_HMMWV_DoubleWishboneFront_bushings.json",
    "hmmwv_suspension_HMMWV_DoubleWishboneRear_bushings.json",
    "generic_suspension_MacPhersonStrut.json",
    "generic_suspension_MultiLink.json",
    "sedan_suspension_Sedan_MultiLink.json",
]
CASES = {
    "travel": jaxsusp.loadcase("travel", "parallel_travel", -50.0, 50.0, 11),
    "braking": jaxsusp.loadcase("braking", "braking", 0.0, 5000.0, 11),
    "steering": jaxsusp.loadcase("steering", "steering", -30.0, 30.0, 11, steering="rack"),
}


def models():
    for name in SHIPPED:
        yield name, jaxsusp.load(ROOT / "configs" / name), ("travel", "braking", "steering")
    for name in CHRONO:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            m = jaxsusp.load(ROOT / "data" / "chrono" / name)
        yield name, m, ("travel",)


def strip(model):
    info = getattr(model, "info", None)
    if info is None:
        return model
    return dataclasses.replace(model, info=tuple(kv for kv in info if kv[0] != "file"))


def record(out: dict, key: str, res):
    """A sweep's C and every value into `out` under ``key/C``, ``key/group/name``."""
    out[f"{key}/C"] = np.asarray(res.C)
    for group, vals in res.values.items():
        for k, v in vals.items():
            out[f"{key}/{group}/{k}"] = np.asarray(v)
    print(key, "ok", flush=True)


def main():
    out = {}
    for name, model, cases in models():
        model = strip(model)
        for c in cases:
            record(out, f"{name}/{c}", jaxsusp.run(model, CASES[c]))
    np.savez_compressed(OUT, **out)
    print("wrote", OUT, len(out), "arrays")


if __name__ == "__main__":
    sys.exit(main())
