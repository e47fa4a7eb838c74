"""Import of Mitsuba 3 XML scenes (issue 13) on real scenes nobody on the project wrote.

The external scenes are read from ``$LOCALILLUM_EXTERNAL`` if set, else ``../shared/external``
beside the checkout (the project layout); tests that need them skip with the reason when
neither exists.

What is checked against what:

* ``mitsuba-cbox/cbox-rgb.xml``: the imported geometry, camera and emitter against the numbers of
  the XML and of its OBJ files (read here with ``localillum.meshio``, independently of Mitsuba);
  the imported scene's raster image against Mitsuba's render of the ORIGINAL XML
  (``render_original``, its integrator replaced by the unshadowed / direct rung) with the
  variance-aware z-test, where the local model is exact: every pixel outside a silhouette/crease
  band for the unshadowed rung; for the direct rung also outside the pixels from which any of
  8 x 8 points of the luminaire is occluded (shadow rays traced in the XML scene), grown by one
  pixel.
* ``mitsuba-data/docs/scenes``: the mapping records of the spot + constant + checkerboard scene
  and of the two-sided Cornell box with a Gaussian filter.
* BSDF fits and refusals, and bad XML (syntax error, missing mesh, unsupported plugin): a clear
  error naming the file and the element, nothing written.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mitsuba")

from comparison.measures.metrics import mitsuba_variance_floor, silhouette_band, z_test
from localillum import RenderSettings, render
from localillum.meshio import read_mesh, read_obj
from localillum.radiometry import empirical_intensity
from localillum.scene import Scene
from reference.render import render_aovs
from reference.xmlimport import XMLImportError, import_xml, read_record
from reference.xmlimport.loader import load_xml
from reference.xmlimport.original import render_imported_reference, render_original


def _external() -> Path | None:
    candidates = [
        os.environ.get("LOCALILLUM_EXTERNAL"),
        str(Path(__file__).resolve().parents[2].parent / "shared" / "external"),
    ]
    for candidate in candidates:
        if candidate and (Path(candidate) / "mitsuba-cbox" / "cbox-rgb.xml").is_file():
            return Path(candidate)
    return None


EXTERNAL = _external()
needs_external = pytest.mark.skipif(
    EXTERNAL is None, reason="the external scenes are absent ($LOCALILLUM_EXTERNAL, ../shared/external)"
)
CBOX = (EXTERNAL or Path("/absent")) / "mitsuba-cbox"
DOCS = (EXTERNAL or Path("/absent")) / "mitsuba-data" / "docs" / "scenes"
F32 = np.float32


@pytest.fixture(scope="module")
def cbox(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    if EXTERNAL is None:
        pytest.skip("the external scenes are absent")
    out = tmp_path_factory.mktemp("cbox") / "cbox.toml"
    return import_xml(CBOX / "cbox-rgb.xml", out).scene


@needs_external
def test_cbox_camera_is_the_xml_camera(cbox: Scene) -> None:
    camera = cbox.camera
    # <lookat origin="278, 273, -800" target="278, 273, -799" up="0, 1, 0"/>, fov 39.3077 along
    # the smaller axis of a square $res = 256 film, near_clip 10, far_clip 2800.
    np.testing.assert_array_equal(camera.origin, [278.0, 273.0, -800.0])
    np.testing.assert_array_equal(camera.target, [278.0, 273.0, -799.0])
    np.testing.assert_array_equal(camera.up, [0.0, 1.0, 0.0])
    assert camera.fov == float(F32(39.3077)) and camera.fov_axis == "x"
    assert (camera.width, camera.height, camera.near, camera.far) == (256, 256, 10.0, 2800.0)


@needs_external
def test_cbox_geometry_is_the_obj_files(cbox: Scene) -> None:
    names = ["floor", "ceiling", "back", "greenwall", "redwall", "smallbox", "largebox"]
    assert len(cbox.shapes) == len(names)  # the luminaire became the area light
    for shape, name in zip(cbox.shapes, names, strict=True):
        obj = read_obj(CBOX / "meshes" / f"cbox_{name}.obj")
        mesh = read_mesh(shape.file)
        assert shape.kind == "mesh" and Path(shape.file).suffix == ".ply"
        np.testing.assert_array_equal(shape.world_from_object, np.eye(4))
        # The same triangles: every imported corner is an OBJ vertex (float32), and the sets of
        # triangles agree (as sets of corner coordinates).
        ours = {tuple(sorted(map(tuple, mesh.positions[f]))) for f in mesh.faces}
        theirs = {
            tuple(sorted(map(tuple, obj.positions.astype(F32).astype(np.float64)[f]))) for f in obj.faces
        }
        assert ours == theirs, name
    materials = {shape.material for shape in cbox.shapes}
    assert materials == {"white", "green", "red", "box"}
    np.testing.assert_allclose(cbox.materials["box"].k_d, [0.45, 0.30, 0.90], rtol=1e-6)
    np.testing.assert_allclose(cbox.materials["red"].k_d, [0.570068, 0.0430135, 0.0443706], rtol=1e-6)


@needs_external
def test_cbox_emitter_is_the_luminaire(cbox: Scene) -> None:
    (light,) = cbox.lights
    assert light.kind == "area"
    np.testing.assert_array_equal(light.intensity, np.array([18.387, 10.9873, 2.75357], F32))
    luminaire = read_obj(CBOX / "meshes" / "cbox_luminaire.obj").positions + np.array([0.0, -0.5, 0.0])
    square = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [1, 1, 0, 1], [-1, 1, 0, 1]], dtype=np.float64)
    corners = (square @ light.world_from_object.T)[:, :3]
    assert {tuple(np.round(c, 4)) for c in corners} == {tuple(np.round(c, 4)) for c in luminaire}
    np.testing.assert_allclose(light.normal, [0.0, -1.0, 0.0], atol=1e-12)  # it shines down


@needs_external
def test_cbox_mapping_and_record(tmp_path: Path) -> None:
    imported = import_xml(CBOX / "cbox-rgb.xml", tmp_path / "c.toml", params={"res": 32})
    assert imported.scene.camera.width == 32  # $res
    statuses = {entry.item: entry.status for entry in imported.mapping.entries}
    luminaire = [item for item in statuses if ".emitter (AreaLight on OBJMesh) at " in item]
    assert len(luminaire) == 1 and statuses[luminaire[0]] == "approximated"  # its BSDF dropped
    assert "shapes.xml:3 <shape" in luminaire[0]  # named by its element
    # The XML's integrator and sampler are recorded as not used; everything else is exact.
    unused = [item for item, status in statuses.items() if status == "not represented"]
    assert sorted(i.split(" at ")[0] for i in unused) == ["film settings", "integrator", "sampler"], unused
    assert all(s == "exact" for item, s in statuses.items() if item not in luminaire + unused)
    record = read_record(tmp_path / "c.toml")
    assert record is not None and record["source"] == str((CBOX / "cbox-rgb.xml").resolve())
    assert record["params"] == {"res": 32} and record["mapping"] == imported.mapping


def _raster(scene: Scene, s: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Radiance box-averaged over s x s centre samples, and the band of pixels next to an id
    change between any two neighbouring sub-samples (silhouettes, creases between shapes, the
    luminaire's edge), grown by one pixel."""
    settings = RenderSettings(shading="phong", normals="analytic", area_light_samples=16)
    h, w = scene.camera.height, scene.camera.width
    image = render(scene.with_camera(width=w * s, height=h * s), settings)
    radiance = image.radiance.astype(np.float64).reshape(h, s, w, s, 3).mean(axis=(1, 3))
    ids = image.shape_id
    mark = np.zeros(ids.shape, bool)
    for a, b in ((ids[:, 1:], ids[:, :-1]), (ids[1:], ids[:-1])):
        change = a != b
        if a.shape[0] == ids.shape[0]:
            mark[:, 1:] |= change
            mark[:, :-1] |= change
        else:
            mark[1:] |= change
            mark[:-1] |= change
    mixed = mark.reshape(h, s, w, s).any(axis=(1, 3))
    return radiance, mixed | silhouette_band(mixed.astype(np.int32), 1)


