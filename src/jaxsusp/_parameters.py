"""The rates and curves of a config that can be varied, by config path: one registry.

Each entry says where a value lives in the config (``[spring] rate``), its unit and SI factor,
and where it lives in the model (which elements, which field), so that the design variables
(:mod:`jaxsusp._design`: checking a path, moving a model, writing an optimised config), the
sensitivities (:func:`jaxsusp.design_variables`: every rate of a config) and the builder
(:mod:`jaxsusp.templates._builder` reads every rate through :meth:`Rate.read` and every bushing
rate with :data:`BUSHING_SI`) agree. A new rate is one entry in :data:`RATES`.

Bushing rates and curves are addressed by pattern (``bushings.NAME.stiffness.x``,
``bushings.NAME.curve_rz``): :class:`BushingRate`, :class:`BushingCurve`.
"""

from __future__ import annotations

import dataclasses
import operator

import equinox as eqx
import jax.numpy as jnp

from ._units import RATE_R, RATE_T

AXES = ("x", "y", "z")
BUSHING_AXES = ("x", "y", "z", "rx", "ry", "rz")
# A bushing's rate vectors: config key -> (model field, SI factor of the config unit).
BUSHING_SI = {"stiffness": ("k", RATE_T), "torsional": ("kt", RATE_R)}


def replace_element(model, name: str, **fields):
    """`model` with element `name`'s fields replaced."""
    n = next((i for i, e in enumerate(model.elements) if e.name == name), None)
    if n is None:
        raise KeyError(name)
    e = model.elements[n]
    for f, val in fields.items():
        e = eqx.tree_at(operator.attrgetter(f), e, val, is_leaf=lambda x: x is None)
    els = model.elements[:n] + (e,) + model.elements[n + 1 :]
    return eqx.tree_at(lambda m: m.elements, model, els)


@dataclasses.dataclass(frozen=True)
class Rate:
    """A scalar rate: ``[table] key`` in `unit`, times `si` in the model.

    `where`: ``"corners"`` (the elements ``L.<table>`` and ``R.<table>``, field ``rate``),
    ``"element"`` (the one element ``<table>``, field ``rate``), ``"steering"`` (the steering
    system's field ``<key>``) or ``"wheels"`` (both wheels' ``tyre_rate``). `curve_replaces`:
    a ``curve`` key in the same table replaces the rate (it is then not a variable).
    """

    table: str
    key: str
    unit: str
    si: float
    where: str
    curve_replaces: bool = True

    @property
    def path(self) -> str:
        return f"{self.table}.{self.key}"

    def apply(self, model, x):
        """`model` with the rate at `x` (config units; traced values welcome)."""
        v = x * self.si
        if self.where == "corners":
            for s in ("L", "R"):
                model = replace_element(model, f"{s}.{self.table}", rate=jnp.asarray(v))
            return model
        if self.where == "element":
            return replace_element(model, self.table, rate=v)
        if self.where == "steering":
            return eqx.tree_at(lambda m: getattr(m.steering, self.key), model, v)
        if self.where == "wheels":
            wheels = tuple(eqx.tree_at(lambda w: w.tyre_rate, w, v) for w in model.wheels)
            return eqx.tree_at(lambda m: m.wheels, model, wheels)
        raise ValueError(self.where)  # pragma: no cover - a registry entry gone wrong

    def read(self, sec) -> float:
        """The rate in SI from its config table `sec` (a :class:`jaxsusp.Section`; a
        positive number is required, with the usual one-line error)."""
        return sec.number(self.key, positive=True) * self.si

    def value(self, data: dict):
        """The config's value (config units), or None when it has none (or a curve instead)."""
        t = data.get(self.table, {})
        if not isinstance(t, dict) or self.key not in t:
            return None
        if self.curve_replaces and "curve" in t:
            return None
        return float(t[self.key])

    def write(self, data: dict, value: float):
        data[self.table][self.key] = value


# In the order of the sensitivities' variables.
RATES = (
    Rate("spring", "rate", "N/mm", RATE_T, "corners"),
    Rate("bump_stop", "rate", "N/mm", RATE_T, "corners"),
    Rate("rebound_stop", "rate", "N/mm", RATE_T, "corners"),
    Rate("arb", "rate", "N*mm/deg", RATE_R, "element"),
    Rate("steering", "torsion_bar_rate", "N*mm/deg", RATE_R, "steering", curve_replaces=False),
    Rate("steering", "hardy_disc_rate", "N*mm/deg", RATE_R, "steering", curve_replaces=False),
    Rate("wheel", "tyre_vertical_rate", "N/mm", RATE_T, "wheels"),
)
RATE_BY_PATH = {r.path: r for r in RATES}


