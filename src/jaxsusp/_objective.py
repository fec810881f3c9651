"""The optimisation problem of ``[optimize]``: targets, constraints and a differentiable objective.

Targets (``[[optimize.target]]``) are windows or values for any characteristic value (or the
difference or sum of two) over a load case, or part of its range. Constraints: the axle must
assemble at every step of every load case; packaging boxes bound hardpoints (they tighten the
variables' bounds, which the optimiser keeps exactly); design link lengths may change by at
most ``max_change``; bushing deflections stay below a limit at every step.

The objective is ``sum_t w_t * mean_steps(e_t / s_t)^2 + W * sum_c mean_steps(v_c)^2``: ``e_t``
is how far a value lies outside its window shrunk by ``margin`` (so the optimum lies inside
it, not on its edge) or from its target value, ``s_t`` the window width (or ``scale``), and
``v_c`` a constraint's violation as a fraction of its limit. It is smooth (C1) where the axle
assembles, and every step's values come from the compliance matrix of a converged sweep, so its
gradient flows through the implicit adjoint of every solve.
"""

from __future__ import annotations

import dataclasses
import re
from typing import TYPE_CHECKING

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._config import ConfigError, Section
from ._continuation import continuation
from ._linalg import plain_model
from ._loadcase_config import loadcases_from_config, parse_case
from ._loadcases import stacked, unsteered_problem
from ._model import Bushing, batch_deflection, extended
from ._outputs import AXLE_KEYS, AXLE_ONLY, BY_KEY, RACK_KEYS, SIDE_KEYS, STEERED_ONLY
from ._xla import jit

if TYPE_CHECKING:
    from ._design import Design

EXPR = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:([-+])\s*([A-Za-z_][A-Za-z0-9_]*))?\s*$")


def _group(key):
    out = BY_KEY.get(key)
    return None if out is None else out.group


@dataclasses.dataclass(frozen=True)
class Target:
    name: str
    value: str  # the expression as written
    terms: tuple  # ((sign, group, key), ...)
    case: str
    sides: tuple  # ("left",), ("right",) or ("left", "right") for side keys
    window: tuple | None
    target: float | None
    tolerance: float | None
    weight: float
    scale: float
    range: tuple | None  # (a, b) of the case's input

    @property
    def label(self) -> str:
        side = "" if self.sides == ("left", "right") else f" {self.sides[0]}"
        return f"{self.value}{side} @ {self.case}"

    def assess(self, v) -> tuple:
        """(worst value, margin, met) over the values `v` (any shape): the one rule the
        optimiser's report and the DOE use.

        Margin: for a window, the least distance inside it (negative: outside by that much,
        met within 1e-9 of the window's width); for a value with a tolerance, tolerance minus
        the largest deviation (met when >= 0); for a plain value, minus the largest deviation
        (met is None: nothing to meet). The worst value is the one at that margin.
        """
        v = np.asarray(v, float).ravel()
        if self.window is not None:
            lo, hi = self.window
            m = np.minimum(v - lo, hi - v)
        else:
            m = -np.abs(v - self.target)
            if self.tolerance is not None:
                m = m + self.tolerance
        j = int(np.argmin(m))
        margin = float(m[j])
        if self.window is not None:
            met = margin >= -1e-9 * (self.window[1] - self.window[0])
        elif self.tolerance is not None:
            met = margin >= 0.0
        else:
            met = None
        return float(v[j]), margin, met


@dataclasses.dataclass(frozen=True)
class Link:
    a: str
    b: str
    max_change: float  # mm


@dataclasses.dataclass(frozen=True)
class BushingLimit:
    name: str
    max_deflection: float | None  # mm, translation magnitude
    max_rotation: float | None  # deg, rotation magnitude


TARGET_KEYS = (
    "name",
    "value",
    "loadcase",
    "side",
    "window",
    "target",
    "tolerance",
    "weight",
    "scale",
    "range",
)