def _occluded(scene: Scene, xml: Path, params: dict[str, int], s: int = 4) -> np.ndarray:
    """(H, W) pixels from whose sub-sample hit points some of 8 x 8 luminaire points are occluded
    (shadow rays in the XML scene itself), grown by one pixel."""
    h, w = scene.camera.height, scene.camera.width
    aovs = render_aovs(scene.with_camera(width=w * s, height=h * s))
    p = aovs.position.reshape(-1, 3).astype(np.float64)
    n = aovs.normal.reshape(-1, 3).astype(np.float64)
    hit = aovs.shape_id.reshape(-1) >= 0
    g = (np.arange(8) + 0.5) / 4.0 - 1.0
    u, v = np.meshgrid(g, g)
    on_light = (
        np.stack([u.ravel(), v.ravel(), np.zeros(64), np.ones(64)], 1) @ scene.lights[0].world_from_object.T
    )[:, :3]
    mi, xml_scene = load_xml(xml, params)
    origins = p[hit] + 1e-3 * n[hit]
    blocked = np.zeros(origins.shape[0], bool)
    for q in on_light:
        d = q - origins
        dist = np.linalg.norm(d, axis=1)
        d = d / dist[:, None]
        ray = mi.Ray3f(mi.Point3f(*origins.T), mi.Vector3f(*d.T))
        ray.maxt = mi.Float(dist * (1.0 - 1e-4))
        blocked |= np.array(xml_scene.ray_test(ray), dtype=bool)
    full = np.zeros(p.shape[0], bool)
    full[np.nonzero(hit)[0]] = blocked
    pixels = full.reshape(h, s, w, s).any(axis=(1, 3))
    return pixels | silhouette_band(pixels.astype(np.int32), 1)


