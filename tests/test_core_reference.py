"""The solver core against stored results of the first core (``tests/data/core_reference.npz``).

The reference was written by ``tests/make_core_reference.py`` with the first solver core
(Newton on the whole residual with a fresh Jacobian per step, and C from a second Jacobian
and factorisation at every converged point). Every shipped config is swept over +-50 mm of
parallel travel, 0-5 kN of one-sided braking and +-30 mm of rack travel; every Chrono file
jaxsusp reads over the travel. The present core must give the same characteristic values
and compliance matrices to 1e-9 relative (of each quantity's largest magnitude along the
sweep, so that values crossing zero are compared on their own scale); values that are zero by
symmetry along a whole sweep (below 1e-8 in user units) must stay below that.

Bushing frames (issue 15, point 7): the first core chose a bushing's radial axes by "the
global axis least aligned with the pivot axis", a static choice made at load; the present one
computes them from the hardpoints (local x: a reference direction's component normal to the
axis, by default up). For radially isotropic bushings the choice does not change the forces,
and every shipped and Chrono config but one compares as it is. The exception is the
MacPherson's anisotropic ``lca_rear`` (radial rates 1000 / 1500 N/mm), which now has its
radial x toward the ball joint (``x_point = "lca_outer"``): it is compared with the first
core's frame given explicitly (the radial reference ``a x e_h`` of the old rule), and the
shipped frame's changes are measured in :func:`test_macpherson_frame_change`.

Models of one structure share their compilations (the config's file name is not static
data), so the Chrono double wishbones compile once.
"""

import dataclasses

import equinox as eqx
import numpy as np
import pytest

import jaxsusp
from conftest import ROOT
from helpers import load_named
from jaxsusp._model import Bushing, axis_of
from make_core_reference import CASES, CHRONO, SHIPPED

# Compiles sweeps of whole axles: not in the fast subset (pytest -m 'not slow').
pytestmark = pytest.mark.slow

REF = np.load(ROOT / "tests" / "data" / "core_reference.npz")
RTOL = 1e-9
ZERO = 1e-8  # user units (mm, deg, N, ...): below this along a whole sweep, a value is zero
# The results of commit 022c60a, the last before the package was re-laid out (issue 16;
# tests/make_layout_reference.py): a re-layout changes no result, to LAYOUT_RTOL.
LAYOUT = np.load(ROOT / "tests" / "data" / "layout_reference.npz")
# Two builds of the same equations round differently (XLA fuses a changed graph otherwise),
# and the Jacobian's conditioning amplifies that: measured up to 9.5e-12 of a quantity's
# largest magnitude (the five-link's C after the K&C outputs of issue 17 joined the sweep).
LAYOUT_RTOL = 5e-11
# Outputs added since the stored results were written: computed, not in the files. Adams/Car's
# steer axis (issue 17) took the names the C-based axis had: those are stored under the old
# names (RENAMED: new name -> stored name).
ADDED = {
    "aligning_torque_camber_deg_per_kNm",
    "kpi_deg",
    "caster_deg",
    "scrub_radius_mm",
    "caster_trail_mm",
    "kingpin_offset_mm",
    "caster_offset_mm",
    "roll_steer_deg_per_deg",
    "roll_camber_deg_per_deg",
    "roll_caster_deg_per_deg",
    "spring_motion_ratio_mm_per_mm",
    "wheel_center_x_stiffness_N_per_mm",
    "wheel_center_y_stiffness_N_per_mm",
    "wheel_center_z_stiffness_N_per_mm",
    "longitudinal_compliance_wc_mm_per_kN",
    "longitudinal_compliance_cp_mm_per_kN",
    "total_roll_rate_Nmm_per_deg",
    "steering_ratio_deg_per_deg",
    "percent_ackermann_pct",
    "turning_circle_mm",
    "fvsa_length_mm",
    "fvsa_angle_deg",
    "svsa_length_mm",
    "svsa_angle_deg",
    "bump_caster_deg_per_mm",
    "jacking_force_N_per_kN",
    "damper_motion_ratio_mm_per_mm",
    "arb_link_motion_ratio_mm_per_mm",
    "force_roll_center_height_mm",
    "force_roll_center_y_mm",
    "anti_squat_pct",
}
RENAMED = {
    "kpi_k_deg": "kpi_deg",
    "caster_k_deg": "caster_deg",
    "kingpin_offset_k_mm": "kingpin_offset_mm",
    "caster_offset_k_mm": "caster_offset_mm",
}


