"""Plausibility checks: a design that is likely a unit or typing error, and results that are
not physical, named before they look like an answer.

- At load time (:func:`check_design`, from :func:`jaxsusp.load`): hardpoints far from their
  wheel centre, a loaded radius that disagrees with the wheel centre's height above the
  ground (z = 0), and a kinematic axle that is singular or nearly so at design (a ball joint
  on its arm's pivot axis, a link at a dead point): the smallest singular value of the
  constraint Jacobian of the axle with every bushing made its joint, the wheel heights and
  the rack held. Cheap: NumPy on the design geometry, nothing compiled.
- After a load case (:func:`check_results`, from :func:`jaxsusp.run`, outside ``jit``): a
  wheel load below zero (the tyre would lift off), bushing deflections beyond
  :data:`BUSHING_TRAVEL_MM` or beyond their tables, stops
  driven past their tables' last point. Each warns (:class:`PlausibilityWarning`) naming the
  load case, the step, the element and the number.
- When a load case fails (:func:`explain_failure`): the same step solved with the kinematic
  axle (every bushing its joint) tells an axle that does not assemble there from an elastic
  solve that did not converge at a reachable geometry.

Refusals raise :class:`jaxsusp.ConfigError`; silence a warning with
``warnings.filterwarnings("ignore", category=jaxsusp.PlausibilityWarning)``.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np

from ._config import ConfigError, Section
from ._model import (
    CHASSIS,
    Bushing,
    CoilSpring,
    Distance,
    Inline,
    Model,
    Orientation,
    Spherical,
    Stop,
    TorsionBar,
)
from ._xla import jit


class PlausibilityWarning(UserWarning):
    """A design or a result that is computed but not plausible (see
    ``docs/guides/sweeps.md``, *Plausibility checks*)."""


# Thresholds (documented in docs/guides/sweeps.md, "Plausibility checks").
POINT_REACH_MM = 1500.0  # refused: a hardpoint further than this from its wheel centre
RADIUS_WARN_MM = 10.0  # warned: loaded radius vs wheel-centre height
RADIUS_REFUSE_MM = 50.0  # refused beyond this, or beyond RADIUS_REFUSE_FRACTION of the radius
RADIUS_REFUSE_FRACTION = 0.2
SINGULAR_M = 1e-4  # refused: smallest singular value of the kinematic constraint Jacobian (m)
NEAR_SINGULAR_M = 5e-3  # warned below this (m per rad or per m of motion)
# Warned: a bushing's translation magnitude over its linear axes. Its rotations are limited
# by its tables only: arms turn in their bushings, links swing in theirs and a strut turns in
# its top mount when steered (the shipped axles: up to 27 deg over the standard suite).
BUSHING_TRAVEL_MM = 10.0


def _warn(msg: str, stacklevel: int = 4) -> None:
    """Warn at the caller of ``jaxsusp.run`` (4) or of ``jaxsusp.load`` (5)."""
    warnings.warn(msg, PlausibilityWarning, stacklevel=stacklevel)


# --------------------------------------------------------------------------- load time


def _table_of(cfg: Section | None, key: str) -> str:
    side, name = key.split(".", 1)
    if side == "R" and cfg is not None and cfg.has("hardpoints_right"):
        return f"[hardpoints_right] {name}"
    return f"[hardpoints] {name}"


def check_design(model: Model, cfg: Section | None = None) -> Model:
    """Refuse (``ConfigError``) or warn (:class:`PlausibilityWarning`) on an implausible
    design; returns `model`. ``cfg``: the config it was built from (for the messages)."""
    file = cfg.file if cfg is not None else "model"
    pts = {k: np.asarray(v, float) for k, v in model.points.items()}
    # Hardpoints far from their wheel centre: a unit (m for mm) or typing error.
    for w in model.wheels:
        side = w.center_key.split(".")[0]
        wc = pts[w.center_key]
        for key, p in pts.items():
            if not key.startswith(side + "."):
                continue
            d = float(np.linalg.norm(p - wc)) * 1e3
            if d > POINT_REACH_MM:
                xyz = ", ".join(f"{v * 1e3:.6g}" for v in p)
                raise ConfigError(
                    f"{file}: {_table_of(cfg, key)}: {d:.0f} mm from the wheel centre "
                    f"(point [{xyz}] mm in the Adams frame; more than {POINT_REACH_MM:g} mm "
                    "is refused as a likely unit or typing error: hardpoints are in mm)"
                )
    # The loaded radius against the wheel centre's height above the ground (z = 0).
    seen = set()
    for w in model.wheels:
        R = float(w.loaded_radius) * 1e3
        z = float(pts[w.center_key][2]) * 1e3
        if (R, z) in seen:
            continue  # (a symmetric axle: said once)
        seen.add((R, z))
        diff = abs(R - z)
        limit = min(RADIUS_REFUSE_MM, RADIUS_REFUSE_FRACTION * R)
        msg = (
            f"{file}: [wheel] loaded_radius: {R:.6g} mm, but the {w.side} wheel centre is "
            f"{z:.6g} mm above the ground (z = 0 is the ground, so the two should agree; "
            f"{diff:.4g} mm apart"
        )
        if diff > limit:
            raise ConfigError(msg + f", more than {limit:.3g} mm is refused)")
        if diff > RADIUS_WARN_MM:
            _warn(msg + f", more than {RADIUS_WARN_MM:g} mm)", 5)
    # The kinematic axle at design: singular or nearly so.
    sigma, body = design_conditioning(model, cfg)
    if sigma is not None:
        where = f"the motion of {body}"
        if sigma < SINGULAR_M:
            raise ConfigError(
                f"{file}: [hardpoints]: the axle with every bushing made its joint is singular "
                f"at design (smallest singular value of its constraint Jacobian {sigma:.3g} m, "
                f"below {SINGULAR_M:g} m; {where} is free): a ball joint on its arm's pivot "
                "axis, or a link at a dead point?"
            )
        if sigma < NEAR_SINGULAR_M:
            _warn(
                f"{file}: [hardpoints]: the axle with every bushing made its joint is nearly "
                f"singular at design (smallest singular value of its constraint Jacobian "
                f"{sigma:.3g} m, below {NEAR_SINGULAR_M:g} m; mostly {where}): a ball joint "
                "close to its arm's pivot axis, or a link near a dead point?",
                5,
            )
    return model


def kinematic_model(model: Model, cfg: Section | None = None) -> Model | None:
    """`model` with every bushing replaced by the joint its template makes of it in
    kinematic mode (what ``jaxsusp.load(..., mode="kinematic")`` builds), the other elements
    kept; ``None`` for a model not built from a template. ``cfg``: the config, whose bushing
    tables give a link's ``spin_axis`` (without it, the template's default)."""
    from .templates import TEMPLATES
    from .templates._builder import build_axle

    spec = TEMPLATES.get(model.meta("template"))
    if spec is None:
        return model if model.meta("mode") == "kinematic" else None
    if not any(isinstance(e, Bushing) for e in model.elements):
        return model
    pts = {
        k: tuple(float(v) * 1e3 for v in np.asarray(p))
        for k, p in model.points.items()
        if k[:2] in ("L.", "R.")
    }
    data: dict = {
        "template": spec.name,
        "wheel": {"loaded_radius": float(model.wheels[0].loaded_radius) * 1e3},
        "spring": {"rate": 1.0, "preload": 0.0},
    }
    if model.steered:
        data["steering"] = {"pinion_ratio": 50.0, "hardy_disc_rate": 1.0, "torsion_bar_rate": 1.0}
    if spec.axle is not None:  # a twist beam's cross beam: the structure, kept elastic
        data["beam"] = {"stiffness": [1.0, 1.0, 1.0], "torsional": [1.0, 1.0, 1.0]}
    if any(isinstance(e, TorsionBar) for e in model.elements):
        data["arb"] = {"rate": 1.0}
    if cfg is not None and isinstance(cfg.data.get("bushings"), dict):
        data["bushings"] = cfg.data["bushings"]
        if cfg.data.get("frame") == "iso":
            data["frame"] = "iso"  # (only the bushing tables' axes are read in this frame)
    try:
        kin = build_axle(Section(data, "", "kinematic"), spec, pts, "kinematic", "kinematic")
    except (ConfigError, KeyError, ValueError):
        return None
    if kin.body_names != model.body_names:
        return None
    kept = {e.name for e in kin.elements if isinstance(e, Bushing)}  # a twist beam's beam
    elements = tuple(e for e in model.elements if not isinstance(e, Bushing) or e.name in kept)
    info = tuple((k, "kinematic" if k == "mode" else v) for k, v in model.info)
    return dataclasses.replace(model, joints=kin.joints, elements=elements, info=info)


def _unit(v):
    return v / np.linalg.norm(v)


def _axis(pts, axis):
    if isinstance(axis, tuple) and len(axis) == 2 and isinstance(axis[0], str):
        return _unit(pts[axis[1]] - pts[axis[0]])
    return _unit(np.asarray(axis, float))


def constraint_jacobian(model: Model) -> np.ndarray | None:
    """The constraint Jacobian at design of the joints of `model` (every body's six
    coordinates: position increment in m, rotation increment in rad) with the wheel heights
    and the rack travel held (three more rows); ``None`` if the model has a joint of another
    kind."""
    pts = {k: np.asarray(v, float) for k, v in model.points.items()}
    refs = [pts[k] for k in model.body_ref]
    nb = model.n_bodies
    rows = []

    def point_row(n, body, X):
        r = np.zeros(6 * nb)
        if body != CHASSIS:
            r[6 * body : 6 * body + 3] = n
            r[6 * body + 3 : 6 * body + 6] = np.cross(X - refs[body], n)
        return r

    def turn_row(c, body):
        r = np.zeros(6 * nb)
        if body != CHASSIS:
            r[6 * body + 3 : 6 * body + 6] = c
        return r

    eye = np.eye(3)
    for j in model.joints:
        if isinstance(j, Spherical):
            X = pts[j.key]
            rows += [point_row(n, j.i, X) - point_row(n, j.j, X) for n in eye]
        elif isinstance(j, Distance):
            Xi, Xj = pts[j.key_i], pts[j.key_j]
            n = _unit(Xi - Xj)
            rows.append(point_row(n, j.i, Xi) - point_row(n, j.j, Xj))
        elif isinstance(j, (Inline, Orientation)):
            pairs = []
            if isinstance(j, Orientation) and j.kind == "fixed":
                pairs = [(eye[0], eye[1]), (eye[1], eye[2]), (eye[2], eye[0])]
            else:
                A = _axis(pts, j.axis)
                B1 = _unit(np.cross(A, eye[j.hint]))
                B2 = np.cross(A, B1)
                if isinstance(j, Inline):
                    X = pts[j.key]
                    rows += [point_row(b, j.i, X) - point_row(b, j.j, X) for b in (B1, B2)]
                    continue
                pairs = [(A, B1), (A, B2)] if j.kind == "revolute" else [(B2, B1)]
            for a, b in pairs:
                c = np.cross(a, b)
                rows.append(turn_row(c, j.i) - turn_row(c, j.j))
        else:
            return None
    for w in model.wheels:
        rows.append(point_row(eye[2], w.carrier, refs[w.carrier]))
    rows.append(point_row(eye[1], model.rack, refs[model.rack]))
    return np.asarray(rows)


def design_conditioning(model: Model, cfg: Section | None = None):
    """``(sigma, body)``: the smallest singular value (m) of the kinematic axle's constraint
    Jacobian at design (:func:`constraint_jacobian` of :func:`kinematic_model`), and the
    body that moves most in its singular vector; ``(None, None)`` where it does not apply."""
    kin = kinematic_model(model, cfg)
    if kin is None:
        return None, None
    G = constraint_jacobian(kin)
    if G is None or G.shape[0] < G.shape[1] or not np.all(np.isfinite(G)):
        return None, None
    _, s, vt = np.linalg.svd(G, full_matrices=False)
    # The motions as small as the smallest (a symmetric axle has one per side).
    near = vt[s <= 1.5 * s[-1] + 1e-12]
    v = np.sqrt(np.sum(near.reshape(near.shape[0], -1, 6) ** 2, axis=(0, 2)))
    moving = [model.body_names[b] for b in np.argsort(-v) if v[b] > 0.3 * v.max()]
    return float(s[-1]), ", ".join(f"'{b}'" for b in moving)


# --------------------------------------------------------------------------- after a load case


@jit
def _element_motion(model: Model, poses):
    """Per step (leading axis of `poses`): the deflections of the bushings (steps, nb, 6;
    m, rad) and the lengths of the stops (steps, ns; m), in the order of ``model.elements``.
    Compiled once per model structure and step count (:func:`_deflections`)."""
    import jax

    from ._model import batch_deflection, extended, line_lengths

    bushings = [e for e in model.elements if isinstance(e, Bushing)]
    stops = [e for e in model.elements if isinstance(e, Stop)]

    def one(p):
        ext = extended(model, p)
        b = batch_deflection(Bushing, model, ext, bushings) if bushings else None
        s = line_lengths(model, ext, stops) if stops else None
        return b, s

    return jax.vmap(one)(poses)


def _deflections(model: Model, poses):
    """Per step: bushing deflections (steps, nb, 6; m, rad) and stop travels (steps, ns; m
    of compression for a bump stop, extension for a rebound stop, from design)."""
    bushings = [e for e in model.elements if isinstance(e, Bushing)]
    stops = [e for e in model.elements if isinstance(e, Stop)]
    b, s = _element_motion(model, poses)
    if s is not None:
        L0 = np.asarray([float(e.L_design) for e in stops])
        sign = np.asarray([1.0 if e.kind == "bump" else -1.0 for e in stops])
        s = sign * (L0 - np.asarray(s))
    return bushings, (None if b is None else np.asarray(b)), stops, s


def _preloaded(model: Model) -> bool:
    """Whether a coil spring carries a load at design (so the wheels carry the axle's
    weight share): a wheel load's sign means something only then."""
    for e in model.elements:
        if isinstance(e, CoilSpring):
            f0 = float(e.curve(0.0)) if e.curve is not None else float(e.preload)
            if f0 > 0.0:
                return True
    return False