@needs_external
@pytest.mark.parametrize("rung", ["unshadowed", "direct"])
def test_cbox_raster_passes_the_z_test_against_mitsuba_rendering_the_xml(tmp_path: Path, rung: str) -> None:
    params = {"res": 64}
    xml = CBOX / "cbox-rgb.xml"
    scene = import_xml(xml, tmp_path / "c.toml", params=params).scene
    reference = render_original(xml, rung, spp=1024, seed=0, params=params)
    raster, band = _raster(scene)
    exclude = band if rung == "unshadowed" else band | _occluded(scene, xml, params)
    result = z_test(
        image_true=reference.radiance,
        image_test=raster,
        variance_true=reference.variance_of_mean,
        min_variance_of_mean=mitsuba_variance_floor(reference.spp),
        exclude=exclude,
    )
    print(
        f"\ncbox-rgb.xml {rung}, 64x64, 1024 spp: {result.summary()}; tested "
        f"{(~exclude).mean():.1%} of pixels (band {band.mean():.1%})"
    )
    assert result.accepted_fraction >= 0.9975, result.summary()
    # Power: a 1 % brighter raster is rejected on the same pixels.
    brighter = z_test(
        image_true=reference.radiance,
        image_test=raster * 1.01,
        variance_true=reference.variance_of_mean,
        min_variance_of_mean=mitsuba_variance_floor(reference.spp),
        exclude=exclude,
    )
    assert not brighter.passed, brighter.summary()