def parse_targets(sec: Section, cases: dict, axle: str = "front", steered: bool = True) -> tuple:
    raw = sec.data.get("target")
    if raw is None:
        raise sec.error("target", "missing: give one or more [[optimize.target]] tables")
    if not isinstance(raw, list) or not raw or not all(isinstance(t, dict) for t in raw):
        raise sec.error("target", "expected one or more [[optimize.target]] tables")
    out = []
    for n, data in enumerate(raw):
        t = Section(data, f"[[optimize.target]] #{n + 1}", sec.file)
        t.check_keys(TARGET_KEYS, required=("value", "loadcase"))
        expr = t.string("value")
        m = EXPR.match(expr)
        if not m:
            raise t.error("value", f"expected a value name or 'a - b' / 'a + b', got {expr!r}")
        terms = [(1.0, m.group(1))]
        if m.group(3):
            terms.append((1.0 if m.group(2) == "+" else -1.0, m.group(3)))
        known = SIDE_KEYS + RACK_KEYS + AXLE_KEYS
        for _, key in terms:
            if _group(key) is None:
                from difflib import get_close_matches

                c = get_close_matches(key, known, n=1)
                hint = f" (did you mean '{c[0]}'?)" if c else ""
                raise t.error("value", f"unknown value {key!r}{hint}")
            if not steered and key in STEERED_ONLY:
                raise t.error(
                    "value",
                    f"{key!r} is not defined for an unsteered axle (toe links to the body, no "
                    "rack); its elastic axis (r_e_mm, n_e_mm, p_e_mm, c66_deg_per_kNm) and the "
                    "compliance and roll steer values are",
                )
            missing, has = AXLE_ONLY[axle]
            if key == missing:
                default = " (the default)" if axle == "front" else ""
                raise t.error(
                    "value",
                    f"{key!r} is not a {axle} axle's value: this is a {axle} axle ([vehicle] "
                    f"axle = {axle!r}{default}), which has {has}",
                )
        case_name = t.string("loadcase")
        if case_name not in cases:
            raise t.error(
                "loadcase", f"no load case {case_name!r}; known: {', '.join(sorted(cases))}"
            )
        case = cases[case_name]
        if case.type == "roll_vertical_force":
            raise t.error(
                "loadcase",
                f"{case_name!r} is a roll_vertical_force case, which the optimiser's batched "
                "sweep does not solve (its wheel heights come from an outer iteration); use an "
                "opposite_travel case",
            )
        default_side = "both" if case.side in ("both", "opposed") else case.side
        side = t.string("side", default=default_side, choices=("left", "right", "both"))
        sides = ("left", "right") if side == "both" else (side,)
        if t.has("window") == t.has("target"):
            raise t.error(None, "give exactly one of 'window' = [lower, upper] or 'target'")
        window = target = tol = None
        if t.has("window"):
            lo, hi = t.vector("window", 2)
            if lo > hi:
                raise t.error("window", f"lower {lo:g} is above upper {hi:g}")
            if lo == hi:
                raise t.error("window", f"empty window [{lo:g}, {hi:g}]; use target = {lo:g}")
            window = (lo, hi)
            if t.has("tolerance"):
                raise t.error("tolerance", "only a 'target' has a tolerance")
        else:
            target = t.number("target")
            if t.has("tolerance"):
                tol = t.number("tolerance", positive=True)
        weight = t.number("weight", default=1.0, min=0.0)
        default_scale = (window[1] - window[0]) if window else (tol if tol else 1.0)
        scale = t.number("scale", default=default_scale, positive=True)
        rng = None
        if t.has("range"):
            a, b = t.vector("range", 2)
            if a > b:
                raise t.error("range", f"lower {a:g} is above upper {b:g}")
            x = np.asarray(case.values)
            if not np.any((x >= a - 1e-9) & (x <= b + 1e-9)):
                raise t.error("range", f"no step of load case {case_name!r} lies in [{a:g}, {b:g}]")
            rng = (a, b)
        label = t.string("name", default=expr)
        groups = tuple((s, _group(k), k) for s, k in terms)
        out.append(
            Target(label, expr, groups, case_name, sides, window, target, tol, weight, scale, rng)
        )
    return tuple(out)