def check_results(model: Model, name: str, res) -> None:
    """Warn (:class:`PlausibilityWarning`) on what a converged load case or sweep computed but
    is not physical: a wheel load below zero, bushing deflections beyond the limits or their
    tables, stops past their tables. One warning per element and kind, at its worst step;
    `name` names the sweep (``load case 'NAME'``)."""
    ok = np.asarray(res.converged).reshape(-1)
    if not np.any(ok):
        return
    n = ok.shape[0]

    def at(k):
        return f"{name}, step {k + 1} of {n}"

    # Tyre lift-off.
    if _preloaded(model):
        fz = np.asarray(res.states.vertical_force).reshape(n, -1)
        held = np.asarray(res.states.drivers.force_mode).reshape(n, -1) < 0.5
        for i, w in enumerate(model.wheels):
            v = np.where(ok, fz[:, i], np.inf)
            k = int(np.argmin(v))
            if v[k] < 0.0:
                how = (
                    "the wheel is held at its travel: the tyre would lift off there, the rig "
                    "pulls it down"
                    if held[k, i]
                    else "the load case prescribes it: the tyre would lift off"
                )
                _warn(f"{at(k)}: the {w.side} wheel load is {v[k]:.5g} N, below zero ({how})")
    bushings, d, stops, s = _deflections(model, res.states.poses)
    if d is not None:
        d = d.reshape(n, len(bushings), 6)
        for m, e in enumerate(bushings):
            dm = np.where(ok[:, None], d[:, m], 0.0)
            for a, c in enumerate(e.curves):
                if c is None:
                    continue
                x = np.asarray(c.x)
                out = np.maximum(dm[:, a] - x[-1], x[0] - dm[:, a])
                k = int(np.argmax(out))
                if out[k] > 0.0:
                    unit, f = ("mm", 1e3) if a < 3 else ("deg", 180.0 / math.pi)
                    axis = ("x", "y", "z", "rx", "ry", "rz")[a]
                    _warn(
                        f"{at(k)}: bushing '{e.name}' deflects {dm[k, a] * f:.4g} {unit} in "
                        f"{axis}, beyond its table ({x[0] * f:.4g} .. {x[-1] * f:.4g} {unit}; "
                        "extrapolated linearly)"
                    )
            axes = [a for a in range(3) if e.curves[a] is None]  # (tables: checked above)
            if axes:
                mag = np.linalg.norm(dm[:, axes], axis=1) * 1e3
                k = int(np.argmax(mag))
                if mag[k] > BUSHING_TRAVEL_MM:
                    _warn(
                        f"{at(k)}: bushing '{e.name}' translation {mag[k]:.4g} mm, more than "
                        f"{BUSHING_TRAVEL_MM:g} mm (more than a rubber bushing takes; where the "
                        "axle is out of reach there, --mode kinematic fails)"
                    )
    if s is not None:
        s = s.reshape(n, len(stops))
        for m, e in enumerate(stops):
            if e.curve is None:
                continue
            pen = np.where(ok, s[:, m] - float(e.clearance), -np.inf) * 1e3
            last = float(np.asarray(e.curve.x)[-1]) * 1e3
            k = int(np.argmax(pen))
            if pen[k] > last:
                _warn(
                    f"{at(k)}: {e.kind} stop '{e.name}' is {pen[k]:.4g} mm into its travel, past "
                    f"its table's last point ({last:.4g} mm; extrapolated linearly)"
                )


