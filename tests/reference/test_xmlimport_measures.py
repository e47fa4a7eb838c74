"""Issue 23: the imported approximations are what they say, measured against Mitsuba itself.

* An ``envmap`` becomes the scene's environment (the map itself, its ``scale``); the raster's
  ambient constant (and its stand-in) is the map's mean radiance over the sphere of directions
  with its ``scale``: checked against Mitsuba's own ``eval`` of the map over 2^20 stratified
  directions (the plain pixel mean, which over-weights the poles, is off by more than 10 % for
  this map).
* A rough plastic's lobe energy is its Fresnel reflectance: at normal incidence the fitted lobe
  carries about F(0) = ((eta - 1) / (eta + 1))^2 (closed form), not k_s = 1.
* Each approximation's stated size (a relMSE of the image, measured at import with paired seeds)
  agrees within 10 % with an independent, unpaired measurement with other seeds and 4x the
  samples.
* Veach's MIS scene is refused, naming its five spherical emitters at their lines; with
  ``allow_drop`` each is listed as dropped. Every element of an XML is accounted for and every
  file it reads is listed.
"""

from __future__ import annotations

import math
import os
import re
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mitsuba")

from localillum.imageio import write_exr
from reference.variant import import_mitsuba, select_variant
from reference.xmlimport import XMLImportError, import_xml, read_record
from reference.xmlimport.loader import load_xml
from reference.xmlimport.materials import lobe_albedo
from reference.xmlimport.standins import PATH, build_scene, render_batches
from tests.support.import_probes import LIGHT, SENSOR, scene_xml


def _external() -> Path | None:
    candidates = [
        os.environ.get("LOCALILLUM_EXTERNAL"),
        str(Path(__file__).resolve().parents[2].parent / "shared" / "external"),
    ]
    for candidate in candidates:
        if candidate and (Path(candidate) / "mitsuba-data").is_dir():
            return Path(candidate)
    return None


EXTERNAL = _external()
needs_external = pytest.mark.skipif(EXTERNAL is None, reason="the external scenes are absent")
DOCS = (EXTERNAL or Path("/absent")) / "mitsuba-data" / "docs" / "scenes"
CBOX = (EXTERNAL or Path("/absent")) / "mitsuba-cbox"


def _pole_heavy_map(path: Path) -> np.ndarray:
    rows = np.array([6.0, 4.0, 1.0, 0.5, 0.5, 0.5, 0.5, 0.5])
    image = np.repeat(rows[:, None], 16, axis=1)[..., None].repeat(3, axis=2)
    image[..., 1] *= 0.5
    write_exr(path, {"RGB": image.astype(np.float32)})
    return image


def test_envmap_stand_in_is_the_mean_over_directions_with_its_scale(tmp_path: Path) -> None:
    import drjit as dr

    image = _pole_heavy_map(tmp_path / "env.exr")
    body = (
        '<shape type="sphere"/>'
        '<emitter type="envmap"><string name="filename" value="env.exr"/><float name="scale" value="3"/></emitter>'
    )
    (tmp_path / "e.xml").write_text(scene_xml(body))
    imported = import_xml(tmp_path / "e.xml", tmp_path / "e.toml", measure=False)
    scene = imported.scene
    mi = import_mitsuba(select_variant())
    emitter = mi.load_dict({"type": "envmap", "filename": str(tmp_path / "env.exr"), "scale": 3.0})
    n = 1 << 20
    rng = np.random.default_rng(0)
    z = 1.0 - 2.0 * (np.arange(n) + rng.random(n)) / n  # stratified in z: uniform on the sphere
    phi = 2.0 * math.pi * rng.random(n)
    r = np.sqrt(1.0 - z * z)
    si = dr.zeros(mi.SurfaceInteraction3f, n)
    si.wi = mi.Vector3f(-r * np.cos(phi), -r * np.sin(phi), -z)
    mean = np.array(emitter.eval(si), dtype=np.float64).mean(axis=1)
    np.testing.assert_allclose(scene.ambient, mean, rtol=5e-3)
    # The map itself is the scene's environment and background; the constant is the raster's
    # ambient, measured as a stand-in that the translated scene does not use.
    assert scene.environment is not None and scene.environment.scale == 3.0
    np.testing.assert_allclose(scene.background, 0.0)
    (standin,) = imported.standins
    assert standin.raster_only and standin.item.endswith("the raster's ambient")
    np.testing.assert_allclose(standin.replacement["radiance"]["value"], mean, rtol=5e-3)
    plain = 3.0 * image.reshape(-1, 3).mean(axis=0)
    assert np.all(np.abs(plain / mean - 1.0) > 0.1)  # the test tells the two apart