@needs_external
def test_docs_spot_scene_mapping(tmp_path: Path) -> None:
    imported = import_xml(
        DOCS / "emitter_spot_no_texture.xml", tmp_path / "spot.toml", allow_outside=True, measure=False
    )
    scene, mapping = imported.scene, imported.mapping
    spots = [light for light in scene.lights if light.kind == "spot"]
    assert len(spots) == 2 and all(s.falloff == "linear" for s in spots)
    assert [s.cutoff for s in spots] == [20.0, 20.0] and [s.beam_width for s in spots] == [15.0, 15.0]
    np.testing.assert_allclose(spots[0].intensity, empirical_intensity([200.0, 0.0, 0.0]))
    np.testing.assert_array_equal(spots[0].position, [4.0, 0.0, 3.5])
    axis = np.array([0.0, 0.0, 1.0]) - np.array([4.0, 0.0, 3.5])  # lookat target - origin
    np.testing.assert_allclose(spots[0].direction, axis / np.linalg.norm(axis), atol=1e-6)
    np.testing.assert_allclose(scene.ambient, 0.1, rtol=1e-6)
    np.testing.assert_allclose(scene.background, 0.1, rtol=1e-6)
    plane = mapping["materials.bsdf-plane"]
    # checkerboard of 0.4 and 0.2: the mean 0.3, deviating by 0.1 = 33.3 % of it.
    assert plane.status == "approximated" and "33.3 %" in plane.note
    np.testing.assert_allclose(scene.materials["bsdf-plane"].k_d, 0.3, rtol=1e-6)
    sphere = next(s for s in scene.shapes if s.kind == "sphere")
    assert mapping[f"materials.{sphere.material}"].status == "exact"  # Mitsuba's default diffuse
    np.testing.assert_allclose(scene.materials[sphere.material].k_d, 0.5)
    np.testing.assert_allclose(sphere.world_from_object[:3, 3], [0.0, 0.0, 1.0])
    # The constant environment is rendered as such by the imported scene's reference: exact.
    assert all(e.status == "exact" for e in mapping.entries if e.item.startswith("emitters"))


@needs_external
def test_docs_twosided_cbox_mapping(tmp_path: Path) -> None:
    imported = import_xml(
        DOCS / "bsdf_twosided_cbox.xml", tmp_path / "ts.toml", allow_outside=True, measure=False
    )
    scene, mapping = imported.scene, imported.mapping
    assert (
        mapping["film.rfilter"].status == "approximated" and "GaussianFilter" in mapping["film.rfilter"].note
    )
    assert scene.materials["red"].two_sided and not scene.materials["white"].two_sided
    assert mapping["materials.red"].status == "exact" and "twosided" in mapping["materials.red"].note
    np.testing.assert_allclose(scene.ambient, 1.0)
    assert (scene.camera.width, scene.camera.height) == (512, 512)
    np.testing.assert_array_equal(scene.camera.origin, [1000.0, 273.0, -860.0])
    assert len(scene.shapes) == 8 and not any(light.kind == "area" for light in scene.lights)


def _xml(path: Path, body: str) -> Path:
    path.write_text(
        '<scene version="3.0.0"><sensor type="perspective"><float name="fov" value="40"/>'
        '<transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/>'
        '</transform><film type="hdrfilm"><integer name="width" value="16"/>'
        '<integer name="height" value="16"/></film></sensor>' + body + "</scene>"
    )
    return path


@pytest.mark.parametrize(
    ("bsdf", "plugin"),
    [
        (
            '<bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.5, 0.2, 0.1"/></bsdf>',
            "SmoothPlastic",
        ),
        ('<bsdf type="roughplastic"><float name="alpha" value="0.2"/></bsdf>', "RoughPlastic"),
        ('<bsdf type="roughconductor"><float name="alpha" value="0.3"/></bsdf>', "RoughConductor"),
    ],
)
def test_glossy_bsdfs_are_fitted_with_the_measured_size_recorded(
    tmp_path: Path, bsdf: str, plugin: str
) -> None:
    xml = _xml(tmp_path / "b.xml", f'<shape type="sphere">{bsdf}</shape>')
    imported = import_xml(xml, tmp_path / "b.toml")
    (material,) = imported.scene.materials.values()
    entry = imported.mapping[f"materials.{material.name}"]
    assert entry.status == "approximated" and plugin in entry.note and "measured size" in entry.note
    assert material.specular == "blinn" and material.normalization == "physical"
    assert np.all(material.k_d + material.k_s <= 1.0 + 1e-12) and np.any(material.k_s > 0)
    if plugin == "RoughPlastic":
        assert material.shininess == pytest.approx(2.0 / 0.2**2 - 2.0)


