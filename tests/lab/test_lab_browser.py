"""``localillum lab`` in headless Chromium: the real command on a free port, two browsers at once.

Browser A drags k_s and n of ``phong_highlights`` (material n1) at 256^2: every slider position
must bring a new raster image within 0.5 s; after the drags the Mitsuba side (GI, 256 spp in
passes of 4) must refine at least twice and converge. The relMSE the page shows must equal
``comparison.compare`` of the page's two images, and those images must be exactly what the API
renders for the same edited scene: ``localillum.render`` and
``reference.render.render_reference(..., batches=64)``, the scene edited here through the scene
table, not through the lab. Browser B, connected all along, keeps its own state. Crafted invalid
messages are refused with an error shown in the page, and the server still answers.
"""

from __future__ import annotations

import base64
import json
import os
import re
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mitsuba")
pytest.importorskip("tornado")

from support.browser import CHROMIUM
from support.devtools import Chromium

import comparison
from comparison.study.variants import resized_scene, scene_variant
from localillum import RenderSettings, load_scene, render, scenes
from reference.render import render_reference

pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="Chromium not installed (apt-get install chromium)")

ROOT = Path(__file__).resolve().parents[2]
#: The screenshot goes to $LOCALILLUM_TEST_ARTIFACTS/lab when that is set (CI keeps it), else tmp_path.
ARTIFACTS_ENV = "LOCALILLUM_TEST_ARTIFACTS"

HELPERS = r"""
window.T = (function () {
  function attr(id, name) { return document.getElementById(id).getAttribute(name); }
  function waitFor(fn, ms) {
    return new Promise(function (resolve, reject) {
      var t0 = performance.now();
      (function poll() {
        var v = null;
        try { v = fn(); } catch (e) { v = null; }
        if (v) { resolve(v); return; }
        if (performance.now() - t0 > ms) { reject(new Error("timed out")); return; }
        setTimeout(poll, 5);
      })();
    });
  }
  function image(k) { return LocalillumViewer.viewers[0].images[k]; }
  function checksum(k) {
    var d = image(k).data, s = 0;
    for (var i = 0; i < d.length; i++) { s = (s * 31 + d[i] * 1e6) % 1e9; }
    return s;
  }
  function b64(k) {
    var d = image(k).data, bytes = new Uint8Array(d.buffer, d.byteOffset, d.byteLength), bin = "";
    for (var i = 0; i < bytes.length; i += 8192) { bin += String.fromCharCode.apply(null, bytes.subarray(i, i + 8192)); }
    return {width: image(k).width, height: image(k).height, data: btoa(bin)};
  }
  function slider(name) { return document.querySelector('label.control[data-name="' + name + '"] input[type=range]'); }
  function number(name) { return document.querySelector('label.control[data-name="' + name + '"] input.number'); }
  async function drag(name, positions) {
    var out = [];
    for (var i = 0; i < positions.length; i++) {
      var seq = +attr("raster-status", "data-seq"), before = checksum(0), s = slider(name);
      s.value = String(positions[i]);
      var t0 = performance.now();
      s.dispatchEvent(new Event("input"));
      await waitFor(function () { return +attr("raster-status", "data-seq") > seq; }, 5000);
      out.push({ms: performance.now() - t0, changed: checksum(0) !== before, value: number(name).value,
                frame_ms: +attr("raster-status", "data-ms")});
    }
    return out;
  }
  var seen = [];
  function watchReference() {
    seen = [];
    new MutationObserver(function () {
      var spp = attr("reference-status", "data-spp");
      if (seen[seen.length - 1] !== spp) { seen.push(spp); }
    }).observe(document.getElementById("reference-status"), {attributes: true});
  }
  return {attr: attr, waitFor: waitFor, drag: drag, b64: b64, number: number, slider: slider,
          checksum: checksum, watchReference: watchReference, seen: function () { return seen; }};
})();
true
"""