def test_rough_plastic_lobe_carries_its_fresnel_reflectance(tmp_path: Path) -> None:
    # Veach's plate 1: alpha 0.005, int_ior 2 (before: k_s = 1.0, 9x the Fresnel reflectance).
    bsdf = (
        '<bsdf type="roughplastic"><rgb name="diffuse_reflectance" value="0.07 0.09 0.13"/>'
        '<float name="int_ior" value="2"/><float name="alpha" value="0.005"/></bsdf>'
    )
    (tmp_path / "p.xml").write_text(scene_xml(f'<shape type="sphere">{bsdf}</shape>{LIGHT}'))
    (material,) = import_xml(tmp_path / "p.xml", tmp_path / "p.toml", measure=False).scene.materials.values()
    fresnel = ((2.0 - 1.0) / (2.0 + 1.0)) ** 2
    energy = material.k_s * lobe_albedo(0.0, material.shininess)
    assert np.all(energy > 0.5 * fresnel) and np.all(energy < 2.0 * fresnel), energy
    assert material.shininess == pytest.approx(2.0 / 0.005**2 - 2.0)


def _unpaired(mi, loaded, standin, width: int, height: int, spp: int) -> float:
    """relMSE of the XML with ``standin`` against the XML, independent seeds, noise subtracted."""
    original = render_batches(mi, build_scene(mi, loaded, (), width, height, PATH), spp, 8, 101)
    other = render_batches(mi, build_scene(mi, loaded, (standin,), width, height, PATH), spp, 8, 202)
    o, s = original.mean(axis=0), other.mean(axis=0)
    w = 1.0 / (o * o + 1e-2)
    noise = w * (original.var(axis=0, ddof=1) + other.var(axis=0, ddof=1)) / 8
    return float(np.mean(w * (o - s) ** 2) - np.mean(noise))


def test_stated_sizes_agree_with_an_independent_measurement(tmp_path: Path) -> None:
    _pole_heavy_map(tmp_path / "env.exr")
    body = (
        '<shape type="rectangle"><transform name="to_world"><scale value="2"/><translate z="-0.5"/></transform>'
        '<bsdf type="diffuse"><texture type="checkerboard" name="reflectance"><rgb name="color0" value="0.1"/>'
        '<rgb name="color1" value="0.8"/></texture></bsdf></shape><shape type="sphere"><float name="radius" '
        'value="0.5"/></shape><emitter type="envmap"><string name="filename" value="env.exr"/></emitter>'
    )
    # A Gaussian film filter: a small effect, of the order of the renders' noise.
    sensor = SENSOR.replace('value="8"', 'value="24"').replace(
        '<rfilter type="box"/>', '<rfilter type="gaussian"/>'
    )
    (tmp_path / "m.xml").write_text(scene_xml(body, sensor=sensor))
    imported = import_xml(tmp_path / "m.xml", tmp_path / "m.toml")
    mi = import_mitsuba(select_variant())
    _, loaded = load_xml(tmp_path / "m.xml")
    # the filter, the checkerboard's mean and the map's constant
    assert [s.target for s in imported.standins] == ["filter", "bsdf", "emitter"]
    for standin in imported.standins:
        stated = imported.measured[standin.item]
        again = _unpaired(mi, loaded, standin, stated["width"], stated["height"], 4 * stated["spp"])
        print(f"{standin.item}: stated {stated['relmse']:.4g}, again {again:.4g}")
        assert stated["relmse"] == pytest.approx(again, rel=0.1), standin.item
        entry = imported.mapping[standin.item]
        assert entry.status == "approximated" and f"relMSE {stated['relmse']:.3g}" in entry.note