def parse_links(sec: Section, cfg: Section) -> tuple:
    out = []
    raw = sec.data.get("link", [])
    if not isinstance(raw, list) or not all(isinstance(t, dict) for t in raw):
        raise sec.error("link", "expected [[optimize.link]] tables")
    hp = cfg.data.get("hardpoints", {})
    for n, data in enumerate(raw):
        t = Section(data, f"[[optimize.link]] #{n + 1}", sec.file)
        t.check_keys(("points", "max_change"), required=("points", "max_change"))
        pts = t.data["points"]
        if not isinstance(pts, list) or len(pts) != 2 or not all(isinstance(p, str) for p in pts):
            raise t.error("points", f"expected two hardpoint names, got {pts!r}")
        for p in pts:
            if p not in hp:
                raise t.error("points", f"unknown hardpoint {p!r}")
        out.append(Link(pts[0], pts[1], t.number("max_change", positive=True)))
    return tuple(out)


def parse_bushing_limits(sec: Section, cfg: Section, model) -> tuple:
    out = []
    raw = sec.data.get("bushing", [])
    if not isinstance(raw, list) or not all(isinstance(t, dict) for t in raw):
        raise sec.error("bushing", "expected [[optimize.bushing]] tables")
    from ._design import bushing_names

    names = bushing_names(model)
    for n, data in enumerate(raw):
        t = Section(data, f"[[optimize.bushing]] #{n + 1}", sec.file)
        t.check_keys(("name", "max_deflection", "max_rotation"), required=("name",))
        name = t.string("name")
        if name not in names:
            raise t.error(
                "name", f"no elastic bushing {name!r} in this model (it has {', '.join(names)})"
            )
        d = t.number("max_deflection", positive=True) if t.has("max_deflection") else None
        r = t.number("max_rotation", positive=True) if t.has("max_rotation") else None
        if d is None and r is None:
            raise t.error(None, "give max_deflection (mm) and/or max_rotation (deg)")
        out.append(BushingLimit(name, d, r))
    return tuple(out)


def apply_boxes(sec: Section, variables: tuple) -> tuple:
    """``[[optimize.box]]``: packaging boxes intersected with the variables' bounds."""
    table = f"[[{sec.path.strip('[]') or 'optimize'}.box]]"  # [optimize] or [fit]
    raw = sec.data.get("box", [])
    if not isinstance(raw, list) or not all(isinstance(t, dict) for t in raw):
        raise sec.error("box", f"expected {table} tables")
    out = list(variables)
    for n, data in enumerate(raw):
        t = Section(data, f"{table} #{n + 1}", sec.file)
        t.check_keys(("hardpoint", "min", "max"), required=("hardpoint", "min", "max"))
        name = t.string("hardpoint")
        lo, hi = t.vector("min"), t.vector("max")
        for a in range(3):
            if lo[a] >= hi[a]:
                raise t.error("min", f"empty box: min {lo[a]:g} >= max {hi[a]:g} along {'xyz'[a]}")
        hit = False
        for i, v in enumerate(out):
            if v.kind != "hardpoint" or v.path != name or "R" in v.sides and len(v.sides) == 1:
                continue
            hit = True
            a = v.axis
            if not lo[a] <= v.init <= hi[a]:
                raise t.error(
                    "min", f"the initial {name}.{'xyz'[a]} = {v.init:g} lies outside the box"
                )
            nlo, nhi = max(v.lo, lo[a]), min(v.hi, hi[a])
            out[i] = dataclasses.replace(v, lo=nlo, hi=nhi)
        if not hit:
            raise t.error("hardpoint", f"{name!r} is not a design variable; a box would not act")
    return tuple(out)


