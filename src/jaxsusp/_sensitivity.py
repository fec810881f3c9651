"""Sensitivities of characteristic values to every hardpoint coordinate and rate.

:func:`design_variables` makes a :class:`~jaxsusp._design.Design` of every hardpoint coordinate
of a config (left and right tied by symmetry, as the optimiser ties them) and every rate: the
bushings' translational and torsional rates (a scale factor on the force curve where a curve
replaces the rate), spring, stops, anti-roll bar and steering. :func:`sensitivity` runs a load
case and differentiates chosen values at every step with respect to all of them at once: one
forward-mode pass (``jax.jacfwd``) through the sweep, the implicit adjoint of every equilibrium
and the ``jacfwd`` that forms C. :func:`sensitivity_fd` is the independent check: central
differences of the same sweep.

Units are the config's: a hardpoint column is per mm, a rate column per N/mm (or N*mm/deg), a
curve column per unit scale factor. :meth:`Sensitivity.per_change` rescales to one change per
kind (value change per 1 mm of hardpoint motion, per +10 % of a rate), the form for heatmaps.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from ._config import ConfigError, Section
from ._continuation import continuation, run
from ._design import CENTRE_LINE, Design, parse_variables
from ._loadcases import LoadCase
from ._outputs import AXLE_KEYS, RACK_KEYS, SIDE_KEYS, STEERED_ONLY
from ._parameters import AXES, CURVES, RATES, beam_entries, bushing_entries
from ._xla import jit

DEFAULT_VALUES = (
    "r_k_mm",
    "n_k_mm",
    "p_k_mm",
    "r_e_mm",
    "n_e_mm",
    "p_e_mm",
    "bump_steer_deg_per_mm",
    "lateral_force_steer_deg_per_kN",
    "braking_force_steer_deg_per_kN",
)

RACK_AXLE_KEYS = RACK_KEYS + AXLE_KEYS


def _entries(cfg: Section, hardpoints: bool, rates: bool) -> list:
    """``[[optimize.variable]]``-style tables for every coordinate and rate of `cfg`."""
    out = []
    if hardpoints:
        for name in cfg.data.get("hardpoints", {}):
            axes = ["x", "z"] if name in CENTRE_LINE else list(AXES)
            out.append({"hardpoint": name, "axis": axes, "range": [-1.0, 1.0]})
    if not rates:
        return out
    rigid_all = cfg.data.get("mode") == "kinematic"
    for name, b in cfg.data.get("bushings", {}).items():
        if rigid_all or not isinstance(b, dict) or b.get("rigid", False):
            continue
        for kind, path in bushing_entries(name, b):
            out.append({kind: path, "range": [0.5, 2.0]})
    for path in beam_entries(cfg.data):
        out.append({"rate": path, "range": [0.5, 2.0]})
    for rate in RATES:
        value = rate.value(cfg.data)
        if value is not None and value > 0.0:
            out.append({"rate": rate.path, "range": [0.5, 2.0]})
    for curve in CURVES:
        if curve.in_sensitivities and curve.present(cfg.data):
            out.append({"curve": curve.path, "range": [0.5, 2.0]})
    return out


def design_variables(config, *, hardpoints: bool = True, rates: bool = True) -> Design:
    """Every hardpoint coordinate and every rate of a config, as one :class:`Design`.

    `config`: a path to a TOML config. Hardpoints are tied left/right by symmetry (a variable
    moves both corners, the right one mirrored in y), rates act on both sides. The bounds
    (±1 mm, ×0.5–2) only matter to the optimiser, not to a sensitivity.
    """
    from ._config import read_toml
    from .templates import load_config

    cfg = read_toml(Path(config))
    model = load_config(cfg)
    data = {"variable": _entries(cfg, hardpoints, rates)}
    if not data["variable"]:
        raise ConfigError(f"{cfg.file}: no hardpoints or rates to differentiate with respect to")
    variables = parse_variables(Section(data, "[sensitivity]", cfg.file), cfg, model)
    return Design(cfg, model, variables)


@dataclasses.dataclass(frozen=True)
class Sensitivity:
    """Values along a load case and their derivatives with respect to the design variables.

    - `x`: the swept input per step (the load case's unit);
    - `values`: ``{key: (steps,)}``;
    - `jacobian`: ``{key: (steps, n_variables)}``, d value / d variable in config units;
    - `names`, `kinds`, `units`, `x0`: the variables (``kind``: hardpoint, rate or curve).
    """

    case: LoadCase
    side: str
    x: np.ndarray
    values: dict
    jacobian: dict
    names: tuple
    kinds: tuple
    units: tuple
    x0: np.ndarray
    converged: np.ndarray

    def per_change(self) -> dict:
        """``{key: (steps, n)}``: value change per 1 mm of a hardpoint coordinate and per
        +10 % of a rate or curve scale (first order)."""
        d = np.where(np.asarray(self.kinds) == "hardpoint", 1.0, 0.1 * self.x0)
        return {k: J * d for k, J in self.jacobian.items()}

    def ranked(self, key: str, n: int = 10, kind: str | None = None) -> list:
        """The `n` variables with the largest :meth:`per_change` of `key` (max over steps):
        ``[(name, unit of change, max |change|, change at each step)]``."""
        P = self.per_change()[key]
        cols = np.arange(P.shape[1])
        if kind is not None:
            cols = cols[np.asarray(self.kinds)[cols] == kind]
        if cols.size == 0:
            return []
        score = np.nanmax(np.abs(P[:, cols]), axis=0)
        order = cols[np.argsort(-score)][:n]
        unit = {True: "per mm", False: "per +10 %"}
        return [
            (
                self.names[j],
                unit[self.kinds[j] == "hardpoint"],
                float(np.nanmax(np.abs(P[:, j]))),
                P[:, j],
            )
            for j in order
        ]


def _lookup(values: dict, side: str, key: str):
    for group in (side, "rack", "axle"):
        if key in values[group]:
            return values[group][key]
    raise KeyError(key)  # _check_keys has ruled this out


def _outputs(design: Design, keys: tuple, side: str, x, arrays):
    drivers, loads, base = arrays
    res = continuation(design.apply(x), drivers, loads, base, 64, multipliers=False)
    out = jnp.stack([_lookup(res.values, side, k) for k in keys])
    return out, (out, res.converged)


# One compilation per design structure (its arrays are data), value set, side and step count
# (the load case itself is data, so a travel and a braking sweep share it).
@jit
def _jacobian(design, keys, side, x, arrays):
    return jax.jacfwd(lambda x: _outputs(design, keys, side, x, arrays), has_aux=True)(x)


def _run(design: Design, case: LoadCase, keys: tuple, side: str, x):
    # The plain sweep of the perturbed model: the same compiled function as jaxsusp.run.
    res = run(design.apply(jnp.asarray(x)), case, throw=False)
    out = np.stack([np.asarray(_lookup(res.values, side, k)) for k in keys])
    return out, np.asarray(res.converged)


def _default_keys(design: Design, values) -> tuple:
    """`values` as a tuple; the default set without what an unsteered axle lacks."""
    if values is DEFAULT_VALUES and not design.model.steered:
        return tuple(k for k in values if k not in STEERED_ONLY)
    return tuple(values)


def _check_keys(design: Design, keys: tuple, side: str):
    if side not in ("left", "right"):
        raise ValueError(f"side: expected 'left' or 'right', got {side!r}")
    if not keys:
        raise ValueError("values: give at least one value name")
    for k in keys:
        if k not in SIDE_KEYS and k not in RACK_AXLE_KEYS:
            raise ValueError(
                f"unknown value {k!r}; expected a per-wheel value ({', '.join(SIDE_KEYS)}) "
                f"or one of {', '.join(RACK_AXLE_KEYS)}"
            )
        if not design.model.steered and k in STEERED_ONLY:
            raise ValueError(
                f"value {k!r} is not defined for an unsteered axle (toe links to the body, no "
                "rack); its elastic axis (r_e_mm, n_e_mm, p_e_mm) and the other K&C values are"
            )


def sensitivity(
    design: Design,
    case: LoadCase,
    values=DEFAULT_VALUES,
    *,
    side: str = "left",
    x=None,
) -> Sensitivity:
    """d value / d variable at every step of `case`, for every variable of `design`.

    One ``jax.jacfwd`` pass through the compiled sweep (forward mode: one tangent per variable;
    reverse mode would need one per value and step). `x`: the variables' values (config
    units), default the design's. Steps that did not converge are NaN.
    """
    keys = _default_keys(design, values)
    _check_keys(design, keys, side)
    x = jnp.asarray(design.x0 if x is None else x, float)
    J, (v, conv) = _jacobian(design, keys, side, x, case.arrays())
    conv = np.asarray(conv)
    J = np.where(conv[None, :, None], np.asarray(J), np.nan)
    v = np.where(conv[None, :], np.asarray(v), np.nan)
    vs = design.variables
    return Sensitivity(
        case=case,
        side=side,
        x=np.asarray(case.values),
        values={k: v[i] for i, k in enumerate(keys)},
        jacobian={k: J[i] for i, k in enumerate(keys)},
        names=tuple(u.name for u in vs),
        kinds=tuple(u.kind for u in vs),
        units=tuple(u.unit for u in vs),
        x0=np.asarray(x),
        converged=conv,
    )


def sensitivity_fd(
    design: Design,
    case: LoadCase,
    columns,
    values=DEFAULT_VALUES,
    *,
    side: str = "left",
    x=None,
    h_mm: float = 1e-3,
    h_rel: float = 1e-4,
) -> dict:
    """Central differences of the same sweep: ``{key: (steps, len(columns))}``.

    `columns`: variable indices (or names). Hardpoints are stepped by ±`h_mm`, rates and
    curve scales by ±`h_rel` of their value.
    """
    keys = _default_keys(design, values)
    _check_keys(design, keys, side)
    names = [v.name for v in design.variables]
    for c in columns:
        if isinstance(c, str) and c not in names:
            raise ValueError(f"unknown variable {c!r}; the design has {', '.join(names)}")
    cols = [names.index(c) if isinstance(c, str) else int(c) for c in columns]
    x = np.asarray(design.x0 if x is None else x, float)
    out = {k: np.zeros((case.n, len(cols))) for k in keys}
    for n, j in enumerate(cols):
        h = h_mm if design.variables[j].kind == "hardpoint" else h_rel * abs(x[j])
        e = np.zeros_like(x)
        e[j] = h
        fp, cp = _run(design, case, keys, side, x + e)
        fm, cm = _run(design, case, keys, side, x - e)
        ok = np.asarray(cp) & np.asarray(cm)
        d = (np.asarray(fp) - np.asarray(fm)) / (2 * h)
        for i, k in enumerate(keys):
            out[k][:, n] = np.where(ok, d[i], np.nan)
    return out


__all__ = ["DEFAULT_VALUES", "Sensitivity", "design_variables", "sensitivity", "sensitivity_fd"]
