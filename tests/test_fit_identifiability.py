"""``python -m jaxsusp.fit``: what the tests cannot determine is reported as such (its own
file, so that its compilation runs beside test_fit.py's on another worker)."""

from __future__ import annotations

import numpy as np
import pytest

from test_fit import CONFIG, DATA, _fit


@pytest.mark.slow
def test_undetermined_parameters_are_reported(tmp_path):
    """Added to the shipped [fit]: a bushing rate no test loads (a link's torsion about its
    own axis, free at the ball joint) is 'not sensitive'; the hardy disc in series with the
    torsion bar (the tests see only their series rate) makes the pair 'undetermined', with
    their combination reported. Neither gets an interval; the rest stay determined."""
    from jaxsusp._fit import load_fit

    text = CONFIG.read_text() + (
        '\n[[fit.variable]]\nrate = "bushings.upper_front.torsional.z"\nrange = [0.4, 2.5]\n'
        '\n[[fit.variable]]\nrate = "steering.hardy_disc_rate"\nrange = [0.4, 2.5]\n'
    )
    cfg = tmp_path / "extra.toml"
    cfg.write_text(text)
    _, design, kc, problem, settings = load_fit(cfg, DATA)
    st, a = _fit(problem, settings)
    status = dict(zip(a.names, a.status))
    assert status.pop("bushings.upper_front.torsional.z") == "not sensitive"
    assert status.pop("steering.hardy_disc_rate") == "undetermined"
    assert status.pop("steering.torsion_bar_rate") == "undetermined"
    assert all(s == "determined" for s in status.values()), status
    for name in ("bushings.upper_front.torsional.z", "steering.hardy_disc_rate"):
        assert not np.isfinite(a.se[a.names.index(name)])
    assert len(a.undetermined) == 1
    ratio, combo = a.undetermined[0]
    assert ratio < 1e-8
    assert {n for _, n in combo} == {"steering.hardy_disc_rate", "steering.torsion_bar_rate"}
    # Series springs: d(1/k1 + 1/k2) = 0, i.e. dln k1 / dln k2 = -(1/k2) / (1/k1) = -k1 / k2
    # at the fit's values (rates as log).
    c = dict((n, v) for v, n in combo)
    k_h = a.x[a.names.index("steering.hardy_disc_rate")]
    k_t = a.x[a.names.index("steering.torsion_bar_rate")]
    assert c["steering.hardy_disc_rate"] == 1.0
    np.testing.assert_allclose(c["steering.torsion_bar_rate"], -k_t / k_h, rtol=1e-3)
