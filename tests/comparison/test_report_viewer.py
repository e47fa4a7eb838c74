"""The image viewer of a scene page, driven in headless Chromium (issue 12, scope 3).

A tiny report is written; a copy of its scene page gets a script that, after the viewer started,
drives the real controls (selects A and B, the exposure slider, the zoom button, the split slider,
the flicker button, a mouse move over the comparison canvas), reads back canvas pixels and the value
table, and stores what it saw in attributes of <body>; Chromium prints the DOM. The pixel value read
under the cursor must match the EXR beside the page to 1e-6 relative, and the displayed pixels the
page's tone mapping (computed here in NumPy from the EXR) to one 8-bit step. The screenshot is kept
in test-artifacts/viewer/.
"""

from __future__ import annotations

import html
import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mitsuba")

from support.browser import CHROMIUM, box_scene

from comparison.report.run import run_report
from comparison.study.config import quick_config
from localillum.imageio import read_exr, to_display_srgb

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Chromium not installed (apt-get install chromium)")

ARTIFACTS = Path("test-artifacts") / "viewer"

SCENE = box_scene("viewer_box")

# Pixel (PX, PY) of the 32 x 32 image is probed; the script reports canvas pixels at its centre.
PX, PY = 11, 19

DRIVE = """<script>
window.addEventListener('load', function () { setTimeout(drive, 50); });
function pick(canvas, fx, fy) {
  var x = Math.floor(fx * canvas.width), y = Math.floor(fy * canvas.height);
  var d = canvas.getContext('2d').getImageData(x, y, 1, 1).data;
  return [d[0], d[1], d[2]];
}
function change(el, value, type) { el.value = value; el.dispatchEvent(new Event(type)); }
function drive() {
  var v = document.querySelector('.viewer'), out = {ready: v.getAttribute('data-ready')};
  var c = v.querySelector('canvas.compare');
  change(v.querySelector('select.va'), 'empirical', 'change');
  change(v.querySelector('select.vb'), 'gi', 'change');
  change(v.querySelector('input.exposure'), '1.5', 'input');
  out.exposure = v.getAttribute('data-exposure-now');
  // slider at 0.5: the left half shows A, the right half B (pixel centres of image pixels 8 and 24, row 16)
  change(v.querySelector('input.split'), '500', 'input');
  out.slider = {left: pick(c, 8.5 / 32, 16.5 / 32), right: pick(c, 24.5 / 32, 16.5 / 32)};
  // zoom in twice around the centre: the view shows image pixels 12..20; 4x4 canvas pixels per image pixel
  v.querySelector('button.zoom-in').click();
  v.querySelector('button.zoom-in').click();
  out.zoom = v.getAttribute('data-zoom');
  out.pan = v.getAttribute('data-pan');
  var s = c.width / 32 * 4;
  out.zoomed_block = [pick(c, 0.5 * s / c.width, 0.5 * s / c.height),
                      pick(c, 3.5 * s / c.width / 4, 3.5 * s / c.height / 4)];
  out.tile_zoom = pick(v.querySelectorAll('canvas.tile')[0], 0.5 / 8, 0.5 / 8);
  v.querySelector('button.zoom-reset').click();
  // flicker: after the click B is shown alone; 500 ms later A
  v.querySelector('button.flicker').click();
  out.flicker1 = {shown: v.getAttribute('data-shown'), left: pick(c, 8.5 / 32, 16.5 / 32)};
  setTimeout(function () {
    out.flicker2 = {shown: v.getAttribute('data-shown'), right: pick(c, 24.5 / 32, 16.5 / 32)};
    v.querySelector('button.flicker').click();
    // the cursor over image pixel (PX, PY)
    var r = c.getBoundingClientRect();
    c.dispatchEvent(new MouseEvent('mousemove', {clientX: r.left + (PX + 0.5) * c.width / 32,
      clientY: r.top + (PY + 0.5) * c.height / 32, bubbles: true}));
    out.cursor = v.getAttribute('data-cursor');
    out.values = {};
    Array.prototype.forEach.call(v.querySelectorAll('tr.value'), function (row) {
      out.values[row.getAttribute('data-name')] = row.getAttribute('data-rgb');
    });
    document.body.setAttribute('data-drive', JSON.stringify(out));
  }, 600);
}
</script>""".replace("PX", str(PX)).replace("PY", str(PY))