@needs_external
def test_veach_mis_scene_is_refused_naming_its_five_emitters(tmp_path: Path) -> None:
    include = (DOCS / "include" / "veach_mis.xml").read_text().splitlines()
    lines = [n + 1 for n, text in enumerate(include) if '<shape type="sphere">' in text]
    assert len(lines) == 5
    with pytest.raises(XMLImportError) as info:
        import_xml(DOCS / "integrator_direct_lum.xml", tmp_path / "v.toml")
    message = str(info.value)
    assert "5 light(s)" in message and "--allow-drop" in message
    for line in lines:
        assert f'include/veach_mis.xml:{line} <shape type="sphere">: an area emitter' in message
    assert not any(tmp_path.iterdir())
    imported = import_xml(
        DOCS / "integrator_direct_lum.xml", tmp_path / "v.toml", allow_drop=True, measure=False
    )
    dropped = [e for e in imported.mapping.entries if "emitter (AreaLight on Sphere)" in e.item]
    assert [e.status for e in dropped] == ["not represented"] * 5
    assert all("dropped" in e.note for e in dropped) and not imported.scene.lights
    plates = [m for name, m in imported.scene.materials.items() if np.any(m.k_s > 0)]
    assert len(plates) == 4 and all(np.all(m.k_s < 0.3) for m in plates)


def _elements(path: Path) -> list[ElementTree.Element]:
    """Top-level elements of an XML scene with its includes expanded (ElementTree, independently)."""
    out = []
    for child in ElementTree.parse(path).getroot():
        if child.tag == "include":
            out.append(child)
            out += _elements(path.parent / child.attrib["filename"])
        else:
            out.append(child)
    return out


@needs_external
def test_every_element_and_every_file_is_accounted_for(tmp_path: Path) -> None:
    imported = import_xml(
        DOCS / "bsdf_plastic_shiny.xml", tmp_path / "s.toml", allow_outside=True, measure=False
    )
    record = read_record(tmp_path / "s.toml")
    assert record is not None
    elements = _elements(DOCS / "bsdf_plastic_shiny.xml")
    sensor_parts = [c for e in elements if e.tag == "sensor" for c in e if c.tag in ("film", "sampler")]
    rows = record["elements"]
    assert len(rows) == len(elements) + len(sensor_parts)
    assert sorted(re.sub(r"^.* <(\w+).*$", r"\1", r[0]) for r in rows) == sorted(
        [e.tag for e in elements] + [c.tag for c in sensor_parts]
    )
    assert {r[1] for r in rows} <= {"exact", "not represented"}
    statuses = {e.item.split(" at ")[0]: e.status for e in imported.mapping.entries}
    assert statuses["integrator"] == statuses["sampler"] == "not represented"
    common = (DOCS / ".." / ".." / "common").resolve()
    assert {Path(f[0]) for f in record["files"]} == {
        (DOCS / "bsdf_plastic_shiny.xml"),
        (DOCS / "include" / "matpreview.xml"),
        common / "meshes" / "matpreview.serialized",
        common / "textures" / "museum.exr",
    }


@needs_external
def test_record_lists_the_includes_and_meshes_of_the_cornell_box(tmp_path: Path) -> None:
    import_xml(CBOX / "cbox-rgb.xml", tmp_path / "c.toml", params={"res": 16}, measure=False)
    record = read_record(tmp_path / "c.toml")
    listed = {Path(f[0]) for f in record["files"]}
    text = (CBOX / "cbox-rgb.xml").read_text()
    includes = {CBOX / name for name in re.findall(r'<include filename="([^"]+)"', text)}
    meshes = set((CBOX / "meshes").glob("*.obj"))
    assert listed == {CBOX / "cbox-rgb.xml"} | includes | meshes
    assert all(len(f[3]) == 64 for f in record["files"])  # SHA-256 of each