# --------------------------------------------------------------------------- failures


def stiffest_bushing(model: Model):
    """``(name, rate, unit)`` of the bushing with the largest rate (translational N/m, or
    rotational N*m/rad as :func:`jaxsusp._equilibrium.max_rate` compares them; a table's
    steepest slope), or ``None``. The bushings are what the kinematic axle makes joints of,
    so when it assembles where the elastic axle does not converge, they are the suspects."""
    best = None
    for e in model.elements:
        if not isinstance(e, Bushing):
            continue
        cand = [(float(np.max(np.asarray(e.k))), "N/m")]
        cand += [(float(np.max(np.asarray(e.kt))), "N*m/rad")]
        for a, c in enumerate(e.curves):
            if c is not None:
                r = float(np.max(np.abs(np.diff(np.asarray(c.y)) / np.diff(np.asarray(c.x)))))
                cand.append((r, "N/m" if a < 3 else "N*m/rad"))
        for r, unit in cand:
            if best is None or r > best[1]:
                best = (e.name, r, unit)
    return best


def _kinematic_step(kin: Model, drivers, loads, base, max_steps: int = 64):
    """The step (`drivers`, `loads`, unbatched; `base` the case's base loads) solved with
    the kinematic axle `kin` from design by the continuation's ramps, one solve at a time
    (one compiled solve, no sweep): the last state, converged or the first that failed."""
    import jax.numpy as jnp

    from ._continuation import RAMP_STEPS, _ramped
    from ._equilibrium import _solve_factored, design_state

    rows = [(f, 0) for f in np.linspace(0.0, 1.0, RAMP_STEPS + 1)[1:]]
    rows += [(f, 1) for f in np.linspace(1.0 / 3.0, 1.0, 3)] + [(1.0, 2)]
    st = design_state(kin)
    fb = jnp.zeros(2)
    for f, ph in rows:
        d, lo = _ramped(drivers, loads, base, jnp.asarray(f), ph, fb)
        st, _ = _solve_factored(kin, d, lo, st, None, max_steps)
        if not bool(st.converged):
            break
        if ph == 0:
            fb = st.vertical_force
    return st


def explain_failure(model: Model, drivers, loads, base) -> str | None:
    """For an elastic axle whose step (`drivers`, `loads` of that step, no step axis; `base`
    the case's base loads) did not converge: the same step solved with the kinematic axle,
    and what that says; ``None`` where it does not apply (a kinematic axle)."""
    kin = kinematic_model(model)
    if kin is None or kin is model:
        return None
    from ._equilibrium import diagnose

    st = _kinematic_step(kin, drivers, loads, base)
    if bool(st.converged):
        stiff = stiffest_bushing(model)
        which = (
            f" the stiffest is '{stiff[0]}' ({stiff[1]:.3g} {stiff[2]})"
            if stiff is not None
            else ""
        )
        return (
            "the kinematic axle (every bushing a joint) assembles at this step, so the "
            "geometry is reachable: the elastic solve did not converge there (stiff "
            f"bushings?{which}; soften it, make it rigid = true, or run --mode kinematic)"
        )
    return (
        "the kinematic axle (every bushing a joint) does not assemble at this step either: "
        "the geometry does not assemble here (a link at a dead point or out of reach; "
        + diagnose(kin, st)
        + ")"
    )