def _chromium(user_data: Path, *arguments: str) -> subprocess.CompletedProcess:
    command = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
        "--allow-file-access-from-files",
        f"--user-data-dir={user_data}",
        *arguments,
    ]
    return subprocess.run(command, capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def driven(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    root = tmp_path_factory.mktemp("viewer")
    (root / "viewer_box.toml").write_text(SCENE)
    assert run_report(quick_config(size=32), [root / "viewer_box.toml"], root / "site", root / "cache") == 0
    page = root / "site" / "viewer_box" / "index.html"
    checked = page.with_name("index.drive.html")
    checked.write_text(
        page.read_text(encoding="utf-8").replace("</body>", DRIVE + "</body>"), encoding="utf-8"
    )
    result = _chromium(root / "profile", "--virtual-time-budget=5000", "--dump-dom", checked.as_uri())
    assert result.returncode == 0, result.stderr[-2000:]
    found = re.search(r'data-drive="([^"]*)"', result.stdout)
    assert found, f"the drive script did not finish: {result.stdout[-1500:]}"
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    shot = ARTIFACTS / "scene_page.png"
    shot_run = _chromium(
        root / "profile-shot",
        "--window-size=1200,1800",
        "--virtual-time-budget=5000",
        f"--screenshot={shot.resolve()}",
        checked.as_uri(),
    )
    assert shot_run.returncode == 0 and shot.is_file(), shot_run.stderr[-2000:]
    return root / "site" / "viewer_box", json.loads(html.unescape(found.group(1)))


def _display(scene_dir: Path, name: str, exposure: float, x: int, y: int) -> np.ndarray:
    rgb = read_exr(scene_dir / f"img_{name}.exr")[0]["RGB"]
    return np.round(255 * to_display_srgb(rgb[y : y + 1, x : x + 1], exposure=exposure, tonemap="reinhard"))[
        0, 0
    ]


def test_value_under_the_cursor_matches_the_exr(driven: tuple[Path, dict]) -> None:
    scene_dir, out = driven
    assert out["cursor"] == f"{PX},{PY}"
    for name in ("empirical", "gi", "direct"):
        exr = read_exr(scene_dir / f"img_{name}.exr")[0]["RGB"][PY, PX].astype(np.float64)
        shown = np.array([float(v) for v in out["values"][name].split(",")])
        np.testing.assert_allclose(shown, exr, rtol=1e-6, atol=0)
    assert (scene_dir / "var_gi.exr").is_file() and (scene_dir / "err_empirical.exr").is_file()


def test_exposure_and_slider_show_a_and_b_with_the_page_tone_map(driven: tuple[Path, dict]) -> None:
    scene_dir, out = driven
    assert float(out["exposure"]) == 1.5
    np.testing.assert_allclose(out["slider"]["left"], _display(scene_dir, "empirical", 1.5, 8, 16), atol=1)
    np.testing.assert_allclose(out["slider"]["right"], _display(scene_dir, "gi", 1.5, 24, 16), atol=1)


def test_zoom_is_nearest_neighbour_and_shared(driven: tuple[Path, dict]) -> None:
    scene_dir, out = driven
    assert out["zoom"] == "4"
    assert out["pan"] == "12.000,12.000"  # zoomed about the centre: image pixels 12..20 in view
    a, b = out["zoomed_block"]
    assert a == b  # one image pixel covers a 4x4 block of canvas pixels, no smoothing
    np.testing.assert_allclose(a, _display(scene_dir, "empirical", 1.5, 12, 12), atol=1)
    # the first tile (the empirical image) shows the same zoomed pixel
    np.testing.assert_allclose(out["tile_zoom"], a, atol=1)


def test_flicker_alternates_a_and_b(driven: tuple[Path, dict]) -> None:
    scene_dir, out = driven
    assert out["flicker1"]["shown"] == "gi" and out["flicker2"]["shown"] == "empirical"
    np.testing.assert_allclose(out["flicker1"]["left"], _display(scene_dir, "gi", 1.5, 8, 16), atol=1)
    np.testing.assert_allclose(
        out["flicker2"]["right"], _display(scene_dir, "empirical", 1.5, 24, 16), atol=1
    )
    assert (ARTIFACTS / "scene_page.png").stat().st_size > 10_000