def test_xml_scene_given_to_render_is_reused_until_a_file_it_reads_changes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from localillum_cli.xml_scenes import imported_toml

    monkeypatch.setenv("LOCALILLUM_CACHE", str(tmp_path / "cache"))
    (tmp_path / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    xml = tmp_path / "s.xml"
    xml.write_text(scene_xml('<shape type="obj"><string name="filename" value="tri.obj"/></shape>' + LIGHT))
    first = imported_toml(xml)
    stamp = first.stat().st_mtime_ns
    assert imported_toml(xml) == first and first.stat().st_mtime_ns == stamp  # reused
    (tmp_path / "tri.obj").write_text("v 0 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\n")
    again = imported_toml(xml)
    assert again == first and again.stat().st_mtime_ns != stamp  # imported again
    outside = tmp_path / "sub"
    outside.mkdir()
    (outside / "o.xml").write_text(
        scene_xml('<shape type="obj"><string name="filename" value="../tri.obj"/></shape>' + LIGHT)
    )
    with pytest.raises(XMLImportError, match=r"--allow-outside` and give SCENE.toml instead"):
        imported_toml(outside / "o.xml")


def test_sphere_is_imported_as_the_sphere_mitsuba_renders(tmp_path: Path) -> None:
    # Mitsuba keeps a sphere's centre and radius and ignores a non-uniform to_world (it warns):
    # the import must not turn it into the ellipsoid the matrix describes. The mapping says exact,
    # so the imported scene's reference equals Mitsuba's render of the XML within the noise.
    from comparison.measures.metrics import mitsuba_variance_floor, z_test
    from reference.render import render_reference
    from reference.xmlimport.original import render_original

    body = (
        '<shape type="sphere"><transform name="to_world"><scale x="1" y="2" z="1"/><translate x="0.3"/>'
        "</transform></shape>" + LIGHT
    )
    (tmp_path / "s.xml").write_text(scene_xml(body, sensor=SENSOR.replace('value="8"', 'value="16"')))
    imported = import_xml(tmp_path / "s.xml", tmp_path / "s.toml", measure=False)
    (shape,) = imported.scene.shapes
    np.testing.assert_allclose(shape.world_from_object[:3, :3], np.eye(3), atol=1e-6)
    np.testing.assert_allclose(shape.world_from_object[:3, 3], [0.3, 0.0, 0.0], atol=1e-6)
    assert imported.mapping["shapes[0]"].status == "exact"
    original = render_original(tmp_path / "s.xml", "direct", spp=256, seed=3)
    translated = render_reference(imported.scene, "direct", spp=256, seed=4, progress=False)
    result = z_test(
        image_true=original.radiance,
        image_test=translated.radiance,
        variance_true=original.variance_of_mean,
        variance_test=translated.variance_of_mean,
        min_variance_of_mean=mitsuba_variance_floor(256),
    )
    assert result.passed, result.summary()


def test_paired_size_is_unbiased_by_the_noise() -> None:
    # Synthetic batches with a known difference: the estimate must find mean(w delta^2) whether
    # the two renders' noise is shared (paired seeds) or not, and not the noise on top of it.
    from reference.xmlimport.standins import paired_size

    rng = np.random.default_rng(5)
    truth = rng.uniform(0.2, 1.0, (64, 64, 3))
    delta = 0.01 * rng.standard_normal(truth.shape)
    expected = float(np.mean(delta**2 / (truth**2 + 1e-2)))
    for shared in (0.0, 0.9):
        common = rng.standard_normal((8, *truth.shape))
        own = rng.standard_normal((2, 8, *truth.shape))
        noise = 0.015 * (shared * common + math.sqrt(1 - shared**2) * own)  # std per batch
        size, part = paired_size(truth + noise[0], truth + delta + noise[1])
        if shared == 0.0:
            assert part > 0.4 * expected  # the noise is of the effect's size...
        assert size == pytest.approx(expected, rel=0.1), shared  # ...and is taken out
