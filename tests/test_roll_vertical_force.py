"""Adams/Car's "roll & vertical force" analysis: the axle rolled, the total vertical force
held (jaxsusp.run's outer iteration on the common wheel height), and its derivatives."""

import equinox as eqx
import jax
import numpy as np
import pytest

import jaxsusp
from conftest import CONFIGS

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def model():
    return jaxsusp.load(CONFIGS / "double_wishbone.toml")


CASE = jaxsusp.loadcase("roll", "roll_vertical_force", -4.0, 4.0, 9)


def test_roll_at_held_total_vertical_force(model):
    res = jaxsusp.run(model, CASE)
    F = np.asarray(res.states.vertical_force).sum(-1)
    # The base point's total (no roll): the design's wheel loads.
    base = np.asarray(jaxsusp.solve(model).vertical_force).sum()
    np.testing.assert_allclose(F, base, atol=1e-6)
    zl = np.asarray(res.values["left"]["wheel_travel_mm"])
    zr = np.asarray(res.values["right"]["wheel_travel_mm"])
    t = abs(float(model.points["R.wheel_center"][1] - model.points["L.wheel_center"][1]))
    np.testing.assert_allclose((zl - zr) * 1e-3 / t, np.tan(np.radians(CASE.values)), atol=1e-12)
    # Not an opposite travel: the body settles as the springs' and stops' forces change.
    assert np.max(np.abs(zl + zr)) > 0.1
    # The roll coefficients are those of each step (tangents), as in any case.
    rs = np.asarray(res.values["left"]["roll_steer_deg_per_deg"])
    assert np.all(np.isfinite(rs)) and np.ptp(rs) > 1e-3
    # Roll caster: the slope of the caster over the roll angle along the steps (1 deg apart,
    # second order), against the parabola through the three middle steps.
    rc = np.asarray(res.values["left"]["roll_caster_deg_per_deg"])
    assert np.all(np.isfinite(rc))
    phi = np.degrees(np.arctan((zl - zr) * 1e-3 / t))
    c = np.asarray(res.values["left"]["caster_deg"])
    p = np.polyfit(phi[3:6], c[3:6], 2)
    assert rc[4] == pytest.approx(np.polyval(np.polyder(p), phi[4]), rel=1e-8)
    assert np.all(np.isnan(np.asarray(res.values["left"]["bump_caster_deg_per_mm"])))


def test_roll_caster_at_every_step_while_the_body_settles(model):
    """Every step of a roll & vertical force case is a roll, also where the common height
    moves so much that the driven increments are not opposite (the springs' and stops'
    forces change): with the springs at 0.15 of their rate (the same program as CASE), the
    increments are opposite only to 7 % at the ends, where the classification by the
    increments (opposite to within 5 %, as for a sweep of driven heights) left 4 of the 9
    steps without a roll caster. Against the slope of the parabola through three steps."""
    soft = model
    for i, e in enumerate(model.elements):
        if e.name.endswith(".spring"):
            soft = eqx.tree_at(lambda m, i=i: m.elements[i].rate, soft, 0.15 * e.rate)
    res = jaxsusp.run(soft, CASE)
    zl = np.asarray(res.values["left"]["wheel_travel_mm"])
    zr = np.asarray(res.values["right"]["wheel_travel_mm"])
    dl, dr = np.diff(zl), np.diff(zr)
    assert np.max(np.abs(dl + dr) / np.abs(dl - dr)) > 0.06  # not an opposite travel
    t = abs(float(model.points["R.wheel_center"][1] - model.points["L.wheel_center"][1]))
    phi = np.degrees(np.arctan((zl - zr) * 1e-3 / t))
    for side, sign in (("left", 1.0), ("right", -1.0)):
        rc = np.asarray(res.values[side]["roll_caster_deg_per_deg"])
        assert np.all(np.isfinite(rc)), side
        c = np.asarray(res.values[side]["caster_deg"])
        for k, (a, b) in ((0, (0, 3)), (1, (0, 3)), (8, (6, 9))):  # one-sided, central
            p = np.polyfit(sign * phi[a:b], c[a:b], 2)
            assert rc[k] == pytest.approx(np.polyval(np.polyder(p), sign * phi[k]), rel=1e-7)