@pytest.fixture(scope="module")
def lab_url(tmp_path_factory: pytest.TempPathFactory):
    root = tmp_path_factory.mktemp("lab")
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
        "LOCALILLUM_CACHE": str(root / "cache"),
    }
    command = [sys.executable, "-m", "localillum_cli", "lab", "--port", "0", "--size", "256"]
    command += ["--cache", str(root / "cache"), "--snapshots", str(root / "snapshots")]
    server = subprocess.Popen(
        command, cwd=root, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    line = server.stdout.readline() if server.stdout else ""
    found = re.search(r"(http://127\.0\.0\.1:\d+/lab/)", line)
    if not found:
        server.kill()
        pytest.fail(
            f"the lab did not print its URL: {line!r} {server.stderr.read() if server.stderr else ''}"
        )
    yield found.group(1), root, server
    server.terminate()
    server.wait(20)


def _ready(browser: Chromium) -> None:
    browser.evaluate(
        "new Promise(function (r) { (function p() { if (window.LocalillumViewer && "
        "LocalillumViewer.viewers.length && document.querySelector('label.control')) r(true); "
        "else setTimeout(p, 20); })(); })"
    )
    browser.evaluate(HELPERS)
    browser.evaluate(
        "T.waitFor(function () { return +T.attr('raster-status', 'data-seq') >= 1 && "
        "+T.attr('reference-status', 'data-passes') >= 2; }, 40000)",
        timeout=60,
    )


def _array(browser: Chromium, k: int) -> np.ndarray:
    got = browser.evaluate(f"T.b64({k})")
    data = np.frombuffer(base64.b64decode(got["data"]), dtype="<f4")
    return data.reshape(got["height"], got["width"], 3)


def test_two_browsers_drag_measure_and_refuse(lab_url, tmp_path: Path) -> None:
    url, _, server = lab_url
    opened: list[Chromium] = []
    try:
        a = Chromium(url, tmp_path / "a")
        opened.append(a)
        b = Chromium(url, tmp_path / "b")
        opened.append(b)
        _ready(a)
        _ready(b)
        # A: the reference at 256 spp (64 passes of 4), then drag k_s and n of material n1.
        a.evaluate(
            "(function () { var s = document.querySelector('label.control[data-name=\"spp\"] select');"
            " var seq = +T.attr('raster-status', 'data-seq'); s.value = '256'; s.dispatchEvent(new Event('change'));"
            " return T.waitFor(function () { return +T.attr('raster-status', 'data-seq') > seq; }, 5000); })()"
        )
        drags = a.evaluate("T.drag('k_s', [150, 450, 800])", timeout=60)
        a.evaluate("T.watchReference(); true")
        drags += a.evaluate("T.drag('n', [300, 500, 700])", timeout=60)
        for step in drags:
            assert step["changed"], drags
            assert step["ms"] < 500, drags  # the raster image changed within 0.5 s (256^2)
        a.evaluate(
            "T.waitFor(function () { return T.attr('reference-status', 'data-done') === 'true' && "
            "T.attr('measures', 'data-spp') === '256'; }, 60000)",
            timeout=90,
        )
        seen = a.evaluate("T.seen()")
        assert len(seen) >= 3 and seen[-1] == "256", seen  # restarted by n, refined at least twice
        k_s, n = float(a.evaluate("T.number('k_s').value")), float(a.evaluate("T.number('n').value"))
        assert k_s == pytest.approx(0.8, abs=0.01) and n > 10, (k_s, n)
        shown = float(a.evaluate("T.attr('measures', 'data-relmse')"))
        assert a.evaluate("T.attr('measures', 'data-raster-seq')") == a.evaluate(
            "T.attr('raster-status', 'data-seq')"
        )
        raster, ref = _array(a, 0), _array(a, 1)

        # The same two images through the API, the scene edited through its table.
        def edit(table: dict) -> None:
            table["materials"]["n1"]["k_s"] = [k_s] * 3
            table["materials"]["n1"]["shininess"] = n

        scene = scene_variant(resized_scene(load_scene(scenes.path("phong_highlights")), 256), "test", edit)
        api_raster = render(scene, RenderSettings(shading="gouraud", tessellation=16, aovs=False)).radiance
        api_ref = render_reference(scene, "gi", 256, 0, batches=64, progress=False)
        np.testing.assert_array_equal(raster, api_raster)
        np.testing.assert_array_equal(ref, api_ref.radiance)
        expected = comparison.compare(api_ref, api_raster).metrics["relmse"]
        assert shown == pytest.approx(expected, rel=1e-12), (shown, expected)
        assert comparison.compare(ref, raster).metrics["relmse"] == pytest.approx(shown, rel=1e-12)

        # B connected all along: its own state (k_s and n of n1 as in the file), its own numbers.
        assert float(b.evaluate("T.number('k_s').value")) == pytest.approx(0.4)
        assert float(b.evaluate("T.number('n').value")) == pytest.approx(1.0)
        assert float(b.evaluate("T.attr('measures', 'data-relmse')")) != shown

        # Crafted messages: refused, shown in the page, the server keeps answering.
        crafted = [
            '{"type": "set", "values": {"scene": "../../etc/passwd"}}',
            '{"type": "set", "values": {"k_s": 7}}',
            '{"type": "set", "values": {"n": NaN}}',
            '{"type": "set", "values": {"no_such_control": 1}}',
            '{"type": "delete everything"}',
            "[1, 2, 3",
        ]
        count = int(a.evaluate("T.attr('error', 'data-count')"))
        errors = []
        for text in crafted:
            a.evaluate(f"localillumLab.socket.send({json.dumps(text)}); true")
            a.evaluate(f"T.waitFor(function () {{ return +T.attr('error', 'data-count') > {count}; }}, 5000)")
            count = int(a.evaluate("T.attr('error', 'data-count')"))
            errors.append(a.evaluate("document.getElementById('error').textContent"))
        assert "file paths are not accepted" in errors[0] and "k_s: expected a number in [0, 1]" in errors[1]
        assert "not valid JSON" in errors[2] and "unknown control" in errors[3] and "type:" in errors[4]
        after = a.evaluate("T.drag('k_s', [300])")
        assert after[0]["changed"], after
        with urllib.request.urlopen(url, timeout=10) as page:
            assert page.status == 200
        assert server.poll() is None

        artifacts = Path(os.environ.get(ARTIFACTS_ENV, tmp_path)) / "lab"
        artifacts.mkdir(parents=True, exist_ok=True)
        assert a.screenshot(artifacts / "lab.png").stat().st_size > 20_000
        print(json.dumps({"drags": drags, "seen_spp": seen, "relmse": shown}))
    finally:
        for browser in opened:
            browser.close()
