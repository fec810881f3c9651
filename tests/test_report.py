"""The sweep's report.html in a real browser: headless Chromium loads it from disk with the
network disabled, its JavaScript raises no error and every figure renders, and a screenshot
shows the 3D view (WebGL drew its scene) and the curves (checked by pixel statistics).

Chromium comes from the Debian package (``.ci/run`` installs it when missing); without it the
browser tests are skipped with a message saying so.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DW = ROOT / "configs" / "double_wishbone.toml"
BROWSER = shutil.which("chromium") or shutil.which("chromium-browser")
NO_BROWSER = (
    "no Chromium on this machine: install it (apt-get install chromium; .ci/run does) to run "
    "the report's browser test"
)
FLAGS = [
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",  # WebGL in software: the 3D view
    "--use-angle=swiftshader",
    "--host-resolver-rules=MAP * ~NOTFOUND",  # no network
    "--virtual-time-budget=20000",
]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    pytest.importorskip(
        "plotly", reason="the report needs plotly (a dependency: pip install plotly)"
    )
    from jaxsusp.cli.sweep import main

    out = tmp_path_factory.mktemp("sweep")
    argv = [str(DW), "--mode", "kinematic", "--steps", "5", "--out", str(out)]
    assert main([*argv, "--loadcase", "parallel_travel", "steering"]) == 0
    return out / "report.html"


@pytest.mark.slow
def test_report_is_self_contained(report):
    text = report.read_text()
    # plotly.js is embedded: no script, style or image is fetched from anywhere.
    assert "<script src=" not in text
    assert not re.search(r"<(script|link|img)[^>]+(src|href)=\"https?:", text)
    assert "plotly.js v" in text or "plotly.js" in text
    assert text.count('class="plotly-graph-div"') == 4  # 3D view and curves per case
    # (plotly's JSON writes "/" as "\/")
    assert "steer axis" in text and "toe neutral points" in text and "kinematic axis" in text
    assert "parallel_travel" in text and "steering" in text


def _chromium(*args, timeout=120):
    return subprocess.run([BROWSER, *FLAGS, *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.slow
@pytest.mark.skipif(BROWSER is None, reason=NO_BROWSER)
def test_report_loads_in_chromium_without_errors(report):
    r = _chromium("--dump-dom", report.as_uri())
    body = re.search(r"<body[^>]*>", r.stdout)
    assert body, r.stderr[-2000:]
    tag = body.group(0)
    assert 'data-ready="1"' in tag, tag  # every figure rendered
    assert 'data-js-errors=""' in tag, tag  # and no JavaScript error


@pytest.mark.slow
@pytest.mark.skipif(BROWSER is None, reason=NO_BROWSER)
def test_report_screenshot_shows_the_3d_view_and_curves(report, tmp_path):
    from PIL import Image

    shot = tmp_path / "shot.png"
    r = _chromium("--window-size=1400,2200", f"--screenshot={shot}", report.as_uri())
    assert shot.is_file(), r.stderr[-2000:]
    img = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    # The 3D scene: plotly's scene background (#E5ECF6) is drawn by WebGL; a failed WebGL
    # context leaves a message and no scene.
    scene = np.all(np.abs(img - np.array([229, 236, 246])) <= 3, axis=-1)
    assert scene.mean() > 0.03, scene.mean()
    # Lines of both: the bodies and the left-wheel curves (#1f77b4), the right wheel (#d62728).
    for rgb in ((31, 119, 180), (214, 39, 40)):
        hits = np.all(np.abs(img - np.array(rgb)) <= 12, axis=-1)
        assert hits.sum() > 300, (rgb, hits.sum())
    # Not blank: many colours and a good share of non-white pixels.
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 200
    assert np.mean(np.any(img < 240, axis=-1)) > 0.05
