"""The viewer's difference mode, histogram and worst pixels (issue 21, scope 5), driven in headless
Chromium on two known images (no report needed: the viewer's own files, written by
comparison.figures.viewer_files, on a page of comparison.site.viewer_block):

- |A - B| of the luminance in false colour: its percentiles and worst pixels as NumPy computes
  them from the same float32 values, the canvas colour of a pixel as the colour map gives it;
- the signed mode's diverging colours; a click on a worst pixel zooms there;
- the canvases in the images' aspect (40 x 20), and a block without the difference controls (the
  public functions other pages use) still working.
"""

from __future__ import annotations

import html
import json
import re
import subprocess

import numpy as np
import pytest
from support.browser import CHROMIUM

from comparison.figures.viewer_files import write_viewer_files
from comparison.site.viewer_block import viewer_script, viewer_section

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Chromium not installed (apt-get install chromium)")

W, H = 40, 20
VIRIDIS = [(68, 1, 84), (59, 82, 139), (33, 145, 140), (94, 201, 98), (253, 231, 37)]
Y = np.array([0.2126, 0.7152, 0.0722])

DRIVE = """<script>
window.addEventListener('load', function () { setTimeout(function () {
  var roots = document.querySelectorAll('.viewer'), v = roots[0], out = {};
  function pick(c, x, y) { var d = c.getContext('2d').getImageData(x, y, 1, 1).data; return [d[0], d[1], d[2]]; }
  var c = v.querySelector('canvas.compare'), s = c.width / %(W)d;
  out.canvas = [c.width, c.height];
  out.tile = [v.querySelector('canvas.tile').width, v.querySelector('canvas.tile').height];
  var mode = v.querySelector('select.mode');
  mode.value = 'diff'; mode.dispatchEvent(new Event('change'));
  out.mode = v.getAttribute('data-mode');
  out.percentiles = JSON.parse(v.getAttribute('data-percentiles'));
  out.worst = JSON.parse(v.getAttribute('data-worst'));
  out.diff_pixel = pick(c, Math.floor((%(PX)d + 0.5) * s), Math.floor((%(PY)d + 0.5) * s));
  out.shown = v.getAttribute('data-shown');
  mode.value = 'signed'; mode.dispatchEvent(new Event('change'));
  out.signed_pixel = pick(c, Math.floor((%(PX)d + 0.5) * s), Math.floor((%(PY)d + 0.5) * s));
  v.querySelectorAll('table.worst tr')[1].dispatchEvent(new MouseEvent('click', {bubbles: true}));
  out.zoom = v.getAttribute('data-zoom');
  out.pan = v.getAttribute('data-pan');
  var plain = roots[1];
  out.plain = {ready: plain.getAttribute('data-ready'), shown: plain.getAttribute('data-shown'),
               mode: plain.querySelector('select.mode') === null};
  document.body.setAttribute('data-drive', JSON.stringify(out));
}, 100); });
</script>"""

PX, PY = 7, 13


def _images() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(3)
    a = rng.uniform(0.05, 0.8, (H, W, 3)).astype(np.float32)
    b = a + rng.uniform(-0.02, 0.02, (H, W, 3)).astype(np.float32)  # every pixel a distinct error
    b[PY, PX] = a[PY, PX] + np.float32(0.25)  # B brighter here: A - B < 0 (blue in the signed mode)
    b[2, 30] = a[2, 30] + np.float32(0.6)  # the worst pixel
    b[10:14, 20:24] += np.float32(0.05)
    return a, b


@pytest.fixture(scope="module")
def driven(tmp_path_factory) -> dict:
    root = tmp_path_factory.mktemp("viewer-diff")
    scene = root / "scene"
    scene.mkdir()
    (root / "viewer.js").write_text(viewer_script(), encoding="utf-8")
    a, b = _images()
    entries = write_viewer_files(scene, [("a", "A", "a.png", a), ("b", "B", "b.png", b)], b, {})
    manifest = [e.to_json() for e in entries]
    page = (
        "<!DOCTYPE html><html><body>"
        + viewer_section(manifest, 0.0, size=(W, H))
        + viewer_section(manifest, 0.0, size=(W, H), difference=False).replace(
            '<script src="../viewer.js"></script>', ""
        )
        + DRIVE % {"W": W, "PX": PX, "PY": PY}
        + "</body></html>"
    )
    # the second block repeats the value scripts: registering an image twice is harmless
    (scene / "index.html").write_text(page, encoding="utf-8")
    command = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--no-first-run",
        "--allow-file-access-from-files",
        f"--user-data-dir={root / 'profile'}",
        "--virtual-time-budget=5000",
        "--dump-dom",
        (scene / "index.html").as_uri(),
    ]
    result = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    found = re.search(r'data-drive="([^"]*)"', result.stdout)
    assert found, result.stdout[-1500:]
    return json.loads(html.unescape(found.group(1)))


def _errors() -> np.ndarray:
    a, b = (x.astype(np.float64) for x in _images())
    return np.abs(a @ Y - b @ Y).ravel()


def _percentile(sorted_errors: np.ndarray, p: float) -> float:
    return float(sorted_errors[min(sorted_errors.size - 1, int(np.floor(p * (sorted_errors.size - 1))))])


def test_percentiles_and_worst_pixels_are_numpy_s(driven):
    errors = np.sort(_errors())
    for key, p in (("p50", 0.5), ("p90", 0.9), ("p99", 0.99)):
        assert driven["percentiles"][key] == pytest.approx(_percentile(errors, p), rel=1e-5)
    assert driven["percentiles"]["max"] == pytest.approx(errors[-1], rel=1e-5)
    worst = driven["worst"][0]
    assert (worst["x"], worst["y"]) == (30, 2)
    order = np.argsort(-_errors(), kind="stable")
    assert [(w["x"], w["y"]) for w in driven["worst"][:2]] == [(int(i % W), int(i // W)) for i in order[:2]]


def test_the_difference_is_drawn_in_false_colour(driven):
    assert driven["mode"] == "diff" and driven["shown"] == "diff(a,b)"
    e = _errors().reshape(H, W)[PY, PX]
    t = min(1.0, e / driven["percentiles"]["p99"]) * (len(VIRIDIS) - 1)
    i = min(len(VIRIDIS) - 2, int(t))
    expected = np.array(VIRIDIS[i]) + (t - i) * (np.array(VIRIDIS[i + 1]) - np.array(VIRIDIS[i]))
    np.testing.assert_allclose(driven["diff_pixel"], expected, atol=1.5)


def test_the_signed_mode_is_blue_where_a_is_darker(driven):
    r, g, b = driven["signed_pixel"]
    assert b == 255 and r < 128 and g < 128  # A - B = -0.25 at (PX, PY): beyond the 99th percentile


def test_a_click_on_a_worst_pixel_zooms_there(driven):
    assert driven["zoom"] == "8"
    x, y = (float(v) for v in driven["pan"].split(","))
    canvas_w, canvas_h = driven["canvas"]
    scale = canvas_w / W * 8
    assert x + canvas_w / (2 * scale) == pytest.approx(30.5) and y + canvas_h / (2 * scale) == pytest.approx(
        2.5
    )


def test_canvases_keep_the_image_s_aspect_and_a_plain_block_still_works(driven):
    for w, h in (driven["canvas"], driven["tile"]):
        assert abs(h - w * H / W) <= 1 and max(w, h) >= 256
    assert driven["plain"] == {"ready": "1", "shown": "a|b", "mode": True}
