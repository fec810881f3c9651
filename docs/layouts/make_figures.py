"""The layout figures of the README's template section: python docs/layouts/make_figures.py"""

import warnings
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jaxsusp  # noqa: E402
from jaxsusp._files import save_figure  # noqa: E402
from jaxsusp._plots import layout_figure  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SOURCES = {
    "double_wishbone": ROOT / "configs" / "double_wishbone.toml",
    "macpherson": ROOT / "configs" / "macpherson.toml",
    "multilink_5": ROOT / "configs" / "multilink_front.toml",
    "multilink_rear": ROOT / "configs" / "rear_multilink.toml",
    "twist_beam": ROOT / "configs" / "twist_beam.toml",
    "semi_trailing_arm": ROOT / "data" / "chrono" / "generic_suspension_SemiTrailingArm.json",
}

for name, path in SOURCES.items():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = jaxsusp.load(path)
    fig = layout_figure(model, path.name)
    save_figure(fig, Path(__file__).parent / f"{name}.png", dpi=80)
    print("wrote", name)