def optimisation_cases(sec: Section, cfg: Section, steered: bool = True) -> dict:
    """The load cases targets may name: ``[[optimize.loadcase]]``, then the config's own (an
    ``[[optimize.loadcase]]`` takes the place of the config's case of its name; two of them
    with one name are refused)."""
    cases = {c.name: c for c in loadcases_from_config(cfg, steered)}
    raw = sec.data.get("loadcase", [])
    if not isinstance(raw, list) or not all(isinstance(t, dict) for t in raw):
        raise sec.error("loadcase", "expected [[optimize.loadcase]] tables")
    own: dict = {}
    for n, data in enumerate(raw):
        where = f"[[optimize.loadcase]] #{n + 1}"
        c = parse_case(Section(data, where, sec.file))
        if not steered and (why := unsteered_problem(c)) is not None:
            raise Section(data, where, sec.file).error(None, why)
        if c.name in own:
            raise Section(data, where, sec.file).error(
                "name",
                f"duplicate load case name {c.name!r} (also [[optimize.loadcase]] #{own[c.name]})",
            )
        own[c.name] = n + 1
        cases[c.name] = c
    return cases


# --------------------------------------------------------------------------- the objective


class Problem(eqx.Module):
    """Targets and constraints over a set of load cases, as a function of ``z`` in [0, 1]^n.

    The load cases are padded to a common step count (repeating the last step, masked out) and
    solved one after another in a single scan, so the solver is traced and compiled once.

    An equinox Module: its design's model, the load cases' arrays, the masks and the target
    numbers (`params`) are data; the targets, constraints and cases are static (problems read
    from the same config text share one compiled objective). `key` names it in the DOE's
    cache of compiled functions (the config's digest, from :func:`load_problem`).
    """

    design: Design
    arrays: tuple
    step_mask: np.ndarray
    masks: tuple
    params: dict
    targets: tuple = eqx.field(static=True)
    links: tuple = eqx.field(static=True)
    bushings: tuple = eqx.field(static=True)
    margin: float = eqx.field(static=True)
    constraint_weight: float = eqx.field(static=True)
    cases: tuple = eqx.field(static=True)
    P: int = eqx.field(static=True)
    case_index: tuple = eqx.field(static=True)
    constraint_names: tuple = eqx.field(static=True)
    key: tuple = eqx.field(static=True)

    def __init__(
        self,
        design,
        cases,
        targets,
        links=(),
        bushings=(),
        *,
        margin=0.05,
        weight=100.0,
        key=None,
    ):
        self.design = design
        self.targets = tuple(targets)
        self.links = tuple(links)
        self.bushings = tuple(bushings)
        self.margin = float(margin)
        self.constraint_weight = float(weight)
        used = []
        for t in self.targets:
            if t.case not in used:
                used.append(t.case)
        self.cases = tuple(cases[n] for n in used)
        self.P = max(c.n for c in self.cases)
        self.arrays = stacked(self.cases, self.P)
        self.step_mask = np.zeros((len(self.cases), self.P), bool)
        for i, c in enumerate(self.cases):
            self.step_mask[i, : c.n] = True
        masks = []
        for t in self.targets:
            c = self.cases[used.index(t.case)]
            m = np.zeros(self.P, bool)
            x = np.asarray(c.values)
            sel = np.ones(c.n, bool)
            if t.range is not None:
                sel = (x >= t.range[0] - 1e-9) & (x <= t.range[1] + 1e-9)
            m[: c.n] = sel
            masks.append(m)
        self.masks = tuple(masks)
        self.case_index = tuple(used.index(t.case) for t in self.targets)
        self.constraint_names = tuple(
            ["assembly"]
            + [f"link {lk.a}-{lk.b} length change" for lk in self.links]
            + [
                f"bushing {b.name} {what}"
                for b in self.bushings
                for what, lim in (("deflection", b.max_deflection), ("rotation", b.max_rotation))
                if lim is not None
            ]
        )

        nt = len(self.targets)
        params = {
            "lo": np.array([t.window[0] if t.window else 0.0 for t in self.targets]),
            "hi": np.array([t.window[1] if t.window else 0.0 for t in self.targets]),
            "target": np.array([t.target if t.window is None else 0.0 for t in self.targets]),
            "scale": np.array([t.scale for t in self.targets]),
            "weight": np.array([t.weight for t in self.targets]),
        }
        assert all(v.shape == (nt,) for v in params.values())
        # Margin and constraint weight are data too: changing them does not recompile.
        params["margin"] = np.asarray(self.margin)
        params["constraint_weight"] = np.asarray(self.constraint_weight)
        self.params = params
        # The DOE's cache key: load_problem() gives the config's digest, so problems read from
        # the same config share its compiled functions in a process; otherwise this object's.
        self.key = ("id", id(self)) if key is None else tuple(key)

    @property
    def n(self) -> int:
        return len(self.design.variables)

    def value_and_grad(self, z, params=None):
        """``((f, aux), df/dz)``, jit-compiled; `params` (target numbers) are data. The
        compiled objective has no host callbacks (no ``eqx.error_if``: the sweeps do not
        raise, a failed one gives an infinite objective), so the persistent compilation cache
        can store it (tested)."""
        return _VALUE_AND_GRAD(self, jnp.asarray(z), self.params if params is None else params)

    def value(self, z, params=None):
        return _VALUE(self, jnp.asarray(z), self.params if params is None else params)

    def with_params(self, params: dict) -> Problem:
        """The same problem with other target numbers (see :attr:`params`)."""
        return eqx.tree_at(lambda p: p.params, self, dict(params))

    def target_values(self, res, t, k):
        """(P, sides) values of target `t` from the batched sweep `res` (case index `k`)."""
        cols = []
        for side in t.sides:
            v = 0.0
            for sign, group, key in t.terms:
                src = res.values[side] if group == "side" else res.values[group]
                v = v + sign * src[key][k]
            cols.append(v)
        return jnp.stack(cols, axis=-1)

    def sweeps(self, model):
        d, lo, base = self.arrays
        return continuation(model, d, lo, base, 64, multipliers=False)

    def objective(self, z, params, curves=False, plain_linalg=False):
        """Objective and its parts at `z` (see the module doc); with `curves`, ``aux["curves"]``
        holds every characteristic value of every load case (``res.values``, leaves shaped
        ``(cases, P)``); with `plain_linalg`, the solves are plain JAX (``jaxsusp._linalg``)."""
        x = self.design.from_z(z)
        model = self.design.apply(x)
        if plain_linalg:
            model = plain_model(model)
        res = self.sweeps(model)
        ok = jnp.all(jnp.where(self.step_mask, res.converged, True))
        terms, values = [], []
        for i, (t, k, m) in enumerate(zip(self.targets, self.case_index, self.masks)):
            v = self.target_values(res, t, k)
            values.append(v)
            if t.window is not None:
                lo, hi = params["lo"][i], params["hi"][i]
                w = (hi - lo) * params["margin"]
                e = jax.nn.relu(lo + w - v) + jax.nn.relu(v - hi + w)
            else:
                e = v - params["target"][i]
            sq = jnp.where(m[:, None], (e / params["scale"][i]) ** 2, 0.0)
            terms.append(params["weight"][i] * jnp.sum(sq) / (m.sum() * len(t.sides)))
        viol = self._violations(model, res)
        cons = [jnp.mean(v**2) for v in viol]
        f = jnp.sum(jnp.stack(terms)) + params["constraint_weight"] * sum(cons)
        worst = jnp.stack([jnp.max(v) for v in viol]) if viol else jnp.zeros(0)
        f = jnp.where(ok, f, jnp.inf)
        aux = {
            "terms": jnp.stack(terms),
            "violation": jnp.concatenate([jnp.where(ok, 0.0, 1.0)[None], worst]),
            "values": values,
            "ok": ok,
            "converged": jnp.where(self.step_mask, res.converged, True),
            "residual": res.states.residual,
            "newton_steps": res.states.steps,
        }
        if curves:
            aux["curves"] = res.values
        return f, aux

    def _violations(self, model, res):
        out = []
        pts = model.points
        p0 = self.design.model.points
        for lk in self.links:
            for s in ("L", "R"):
                L = jnp.linalg.norm(pts[f"{s}.{lk.a}"] - pts[f"{s}.{lk.b}"])
                L0 = jnp.linalg.norm(p0[f"{s}.{lk.a}"] - p0[f"{s}.{lk.b}"])
                out.append(jax.nn.relu(jnp.abs(L - L0) * 1e3 - lk.max_change)[None] / lk.max_change)
        for b in self.bushings:
            d = self.bushing_deflection(model, res, b.name)  # (cases, P, 2 sides, 6)
            mask = self.step_mask[:, :, None]
            if b.max_deflection is not None:
                mag = jnp.sqrt(jnp.sum(d[..., :3] ** 2, axis=-1) + 1e-30) * 1e3
                v = jax.nn.relu(mag - b.max_deflection) / b.max_deflection
                out.append(jnp.where(mask, v, 0.0).reshape(-1))
            if b.max_rotation is not None:
                mag = jnp.sqrt(jnp.sum(d[..., 3:] ** 2, axis=-1) + 1e-30) * (180.0 / jnp.pi)
                v = jax.nn.relu(mag - b.max_rotation) / b.max_rotation
                out.append(jnp.where(mask, v, 0.0).reshape(-1))
        return out

    @staticmethod
    def bushing_deflection(model, res, name):
        """(cases, steps, 2, 6) deflections (m, rad) of bushing `name`, left and right."""
        elems = [model.element(f"{s}.{name}") for s in ("L", "R")]

        def one(poses):
            return batch_deflection(Bushing, model, extended(model, poses), elems)

        return jax.vmap(jax.vmap(one))(res.states.poses)