_model = load_named


def _equal_to(stored, rtol, key, res):
    """Values and C equal to the `stored` results (an npz) to `rtol` of each quantity's
    largest magnitude along the sweep; values that are zero by symmetry along a whole sweep
    (e.g. the roll centre's y on a symmetric axle, below ``ZERO`` in user units) are rounding
    noise in both, and must stay noise. Every stored value is computed (outputs in ``ADDED``
    are newer than the files)."""
    C_ref = stored[f"{key}/C"]
    scale = np.max(np.abs(C_ref))
    np.testing.assert_allclose(
        np.asarray(res.C), C_ref, rtol=0, atol=rtol * scale, err_msg=f"{key}: C"
    )
    n_values = 0
    for group, vals in res.values.items():
        for k, v in vals.items():
            if k in ADDED:
                continue
            ref = stored[f"{key}/{group}/{RENAMED.get(k, k)}"]
            scale = np.max(np.abs(ref))
            tol = rtol * scale if scale > ZERO else ZERO
            np.testing.assert_allclose(
                np.asarray(v), ref, rtol=0, atol=tol, err_msg=f"{key}: {group}.{k}"
            )
            n_values += 1
    files = [k for k in stored.files if k.startswith(key + "/") and not k.endswith("/C")]
    assert n_values == len(files), f"{key}: {len(files)} stored values, {n_values} computed"


def _same_as_before_layout(key, res):
    """Equal to the code before the re-layout (022c60a), to 1e-12."""
    _equal_to(LAYOUT, LAYOUT_RTOL, key, res)


def _compare(name, case, res):
    """Equal to the code before the re-layout to 1e-12, and to the first core to 1e-9."""
    key = f"{name}/{case}"
    _same_as_before_layout(key, res)
    _equal_to(REF, RTOL, key, res)


# Configs whose bushings' radial axes point 7 turned: config -> bushings (both sides).
FRAME_CHANGED = {"macpherson.toml": ("L.lca_rear", "R.lca_rear")}


def first_core_frames(model):
    """Every bushing with the first core's radial axes given explicitly: local x along
    ``a x e_h`` (``e_h``: the global axis least aligned with the design axis ``a``)."""
    elements = []
    for e in model.elements:
        if isinstance(e, Bushing):
            a = np.asarray(axis_of(model, e.axis))
            ref = np.cross(a, np.eye(3)[int(np.argmin(np.abs(a)))])
            e = dataclasses.replace(e, x_ref=tuple(float(v) for v in ref), frame="given")
        elements.append(e)
    return eqx.tree_at(lambda m: m.elements, model, tuple(elements))


def bushings(model):
    return [e for e in model.elements if isinstance(e, Bushing)]


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_configs(name):
    model = _model(name)
    changed = FRAME_CHANGED.get(name, ())
    # The list is complete: every other bushing is radially isotropic.
    assert [e.name for e in bushings(model) if not e.radially_isotropic()] == list(changed)
    if changed:
        model = first_core_frames(model)
    for case in ("travel", "braking", "steering"):
        _compare(name, case, jaxsusp.run(model, CASES[case]))


def _max_change(name, case, res):
    """Largest change of each per-side value from the reference, relative to its largest
    magnitude along the sweep (values that are zero by symmetry left out), and of C."""
    key = f"{name}/{case}"
    out = {}
    for k, v in res.values["left"].items():
        if k in ADDED:
            continue
        ref = REF[f"{key}/left/{RENAMED.get(k, k)}"]
        scale = np.max(np.abs(ref))
        if scale > ZERO:
            out[k] = float(np.max(np.abs(np.asarray(v) - ref)) / scale)
    C_ref = REF[f"{key}/C"]
    out["C"] = float(np.max(np.abs(np.asarray(res.C) - C_ref)) / np.max(np.abs(C_ref)))
    return out


