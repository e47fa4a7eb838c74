"""Every page of a small --quick report opened in headless Chromium (issue 21, acceptance):

- no page has more than 3 screens (1400 x 900 px) of content before its first <details> (the
  answer reveals of the "predict, then reveal" questions are not counted: the first section,
  settings or raw JSON behind a click must start within 2700 px; a page without one must be at
  most that tall);
- with every <details> opened, each canvas of the image viewer has its image's aspect (in its
  pixels and on screen), and every image shown is at least 256 px on its long side (512 for the
  highlight scenes' wide images).

The report: four built-in scenes at 32 px (the Cornell box for the global models page, a wide
highlight scene, two lecture scenes), the sweeps and the Stability page cut to a few seconds
(their options, not their code; the course studies are that small by themselves below 64 px):
about a minute and a half on 2 shared cores.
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

from support.browser import CHROMIUM

from comparison.report.run import run_report
from comparison.study.config import quick_config

pytestmark = [
    pytest.mark.skipif(CHROMIUM is None, reason="Chromium not installed (apt-get install chromium)"),
    pytest.mark.slow,  # the module's fixture: about 100 s on 2 shared cores (a small report, every page)
]

SCREEN = (1400, 900)
SCENES = ["cornell_box", "phong_highlights", "lambert_sphere", "interpolation_steep_plane"]

PROBE = """<script>
window.addEventListener('load', function () { setTimeout(function () {
  var all = Array.prototype.slice.call(document.querySelectorAll('details'));
  var first = all.filter(function (d) { return !d.classList.contains('reveal'); })[0];
  var out = {first: first ? first.getBoundingClientRect().top + window.scrollY : null,
             height: document.documentElement.scrollHeight, canvases: [], images: []};
  all.forEach(function (d) { d.open = true; });
  var viewers = (window.LocalillumViewer || {viewers: []}).viewers;
  viewers.forEach(function (v) {
    [v.compare].concat(v.tiles).forEach(function (c) {
      var r = c.getBoundingClientRect();
      out.canvases.push({image: [v.width, v.height], canvas: [c.width, c.height], shown: [r.width, r.height]});
    });
  });
  Array.prototype.forEach.call(document.querySelectorAll('img.px, img.ab'), function (i) {
    var r = i.getBoundingClientRect();
    out.images.push({src: i.getAttribute('src'), shown: [r.width, r.height], wide: i.classList.contains('wide'),
                     natural: [i.naturalWidth, i.naturalHeight]});
  });
  document.body.setAttribute('data-probe', JSON.stringify(out));
}, 300); });
</script>"""


def _chromium(user_data: Path, page: Path) -> dict:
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
        f"--window-size={SCREEN[0]},{SCREEN[1]}",
        f"--user-data-dir={user_data}",
        "--virtual-time-budget=10000",
        "--dump-dom",
        page.as_uri(),
    ]
    result = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    found = re.search(r'data-probe="([^"]*)"', result.stdout)
    assert found, f"the probe did not run on {page}: {result.stdout[-800:]}"
    return json.loads(html.unescape(found.group(1)))


@pytest.fixture(scope="module")
def probed(tmp_path_factory):
    root = tmp_path_factory.mktemp("course-browser")
    config = quick_config(size=32).replace(
        stability_sweeps=("shininess",),
        stability_references=(),
        ladder_spp=(2,),
        max_sweep_levels=1,
        sweep_shading=("gouraud",),
        sweep_samples_per_pixel=(1,),
        sweep_shadow_maps=((128, 1),),
        sweep_vertex_shadows=False,
        sweep_radiosity_patches=(64,),
    )
    assert run_report(config, SCENES, root / "site", root / "cache") == 0
    site = root / "site"
    pages = sorted(p for p in site.rglob("*.html") if ".probe." not in p.name)
    out = {}
    for page in pages:
        probe = page.with_name(page.stem + ".probe.html")
        probe.write_text(
            page.read_text(encoding="utf-8").replace("</body>", PROBE + "</body>"), encoding="utf-8"
        )
        out[page.relative_to(site).as_posix()] = _chromium(root / "profile", probe)
    out["__site__"] = site
    return out


def _pages(probed):
    return {k: v for k, v in probed.items() if k != "__site__"}


def test_the_constructed_image_marks_its_negative_pixels(probed):
    from PIL import Image

    site = probed["__site__"]
    record = json.loads((site / "cornell_box" / "results.json").read_text())["images"]["raster_shadowed"]
    pixels = np.asarray(Image.open(site / "cornell_box" / record["png"]).convert("RGB"), np.int64)
    magenta = np.mean(np.all(pixels == (255, 0, 255), axis=-1))
    assert magenta == pytest.approx(record["negative_fraction"], abs=1e-9)
    assert record.get("seconds") is None


def test_every_page_was_opened(probed):
    expected = {
        "index.html",
        "guide.html",
        "optimisations.html",
        "pipeline.html",
        "global_models.html",
        "topics/index.html",
        "stability/index.html",
    }
    expected |= {f"{s}/index.html" for s in SCENES}
    expected |= {"topics/phong.html", "topics/models.html", "topics/interpolation.html"}
    assert expected <= set(_pages(probed))


def test_at_most_three_screens_before_the_first_details(probed):
    limit = 3 * SCREEN[1]
    for page, probe in _pages(probed).items():
        before = probe["first"] if probe["first"] is not None else probe["height"]
        assert before <= limit, f"{page}: {before:.0f} px before the first <details> (limit {limit})"


def test_the_viewer_keeps_every_image_s_aspect(probed):
    seen = 0
    for page, probe in _pages(probed).items():
        for c in probe["canvases"]:
            (w, h), (cw, ch), (sw, sh) = c["image"], c["canvas"], c["shown"]
            assert abs(ch - cw * h / w) <= 1, (page, c)
            assert abs(sh / sw - h / w) <= 2 / sw, (page, c)  # on screen too (a 1 px border each side)
            seen += 1
    assert seen >= 2 * len(SCENES)  # the comparison canvas and the tiles of every scene page


def test_images_are_big_enough_to_read(probed):
    shown = 0
    for page, probe in _pages(probed).items():
        for image in probe["images"]:
            width, height = image["shown"]
            if width == 0:  # a figure of a section that is not laid out (print-only)
                continue
            assert max(width, height) >= (512 if image["wide"] else 256) - 1, (page, image)
            if image["natural"][0] >= 2 * image["natural"][1]:
                assert image["wide"], (page, image)  # a highlight scene's wide image is shown 512 px wide
            shown += 1
    assert shown > 20
