"""Public API behaviour: tyre rate, vmap/jit of solve + characteristics, failure flags."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxsusp
from conftest import CONFIGS

# Compiles sweeps of whole axles: not in the fast subset (pytest -m 'not slow').
pytestmark = pytest.mark.slow

DW = (CONFIGS / "double_wishbone.toml").read_text()
K_TYRE = 250.0  # N/mm


@pytest.fixture(scope="module")
def tyred(tmp_path_factory):
    p = tmp_path_factory.mktemp("cfg") / "dw_tyre.toml"
    p.write_text(DW.replace("[wheel]\n", f"[wheel]\ntyre_vertical_rate = {K_TYRE}\n", 1))
    return jaxsusp.load(p)


def test_tyre_rate_gives_series_ride_rate(tyred):
    # With a tyre the driver moves the pad; the tyre force is k_t times its deflection, the
    # loaded radius shrinks by that deflection, and the ride rate is the series combination
    # of the wheel rate and the tyre rate.
    h = 0.5
    s0 = jaxsusp.solve(tyred, (10.0, 10.0))
    cv = jaxsusp.characteristics(tyred, s0)["left"]
    F = float(s0.vertical_force[0])
    defl = 10.0 - float(cv["wheel_travel_mm"])  # pad travel minus wheel-centre travel
    assert F == pytest.approx(K_TYRE * defl, rel=1e-9)
    assert float(cv["loaded_radius_mm"]) == pytest.approx(313.6 - defl, rel=1e-12)
    up = jaxsusp.solve(tyred, (10.0 + h, 10.0 + h), init=s0)
    dn = jaxsusp.solve(tyred, (10.0 - h, 10.0 - h), init=s0)
    ride = float(up.vertical_force[0] - dn.vertical_force[0]) / (2 * h)
    # Wheel rate at the same wheel-centre height, with the wheel centre driven directly.
    rigid = jaxsusp.load(CONFIGS / "double_wishbone.toml")
    z = float(cv["wheel_travel_mm"])
    a = jaxsusp.solve(rigid, (z + h, z + h))
    b = jaxsusp.solve(rigid, (z - h, z - h))
    wheel = float(a.vertical_force[0] - b.vertical_force[0]) / (2 * h)
    assert ride == pytest.approx(wheel * K_TYRE / (wheel + K_TYRE), rel=1e-4)


def test_vmap_and_jit_match_single_solves():
    model = jaxsusp.load(CONFIGS / "macpherson.toml")
    travels = jnp.array([-20.0, 0.0, 35.0])

    @jax.jit
    def r_k(t):
        st = jaxsusp.solve(model, jnp.stack([t, t]), 5.0, throw=False)
        return jaxsusp.characteristics(model, st)["left"]["r_k_mm"], st.converged

    batched, ok = jax.vmap(r_k)(travels)
    assert bool(jnp.all(ok))
    single = [
        float(jaxsusp.characteristics(model, jaxsusp.solve(model, (t, t), 5.0))["left"]["r_k_mm"])
        for t in travels
    ]
    np.testing.assert_allclose(np.asarray(batched), single, rtol=1e-10)


def test_failure_is_a_flag_not_a_nan():
    model = jaxsusp.load(CONFIGS / "macpherson.toml", mode="kinematic")
    st = jaxsusp.solve(model, (400.0, 400.0), throw=False, max_steps=8)
    assert not bool(st.converged)
    with pytest.raises(jaxsusp.EquilibriumError, match="did not converge at wheel travel"):
        jaxsusp.solve(model, (400.0, 400.0), max_steps=8)
    assert eqx.is_array(st.residual)