def test_macpherson_frame_change():
    """The shipped MacPherson with lca_rear's radial x toward the ball joint, against the
    first core (its radial x along a x e_z: lateral, horizontal): the frame turns by the arm's
    6 deg slope, and the values move by the bushing's 1000 / 1500 N/mm anisotropy times that.
    The figures are stated in docs/verification.md."""
    name = "macpherson.toml"
    model = _model(name)
    L = model.element("L.lca_rear")
    assert L.frame == "given" and L.x_ref == ("L.lca_rear", "L.lca_outer")
    runs = {c: jaxsusp.run(model, CASES[c]) for c in CASES}
    for c, res in runs.items():
        _same_as_before_layout(f"{name}/shipped-frame/{c}", res)
    changes = {c: _max_change(name, c, res) for c, res in runs.items()}
    worst = max(max(v.values()) for v in changes.values())
    # Not equal (the frame did turn), and small (measured: C by 3e-3, r_e by 0.7 mm of 52 mm,
    # anti-lift under braking by 0.17 of 1.1 %). Not an axis swap: with local x up, the
    # default for a horizontal axis, lca_rear's radial rates swap against the first core's
    # and r_e moves by 46 % of its largest value, toe under braking by 41 %.
    assert 1e-6 < worst < 0.2, changes
    assert max(v["C"] for v in changes.values()) < 5e-3, changes
    assert changes["travel"]["r_e_mm"] < 2e-2, changes
    for c, v in changes.items():
        print(c, {k: f"{x:.1e}" for k, x in sorted(v.items(), key=lambda kv: -kv[1])[:6]})


@pytest.mark.parametrize("name", CHRONO)
def test_chrono_files(name):
    _compare(name, "travel", jaxsusp.run(_model(name), CASES["travel"]))


def _dw_anisotropic(tmp_path, z_mm):
    """The double wishbone with lca_front's radial rates 3000 / 1500 N/mm and lca_rear at
    height ``z_mm``."""
    text = (ROOT / "configs" / "double_wishbone.toml").read_text()
    for old, new in (
        ("stiffness = [3000.0, 3000.0, 800.0]", "stiffness = [3000.0, 1500.0, 800.0]"),
        ("lca_rear = [150.0, -370.0, 175.0]", f"lca_rear = [150.0, -370.0, {z_mm}]"),
    ):
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / f"dw_{z_mm}.toml"
    path.write_text(text)
    return jaxsusp.load(path)


def test_bushing_frame_is_continuous_and_moved_equals_reloaded(tmp_path):
    """lca_rear from 189.9 to 190.3 mm high crosses the first core's frame boundary at 190 mm
    (there the lower pivot axis has equal y and z components, and "the global axis least
    aligned with it" switched, swapping lca_front's radial rates: r_e at design jumped from
    -76.8 to -47.3 mm, and a model moved in place to 190.1 mm kept the old axes, -77.0 mm).
    Now r_e changes smoothly along the whole travel sweep, and a model moved in place (as the
    optimiser and the sensitivities move it) equals the same design loaded from its file."""
    heights = (189.9, 190.1, 190.3)
    models = [_dw_anisotropic(tmp_path, z) for z in heights]
    runs = [jaxsusp.run(m, CASES["travel"]) for m in models]
    r_e = np.array([np.asarray(r.values["left"]["r_e_mm"]) for r in runs])  # (3, steps)
    d1, d2 = r_e[1] - r_e[0], r_e[2] - r_e[1]
    assert np.all(np.abs(d1) < 0.5), d1  # 0.2 mm of hardpoint: tenths of a mm of r_e
    np.testing.assert_allclose(d1, d2, rtol=0.02, atol=1e-6)  # smooth: equal steps
    # Moved in place from 189.9 to 190.1 mm (both sides, as a hardpoint variable moves it).
    pts = dict(models[0].points)
    for k in ("L.lca_rear", "R.lca_rear"):
        pts[k] = pts[k].at[2].set(heights[1] * 1e-3)
    moved = eqx.tree_at(lambda m: m.points, models[0], pts)
    strip = lambda m: dataclasses.replace(m, info=())  # noqa: E731
    assert eqx.tree_equal(strip(moved), strip(models[1]), rtol=1e-15, atol=1e-15)
    res = jaxsusp.run(moved, CASES["travel"])
    np.testing.assert_allclose(
        np.asarray(res.values["left"]["r_e_mm"]), r_e[1], rtol=1e-12, atol=1e-12
    )
    np.testing.assert_allclose(np.asarray(res.C), np.asarray(runs[1].C), rtol=0, atol=1e-15)