def _nothing_written(tmp_path: Path) -> None:
    assert not (tmp_path / "out.toml").exists() and not (tmp_path / "out_meshes").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


@pytest.mark.parametrize(
    ("body", "words"),
    [
        ('<shape type="sphere"><bsdf type="dielectric"/></shape>', "SmoothDielectric"),
        (
            '<shape type="obj"><string name="filename" value="missing.obj"/></shape>',
            ': line 1, col 283 <shape type="obj">: ',
        ),
        ('<shape type="sphere"><bsdf type="diffuse"></shape>', ": line 1, col 326: "),
        ('<shape type="sphere"><bsdf type="nosuchbsdf"/></shape>', '<bsdf type="nosuchbsdf">'),
        ('<emitter type="projector"><float name="scale" value="1"/></emitter>', "'Projector'"),
    ],
)
def test_bad_xml_names_file_and_element_and_writes_nothing(tmp_path: Path, body: str, words: str) -> None:
    xml = _xml(tmp_path / "bad.xml", body)
    with pytest.raises(XMLImportError) as info:
        import_xml(xml, tmp_path / "out.toml")
    message = str(info.value)
    assert message.startswith(f"{xml}: ") and words in message, message
    _nothing_written(tmp_path)


def test_a_failed_import_keeps_the_previous_output(tmp_path: Path) -> None:
    good = _xml(tmp_path / "good.xml", '<shape type="sphere"/>')
    import_xml(good, tmp_path / "out.toml")
    before = (tmp_path / "out.toml").read_bytes()
    bad = _xml(tmp_path / "bad.xml", '<shape type="sphere"><bsdf type="dielectric"/></shape>')
    with pytest.raises(XMLImportError):
        import_xml(bad, tmp_path / "out.toml")
    assert (tmp_path / "out.toml").read_bytes() == before