@dataclasses.dataclass(frozen=True)
class CurveScale:
    """A scale factor on the forces of the curve ``[table] key`` (1 = as given).

    `where`: ``"corners"`` (the elements ``L.<table>``, ``R.<table>``, field ``curve``) or
    ``"steering"`` (the steering system's ``boost``). `in_sensitivities`: whether
    :func:`jaxsusp.design_variables` includes it (the EPS assist is not: it is the steering
    system's, not the axle's, and acts only with the steering wheel held).
    """

    table: str
    key: str
    label: str
    where: str
    in_sensitivities: bool = True

    @property
    def path(self) -> str:
        return f"{self.table}.{self.key}"

    def apply(self, model, x):
        if self.where == "steering":
            return eqx.tree_at(lambda m: m.steering.boost, model, model.steering.boost.scaled(x))
        for s in ("L", "R"):
            e = model.element(f"{s}.{self.table}")
            model = replace_element(model, e.name, curve=e.curve.scaled(x))
        return model

    def present(self, data: dict) -> bool:
        t = data.get(self.table, {})
        return isinstance(t, dict) and self.key in t

    def write(self, data: dict, value: float):
        table = data[self.table]
        table[self.key] = [[float(r[0]), float(r[1]) * value] for r in table[self.key]]


CURVES = (
    CurveScale("spring", "curve", "spring force", "corners"),
    CurveScale("bump_stop", "curve", "bump-stop force", "corners"),
    CurveScale("rebound_stop", "curve", "rebound-stop force", "corners"),
    CurveScale("steering", "boost", "EPS assist", "steering", in_sensitivities=False),
)
CURVE_BY_PATH = {c.path: c for c in CURVES}


@dataclasses.dataclass(frozen=True)
class BushingRate:
    """``bushings.NAME.stiffness.x|y|z`` (N/mm) or ``...torsional.x|y|z`` (N*mm/deg)."""

    name: str
    field: str  # "stiffness" or "torsional"
    axis: int

    @property
    def path(self) -> str:
        return f"bushings.{self.name}.{self.field}.{AXES[self.axis]}"

    @property
    def unit(self) -> str:
        return "N/mm" if self.field == "stiffness" else "N*mm/deg"

    def apply(self, model, x, sides=("L", "R")):
        attr, si = BUSHING_SI[self.field]
        for s in sides:
            e = model.element(f"{s}.{self.name}")
            model = replace_element(
                model, e.name, **{attr: getattr(e, attr).at[self.axis].set(x * si)}
            )
        return model

    def write(self, data: dict, value: float):
        data["bushings"][self.name][self.field][self.axis] = value


@dataclasses.dataclass(frozen=True)
class BeamRate:
    """``beam.stiffness.x|y|z`` (N/mm) or ``beam.torsional.x|y|z`` (N*mm/deg): a rate of a
    twist beam's cross beam (the one element ``beam``, global axes)."""

    field: str  # "stiffness" or "torsional"
    axis: int

    @property
    def path(self) -> str:
        return f"beam.{self.field}.{AXES[self.axis]}"

    @property
    def unit(self) -> str:
        return "N/mm" if self.field == "stiffness" else "N*mm/deg"

    def apply(self, model, x, sides=None):
        attr, si = BUSHING_SI[self.field]
        e = model.element("beam")
        return replace_element(model, "beam", **{attr: getattr(e, attr).at[self.axis].set(x * si)})

    def write(self, data: dict, value: float):
        data["beam"][self.field][self.axis] = value


def beam_entries(data: dict) -> list:
    """The paths of every rate of a config's ``[beam]`` (none without one)."""
    b = data.get("beam")
    if not isinstance(b, dict):
        return []
    return [f"beam.{f}.{a}" for f in ("stiffness", "torsional") if f in b for a in AXES]


@dataclasses.dataclass(frozen=True)
class BushingCurve:
    """A scale factor on ``bushings.NAME.curve_x`` ... ``curve_rz``."""

    name: str
    key: str  # curve_x ... curve_rz

    @property
    def path(self) -> str:
        return f"bushings.{self.name}.{self.key}"

    def apply(self, model, x, sides=("L", "R")):
        ax = BUSHING_AXES.index(self.key[len("curve_") :])
        for s in sides:
            e = model.element(f"{s}.{self.name}")
            curves = list(e.curves)
            curves[ax] = curves[ax].scaled(x)
            model = replace_element(model, e.name, curves=tuple(curves))
        return model

    def write(self, data: dict, value: float):
        table = data["bushings"][self.name]
        table[self.key] = [[float(r[0]), float(r[1]) * value] for r in table[self.key]]


def bushing_entries(name: str, b: dict) -> list:
    """``(kind, path)`` of every rate or curve of one ``[bushings.NAME]`` table (a curve
    replaces the rate of its axis)."""
    out = []
    for field, prefix in (("stiffness", "curve_"), ("torsional", "curve_r")):
        for a in AXES:
            if f"{prefix}{a}" in b:
                out.append(("curve", f"bushings.{name}.{prefix}{a}"))
            elif field in b:
                out.append(("rate", f"bushings.{name}.{field}.{a}"))
    return out