def test_roll_derivative_is_the_implicit_one(model):
    # The toe at the largest roll as a function of the spring rate: forward-mode derivative
    # (through the final Newton step on the wheel heights) against central differences.
    def spring_rate(m, k):
        names = [i for i, e in enumerate(m.elements) if e.name.endswith(".spring")]
        for i in names:
            m = eqx.tree_at(lambda mm, i=i: mm.elements[i].rate, m, k)
        return m

    k0 = float(model.elements[[e.name for e in model.elements].index("L.spring")].rate)

    def toe(k):
        res = jaxsusp.run(spring_rate(model, k), CASE, throw=False)
        return res.values["left"]["toe_deg"][-1]

    _, d = jax.jvp(toe, (jax.numpy.asarray(k0),), (jax.numpy.asarray(1.0),))
    h = 1e-3 * k0
    # The rates as arrays, not Python floats: a float in a model is a static value to jit, so
    # each would compile the sweep anew; as arrays (weakly typed, which the sweep makes
    # float64 like the loaded model's) both share the compilation of the test above.
    at = lambda k: jax.numpy.asarray(k)  # noqa: E731
    fd = (float(toe(at(k0 + h))) - float(toe(at(k0 - h)))) / (2 * h)
    assert float(d) == pytest.approx(fd, rel=1e-5)
    assert abs(fd) * k0 > 1e-4  # the toe at 4 deg of roll depends on the spring rate


_TRACED = []  # the functions JAX traces, while a test listens (traced_kernel)


def _on_trace(event, duration, **kw):
    if event == "/jax/core/compile/jaxpr_trace_duration" and _TRACED and _TRACED[0] == "on":
        _TRACED.append(kw.get("fun_name"))


jax.monitoring.register_event_duration_secs_listener(_on_trace)


def traced_kernel(fn):
    """``fn()``'s result, and whether the sweep kernel was traced (so compiled) while it ran."""
    _TRACED[:] = ["on"]
    try:
        out = fn()
    finally:
        traced, _TRACED[:] = _TRACED[1:], []
    return out, "_kernel" in " ".join(str(t) for t in traced)


def test_roll_in_pieces_is_the_sweep_commands_one_compilation(model):
    """With ``chunk`` (what the sweep command passes) the roll case's sweeps run in pieces of
    that many steps, padded: the program every other load case of the command runs, traced
    and compiled once (the roll case's own step count, its steps plus the base point, is not
    traced). The result equals the unpieced one to the solver's tolerance: here the roll
    case at every other step of CASE (2 deg apart) against CASE."""
    travel = jaxsusp.loadcase("t", "parallel_travel", -50.0, 50.0, 21)
    jaxsusp.run(model, travel, chunk=21)  # the 21-step piece, compiled here if not yet
    coarse = jaxsusp.loadcase("roll", "roll_vertical_force", -4.0, 4.0, 5)
    pieces, traced = traced_kernel(lambda: jaxsusp.run(model, coarse, chunk=21))
    assert not traced
    whole = jaxsusp.run(model, CASE)
    slopes = ("roll_caster_deg_per_deg", "bump_caster_deg_per_mm")  # other stencils
    for group in ("left", "right", "axle"):
        for key, v in whole.values[group].items():
            if key not in slopes:
                np.testing.assert_allclose(
                    np.asarray(pieces.values[group][key]),
                    np.asarray(v)[::2],
                    rtol=1e-8,
                    atol=1e-8,
                    err_msg=f"{group}.{key}",
                )
    np.testing.assert_allclose(
        np.asarray(pieces.C), np.asarray(whole.C)[::2], rtol=1e-8, atol=1e-14
    )


def test_a_weakly_typed_leaf_shares_the_compilation(model):
    """A rate replaced by ``jnp.asarray(k)`` (weakly typed) is a float64 like the loaded
    model's by the time the sweep is compiled: no new trace, the same result."""
    base = jaxsusp.run(model, CASE)  # compiled by the first test, or here
    k = float(model.element("L.spring").rate)
    weak = eqx.tree_at(lambda m: m.element("L.spring").rate, model, jax.numpy.asarray(k))
    assert jax.typeof(weak.element("L.spring").rate).weak_type
    res, traced = traced_kernel(lambda: jaxsusp.run(weak, CASE))
    assert not traced
    np.testing.assert_array_equal(np.asarray(res.C), np.asarray(base.C))
