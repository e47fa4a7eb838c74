"""Issue 23, scope 3: ``report --scenes X.xml`` renders the original XML with Mitsuba at each rung
and puts "import" first in the gap chain (the imported scene's GI minus the XML's), and the page
shows it (here the floor's checkerboard, which the import replaces by its mean; the environment
map is imported as itself). Checked against the page's own EXRs: the import step's stand-alone relMSE is
relMSE(I6, I5) of ``img_gi_original.exr`` and ``img_gi.exr``, and the chain still telescopes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mitsuba")

from localillum.imageio import read_exr, write_exr
from localillum_cli.main import main

SENSOR = (
    '<sensor type="perspective"><float name="fov" value="45"/><transform name="to_world">'
    '<lookat origin="0, -3, 1.5" target="0, 0, 0.3" up="0, 0, 1"/></transform><film type="hdrfilm">'
    '<integer name="width" value="24"/><integer name="height" value="24"/><rfilter type="box"/></film></sensor>'
)
BODY = (
    '<shape type="rectangle"><transform name="to_world"><scale value="3"/></transform>'
    '<bsdf type="diffuse"><texture type="checkerboard" name="reflectance"><rgb name="color0" value="0.1"/>'
    '<rgb name="color1" value="0.8"/></texture></bsdf></shape>'
    '<shape type="sphere"><point name="center" x="0" y="0" z="0.5"/><float name="radius" value="0.5"/>'
    '<bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.4, 0.2"/></bsdf></shape>'
    '<emitter type="point"><point name="position" x="1" y="-1" z="3"/><rgb name="intensity" value="6"/></emitter>'
    '<emitter type="envmap"><string name="filename" value="sky.exr"/><float name="scale" value="0.5"/></emitter>'
)


def test_report_of_an_xml_scene_has_the_import_cause_first(tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.setenv("LOCALILLUM_CACHE", str(tmp_path / "cache"))
    sky = np.zeros((8, 16, 3), np.float32)
    sky[:3] = [2.0, 2.2, 2.6]  # a bright sky above, dark below (imported as the map itself)
    write_exr(tmp_path / "sky.exr", {"RGB": sky})
    xml = tmp_path / "outdoor.xml"
    xml.write_text(f'<scene version="3.0.0">{SENSOR}{BODY}</scene>')
    out = tmp_path / "report"
    argv = [
        "report",
        "--quick",
        "--size",
        "24",
        "--scenes",
        str(xml),
        "--out",
        str(out),
        "--cache",
        str(tmp_path / "cache"),
    ]
    assert main(argv) == 0, capsys.readouterr().err[-2000:]
    results = json.loads((out / "outdoor" / "results.json").read_text())
    gap = results["gap"]
    assert gap["steps"][0]["key"] == "import" and gap["adds_up"]
    assert gap["steps"][0]["source"] == "gi" and gap["steps"][0]["target"] == "gi_original"
    assert [r["rung"] for r in gap["import"]["rungs"]] == ["unshadowed", "direct", "gi"]
    original = read_exr(out / "outdoor" / "img_gi_original.exr")[0]["RGB"].astype(np.float64)
    translated = read_exr(out / "outdoor" / "img_gi.exr")[0]["RGB"].astype(np.float64)
    alone = np.mean((translated - original) ** 2 / (original**2 + 1e-2))
    assert gap["steps"][0]["standalone_relmse"] == pytest.approx(alone, rel=1e-5)
    gi_rung = gap["import"]["rungs"][2]
    assert gi_rung["relmse"] == pytest.approx(alone, rel=1e-5) and gi_rung["relmse"] > 4 * gi_rung["noise"]
    assert sum(s["mean_signed"] for s in gap["steps"]) == pytest.approx(gap["total_mean_signed"], abs=1e-9)
    page = (out / "outdoor" / "index.html").read_text()
    assert "The import: the original XML against the imported scene" in page
    assert "import (imported scene -&gt; the original XML)" in page or "import (imported scene" in page