def test_cli_import_and_render_take_xml(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from localillum_cli.main import main

    monkeypatch.setenv("LOCALILLUM_CACHE", str(tmp_path / "cache"))
    xml = _xml(
        tmp_path / "s.xml",
        '<shape type="sphere"/><emitter type="point">'
        '<point name="position" x="1" y="2" z="3"/><rgb name="intensity" value="10"/></emitter>',
    )
    assert main(["import", str(xml), "-o", str(tmp_path / "s.toml")]) == 0
    out = capsys.readouterr().out
    assert 'emitters[0] (PointLight) at s.xml:1 <emitter type="point">: exact' in out and "mapping: " in out
    assert main(["render", str(xml), "-o", str(tmp_path / "r.exr")]) == 0
    assert (tmp_path / "r.exr").is_file()
    bad = _xml(tmp_path / "bad.xml", '<shape type="sphere"><bsdf type="dielectric"/></shape>')
    assert main(["import", str(bad), "-o", str(tmp_path / "b.toml")]) == 2
    assert "SmoothDielectric" in capsys.readouterr().err


@needs_external
def test_import_cause_is_nil_where_the_mapping_is_exact_and_measured_where_not(tmp_path: Path) -> None:
    """The gap chain's "import / material mapping" cause: the original XML vs the imported scene
    translated back (``render_imported_reference``), noisy vs noisy on the same rung. Exact
    mapping (cbox-rgb, unshadowed rung: the dropped luminaire BSDF lights nothing there): the
    z-test accepts. A checkerboard replaced by its mean (the docs' spot scene): it rejects."""
    cases = [
        (CBOX / "cbox-rgb.xml", {"res": 32}, True, 256),
        (DOCS / "emitter_spot_no_texture.xml", {}, False, 16),
    ]  # 683 x 512: few samples
    for xml, params, exact, spp in cases:
        scene = import_xml(
            xml, tmp_path / f"{xml.stem}.toml", params=params, allow_outside=True, measure=False
        ).scene
        original = render_imported_reference(scene, "unshadowed", spp=spp, source="original")
        translated = render_imported_reference(scene, "unshadowed", spp=spp, seed=1, source="translated")
        assert original.mapping == read_record(tmp_path / f"{xml.stem}.toml")["mapping"]
        result = z_test(
            image_true=original.radiance,
            image_test=translated.radiance,
            variance_true=original.variance_of_mean,
            variance_test=translated.variance_of_mean,
            min_variance_of_mean=mitsuba_variance_floor(spp),
        )
        print(f"\n{xml.name}: original XML vs translated import (unshadowed): {result.summary()}")
        assert result.passed == exact, result.summary()


def test_analytic_shapes_rectangle_emitter_directional_and_envmap(tmp_path: Path) -> None:
    from localillum.imageio import write_exr

    pixels = np.zeros((8, 16, 3), np.float32)
    pixels[:4] = [2.0, 1.0, 0.5]  # upper half bright, lower half dark: mean (1, 0.5, 0.25)
    write_exr(tmp_path / "env.exr", {"RGB": pixels})
    body = (
        '<shape type="disk"><transform name="to_world"><translate x="1"/></transform></shape>'
        '<shape type="cylinder"><float name="radius" value="0.3"/></shape>'
        '<shape type="rectangle"><transform name="to_world"><scale x="0.5" y="0.25"/>'
        '<translate z="2"/></transform><emitter type="area"><rgb name="radiance" value="3"/>'
        "</emitter></shape>"
        '<emitter type="directional"><vector name="direction" x="0" y="0" z="-1"/>'
        '<rgb name="irradiance" value="2"/></emitter>'
        f'<emitter type="envmap"><string name="filename" value="{tmp_path / "env.exr"}"/></emitter>'
    )
    imported = import_xml(_xml(tmp_path / "a.xml", body), tmp_path / "a.toml")
    scene, mapping = imported.scene, imported.mapping
    assert [s.kind for s in scene.shapes] == ["disk", "cylinder"]
    np.testing.assert_allclose(scene.shapes[0].world_from_object[:3, 3], [1.0, 0.0, 0.0])
    np.testing.assert_allclose(np.linalg.norm(scene.shapes[1].world_from_object[:3, 0]), 0.3, rtol=1e-6)
    kinds = {light.kind: light for light in scene.lights}
    area = kinds["area"]
    np.testing.assert_allclose(area.intensity, 3.0)
    np.testing.assert_allclose(area.world_from_object[:3, :2], [[0.5, 0], [0, 0.25], [0, 0]], atol=1e-7)
    np.testing.assert_allclose(area.normal, [0.0, 0.0, 1.0])
    np.testing.assert_allclose(kinds["directional"].intensity, 2.0 / np.pi)
    np.testing.assert_allclose(kinds["directional"].direction, [0.0, 0.0, -1.0], atol=1e-7)
    # The map is the scene's environment (referenced, not copied), its mean the raster's ambient.
    assert "ambient" not in kinds and scene.environment is not None
    assert scene.environment.file == str(tmp_path / "env.exr") and scene.environment.visible
    np.testing.assert_array_equal(scene.environment.texels, pixels)
    np.testing.assert_allclose(scene.ambient, [1.0, 0.5, 0.25], rtol=1e-6)
    np.testing.assert_allclose(scene.background, 0.0)  # the camera sees the map itself
    envmap, ambient = [e for e in mapping.entries if "EnvironmentMapEmitter" in e.item]
    assert envmap.status == "exact" and "referenced, not copied" in envmap.note
    assert ambient.status == "approximated" and ambient.item.endswith("the raster's ambient")
    assert "solid-angle mean" in ambient.note and "measured size: relMSE" in ambient.note
