"""The report opened in a real browser: headless Chromium (Debian's ``chromium`` package).

A tiny report (one 32 x 32 scene, --quick) is written, then Chromium
- loads a copy of each page with a small script that records, after the load event, every <img>
  that did not decode (``complete && naturalWidth > 0``), and prints the DOM (--dump-dom);
- takes a screenshot of the index, the scene page and the Stability page, which must not be blank.
Skipped (with the reason) only when no Chromium binary is installed.
"""

from __future__ import annotations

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

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Chromium not installed (apt-get install chromium)")

SCENE = box_scene("browser_box")

CHECK_SCRIPT = """<script>
window.addEventListener('load', function () {
  var images = Array.prototype.slice.call(document.images);
  var broken = images.filter(function (i) { return !(i.complete && i.naturalWidth > 0); })
                     .map(function (i) { return i.getAttribute('src'); });
  document.body.setAttribute('data-image-count', String(images.length));
  document.body.setAttribute('data-broken-images', JSON.stringify(broken));
});
</script>"""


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
        f"--user-data-dir={user_data}",
        *arguments,
    ]
    return subprocess.run(command, capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    root = tmp_path_factory.mktemp("browser")
    (root / "browser_box.toml").write_text(SCENE)
    rc = run_report(quick_config(size=32), [root / "browser_box.toml"], root / "site", root / "cache")
    assert rc == 0
    return root


PAGES = ["index.html", "browser_box/index.html", "stability/index.html"]


@pytest.mark.parametrize("page", PAGES)
def test_all_images_load(site, page):
    original = site / "site" / page
    checked = original.with_name(original.stem + ".check.html")
    checked.write_text(
        original.read_text(encoding="utf-8").replace("</body>", CHECK_SCRIPT + "</body>"), encoding="utf-8"
    )
    result = _chromium(site / "profile-dom", "--virtual-time-budget=10000", "--dump-dom", checked.as_uri())
    assert result.returncode == 0, result.stderr[-2000:]
    count = re.search(r'data-image-count="(\d+)"', result.stdout)
    broken = re.search(r"data-broken-images=\"([^\"]*)\"", result.stdout)
    assert count and broken, f"the check script did not run: {result.stdout[:500]}"
    # index: two thumbnails; scene: the image strip and charts; stability: one chart per sweep
    assert int(count.group(1)) >= {"index.html": 2, "stability/index.html": 10}.get(page, 8)
    assert json.loads(broken.group(1).replace("&quot;", '"')) == []


@pytest.mark.parametrize("page", PAGES)
def test_screenshot_is_not_blank(site, page):
    from PIL import Image

    shot = site / (page.replace("/", "_") + ".png")
    result = _chromium(
        site / "profile-shot",
        "--window-size=1200,1600",
        "--virtual-time-budget=10000",
        f"--screenshot={shot}",
        (site / "site" / page).as_uri(),
    )
    assert result.returncode == 0 and shot.is_file(), result.stderr[-2000:]
    pixels = np.asarray(Image.open(shot).convert("RGB"), dtype=np.float64)
    assert pixels.shape[:2] == (1600, 1200)
    # A rendered page has text and images: many distinct colours and a non-trivial spread.
    distinct = np.unique(pixels.reshape(-1, 3)[::7], axis=0).shape[0]
    assert distinct > 50 and pixels.std() > 10
    if page == "browser_box/index.html":
        # the scene page shows the renders near the top: colourful (red wall) pixels must be there
        top = pixels[:900]
        reddish = (top[..., 0] > top[..., 1] + 60) & (top[..., 0] > top[..., 2] + 60)
        assert reddish.sum() > 200