def _objective(problem, z, params):
    return problem.objective(z, params)


@jit
def _VALUE_AND_GRAD(problem, z, params):
    return jax.value_and_grad(lambda z: _objective(problem, z, params), has_aux=True)(z)


_VALUE = jit(_objective)


def assembly_failure(problem: Problem, aux) -> str | None:
    """'load case X, step k of n' for the first step that did not assemble, or None."""
    conv = np.asarray(aux["converged"])
    for i, c in enumerate(problem.cases):
        bad = np.flatnonzero(~conv[i, : c.n])
        if bad.size:
            return f"load case '{c.name}', step {bad[0] + 1} of {c.n}"
    return None


def load_problem(path, settings_override=None):
    """(config section, model, Design, Problem, Settings) from a config's ``[optimize]``."""
    from pathlib import Path

    from ._config import read_toml
    from ._design import Design, parse_variables
    from ._files import sha256
    from ._optimize import parse_settings
    from .templates import load_config

    cfg = read_toml(Path(path))
    model = load_config(cfg)
    sec = cfg.table("optimize")
    if sec is None:
        raise ConfigError(f"{cfg.file}: no [optimize] section (see docs/guides/optimisation.md)")
    settings = parse_settings(sec)
    if settings_override:
        settings = dataclasses.replace(settings, **settings_override)
    variables = parse_variables(sec, cfg, model)
    variables = apply_boxes(sec, variables)
    cases = optimisation_cases(sec, cfg, model.steered)
    targets = parse_targets(sec, cases, model.vehicle.axle, model.steered)
    links = parse_links(sec, cfg)
    bushings = parse_bushing_limits(sec, cfg, model)
    design = Design(cfg, model, variables)
    problem = Problem(
        design,
        cases,
        targets,
        links,
        bushings,
        margin=settings.margin,
        weight=settings.constraint_weight,
        key=("config", sha256(path)),
    )
    return cfg, model, design, problem, settings


__all__ = [
    "Problem",
    "Target",
    "Link",
    "BushingLimit",
    "parse_targets",
    "parse_links",
    "parse_bushing_limits",
    "apply_boxes",
    "optimisation_cases",
    "assembly_failure",
    "load_problem",
]
