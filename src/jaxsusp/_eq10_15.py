"""The paper's eq. 10 and 15 along a one-sided force sweep, beside the simulation.

Eq. 10 predicts the rack force from the kinematic steering axis' lever arm and the steering
ratio (``r_k / i_steer``), eq. 15 the toe (rotation about z) from the elastic axis' lever arm
and the toe compliance (``r_e * c6,6``); :func:`eq10_15` integrates both along a sweep and puts
the simulated rack force and wheel rotation beside them. The check of the paper's section 4.
"""

from __future__ import annotations

import math

import jax
import numpy as np

from ._continuation import SweepResult, run
from ._loadcases import LoadCase
from ._model import Model
from ._rotation import log_so3

VALIDATED = ("braking", "lateral", "vertical_force")


def eq10_15(model: Model, case: LoadCase, res: SweepResult | None = None, **kw) -> dict:
    """The paper's eq. 10 and 15 along a one-sided force sweep, beside the simulation.

    - rack force: ``dF_rack = int lever_k / i_steer dF`` with the characteristic values of a
      companion sweep with the **rack held** (at the rack travel of the case's first step),
      against that sweep's simulated rack force: the force the tie rods put on the held rack
      (+y; for a right-side case mirrored to left-wheel conventions);
    - toe: ``d r_z = int lever_e * c6,6 dF`` along the case itself (steering held as the case
      says), against the simulated rotation of the wheel about z from the first step (the
      z component of the rotation vector of ``R_k R_1^T``; the static toe is left out, as in
      the paper). The toe angle proper (heading of the spin axis) is returned beside it: with
      camber, the brake wind-up rotation about y also turns the spin axis's heading, so toe
      and ``r_z`` part by a few per cent under large braking forces.

    ``lever`` is ``r_k`` / ``r_e`` for braking, ``n_k`` / ``n_e`` for lateral force and
    ``-p_k`` / ``-p_e`` for vertical force. Integrals by the trapezoid rule over the steps.

    **Returns:** dict of ``(n,)`` arrays: ``force_N`` (the swept input, in the loaded side's
    frame), ``rack_force_eq10_N``, ``rack_force_sim_N``, ``rz_change_eq15_deg``,
    ``rz_change_sim_deg`` (rotations about +z in the loaded side's frame), ``toe_change_sim_deg``
    (+ toe-in) and ``rack_held`` (the companion :class:`SweepResult`). An unsteered axle (no
    rack, :attr:`jaxsusp.Model.steered`) has eq. 15 alone: the rack-force entries and
    ``rack_held`` are absent.
    """
    if case.type not in VALIDATED or case.side not in ("left", "right"):
        raise ValueError(
            f"load case '{case.name}': eq. 10/15 apply to one-sided braking, lateral or "
            "vertical force sweeps"
        )
    if res is None:
        res = run(model, case, **kw)
    side = case.side
    mirror = 1.0 if side == "left" else -1.0
    F = np.asarray(case.values, float) * (mirror if case.type == "lateral" else 1.0)
    if not model.steered:
        return _eq15(model, case, res, F)
    u0 = float(np.asarray(res.values["rack"]["rack_travel_mm"])[0])
    held = run(
        model, case.replace(name=case.name + " (rack held)", steering="rack", steer=u0), **kw
    )
    lever = {
        "braking": ("r_k_mm", "r_e_mm"),
        "lateral": ("n_k_mm", "n_e_mm"),
        "vertical_force": ("p_k_mm", "p_e_mm"),
    }[case.type]
    sgn = -1.0 if case.type == "vertical_force" else 1.0
    vk = {k: np.asarray(v) for k, v in held.values[side].items()}
    # r_k / i_steer: mm / (mm/rad), so the product with dF is N.
    gk = sgn * vk[lever[0]] / (vk["i_steer_mm_per_deg"] * 180.0 / math.pi)
    f_sim = -np.asarray(held.values["rack"]["rack_force_N"]) * mirror
    return {
        "force_N": F,
        "rack_force_eq10_N": _cumtrapz(gk, F),
        "rack_force_sim_N": f_sim - f_sim[0],
        **{k: v for k, v in _eq15(model, case, res, F).items() if k != "force_N"},
        "rack_held": held,
    }


def _eq15(model: Model, case: LoadCase, res: SweepResult, F) -> dict:
    """Eq. 15 along the case beside the simulated rotation about z (see :func:`eq10_15`);
    all an unsteered axle has (no rack, so no eq. 10)."""
    side = case.side
    mirror = 1.0 if side == "left" else -1.0
    lever = {"braking": "r_e_mm", "lateral": "n_e_mm", "vertical_force": "p_e_mm"}[case.type]
    sgn = -1.0 if case.type == "vertical_force" else 1.0
    ve = {k: np.asarray(v) for k, v in res.values[side].items()}
    ge = sgn * ve[lever] * ve["c66_deg_per_kNm"] * 1e-6  # deg per N
    rz = np.asarray(wheel_rotation(model, res, side)[:, 2]) * mirror * 180.0 / math.pi
    toe = ve["toe_deg"]
    return {
        "force_N": F,
        "rz_change_eq15_deg": _cumtrapz(ge, F),
        "rz_change_sim_deg": rz,
        "toe_change_sim_deg": toe - toe[0],
    }


def wheel_rotation(model: Model, res: SweepResult, side: str):
    """Rotation vector (rad, global axes) of a wheel carrier relative to the first step."""
    Rk = res.states.poses.R[:, model.wheels[0 if side == "left" else 1].carrier]
    return jax.vmap(lambda R: log_so3(R @ Rk[0].T))(Rk)


def _cumtrapz(y, x):
    out = np.zeros_like(np.asarray(x, float))
    out[1:] = np.cumsum(0.5 * (y[1:] + y[:-1]) * np.diff(x))
    return out
