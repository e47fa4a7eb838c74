"""A scene's environment map on both sides: Mitsuba's ``envmap`` is what the raster looks up.

* The translation's ``envmap`` (the raster's texels as a Bitmap, scale, to_world) evaluates to the
  raster's lookup in every direction (``localillum.latlong``: Mitsuba's convention, rotation and
  scale included), and Mitsuba reading the map file itself sees the same texels.
* A mirror sphere under a smooth map, and the map seen behind it: the rasterizer (cube map,
  16 spp) against Mitsuba (``direct`` rung, 256 spp), per-pixel z-test against the reference's
  variance, the silhouette band left out.
* A diffuse sphere under the map without lights: Mitsuba's ``unshadowed`` rung is rho E(n) / pi,
  with E(n) from ``latlong.irradiance`` (the quadrature behind the stated ambient error), while the
  lecture's ambient k_a I_a stands for it with the solid-angle mean: that relMSE is printed.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from comparison.measures.metrics import mitsuba_variance_floor, silhouette_band, z_test
from localillum.imageio import write_exr
from localillum.latlong import ambient_error, irradiance, lookup, to_map
from localillum.render import render
from localillum.scenefile import parse_scene
from localillum.settings import RenderSettings
from reference.render import render_reference
from reference.translate import mitsuba_scene
from reference.variant import import_mitsuba, select_variant

SPP = 256


def _smooth_map(path: Path, height: int = 12, width: int = 24) -> np.ndarray:
    """A smooth, asymmetric map (no mirror symmetry in u or v): row i at theta = i pi / (H - 1)."""
    theta = np.arange(height)[:, None] / (height - 1) * np.pi
    phi = (np.arange(width)[None, :] + 0.5) / width * 2.0 * np.pi
    texels = np.stack(
        [
            1.0 + 0.8 * np.cos(phi) * np.sin(theta),
            1.0 + 0.5 * np.cos(theta) + 0.0 * phi,
            1.0 + 0.6 * np.sin(phi + 0.7) * np.sin(theta),
        ],
        axis=-1,
    ).astype(np.float32)
    write_exr(path, {"RGB": texels})
    return texels


def _scene(tmp_path: Path, material: dict, **environment: object):
    table = {
        "camera": {
            "origin": [0.3, 0.4, 3.0],
            "target": [0.0, 0.0, 0.0],
            "fov": 40.0,
            "width": 48,
            "height": 48,
        },
        "materials": {"m": material},
        "shapes": [{"type": "sphere", "material": "m", "radius": 0.9}],
        "environment": {
            "map": "sky.exr",
            "scale": 1.5,
            "transform": [{"rotate": {"axis": [1.0, 1.0, 0.0], "angle": 30.0}}],
            **environment,
        },
    }
    return parse_scene(table, str(tmp_path / "scene.toml"), tmp_path)


def _emitter_eval(mi, emitter, directions: np.ndarray) -> np.ndarray:
    import drjit as dr

    si = dr.zeros(mi.SurfaceInteraction3f, directions.shape[0])
    si.wi = mi.Vector3f(*(-directions.T))  # wi points away from the direction looked along
    return np.array(emitter.eval(si), dtype=np.float64).reshape(3, -1).T


def test_translated_envmap_is_the_raster_lookup_in_every_direction(tmp_path: Path) -> None:
    _smooth_map(tmp_path / "sky.exr")
    scene = _scene(tmp_path, {"k_d": 0.5})
    env = scene.environment
    variant = select_variant()
    mi = import_mitsuba(variant)
    mi_scene, mapping = mitsuba_scene(scene, integrator="direct", variant=variant)
    (emitter,) = [e for e in mi_scene.emitters() if "EnvironmentMap" in str(e)]
    rng = np.random.default_rng(5)
    d = rng.normal(size=(4000, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    theirs = _emitter_eval(mi, emitter, d)
    ours = env.scale * lookup(env.texels, to_map(d, env.world_from_map))
    np.testing.assert_allclose(ours, theirs, rtol=2e-5, atol=2e-5)
    assert mapping["environment"].status == "exact"
    assert mapping["environment (raster)"].status == "approximated"
    # Mitsuba reading the file itself (the original XML's way) sees the same texels.
    rotation = np.eye(4)
    rotation[:3, :3] = env.world_from_map
    to_world = mi.ScalarTransform4f(rotation.tolist())
    own = mi.load_dict({"type": "envmap", "filename": env.file, "scale": env.scale, "to_world": to_world})
    np.testing.assert_allclose(_emitter_eval(mi, own, d), theirs, rtol=1e-6, atol=1e-6)


def test_mirror_sphere_and_background_agree_with_mitsuba(tmp_path: Path) -> None:
    _smooth_map(tmp_path / "sky.exr")
    scene = _scene(tmp_path, {"k_d": 0.0, "k_m": [0.9, 0.8, 0.7]})
    image = render(scene, RenderSettings(tessellation=96, samples_per_pixel=16, environment_resolution=128))
    reference = render_reference(scene, "direct", spp=SPP, seed=3, cache_dir=None, progress=False)
    band = silhouette_band(image.shape_id, 1)
    result = z_test(
        image_true=reference.radiance,
        image_test=image.radiance,
        variance_true=reference.variance_of_mean,
        min_variance_of_mean=mitsuba_variance_floor(SPP),
        exclude=band,
    )
    truth = np.asarray(reference.radiance, np.float64)
    keep = ~band
    relmse = float(np.mean(((image.radiance - truth) ** 2 / (truth**2 + 1e-2))[keep]))
    noise = float(np.mean((np.asarray(reference.variance_of_mean) / (truth**2 + 1e-2))[keep]))
    print(
        f"\nmirror sphere + background under a 24x12 map: {result.summary()}; relMSE {relmse:.3g}, noise {noise:.3g}"
    )
    assert result.passed, result.summary()
    assert (image.shape_id == 0).sum() > 800 and (image.shape_id < 0).sum() > 500  # both were compared
    # The map's u mirrored (a plausible convention slip) is seen by the test.
    flipped = parse_scene(
        {**_table_of(scene), "environment": {**_table_of(scene)["environment"], "map": _flipped(tmp_path)}},
        str(tmp_path / "flipped.toml"),
        tmp_path,
    )
    wrong = render(flipped, RenderSettings(tessellation=96, samples_per_pixel=16, environment_resolution=128))
    assert not z_test(
        image_true=reference.radiance,
        image_test=wrong.radiance,
        variance_true=reference.variance_of_mean,
        min_variance_of_mean=mitsuba_variance_floor(SPP),
        exclude=band,
    ).passed


def _table_of(scene) -> dict:
    from localillum.scenefile import scene_table

    return scene_table(scene)


def _flipped(tmp_path: Path) -> str:
    from localillum.imageio import read_exr

    texels = read_exr(tmp_path / "sky.exr")[0]["RGB"]
    write_exr(tmp_path / "flipped.exr", {"RGB": np.ascontiguousarray(texels[:, ::-1])})
    return str(tmp_path / "flipped.exr")


def test_diffuse_sphere_is_rho_irradiance_over_pi_and_the_ambient_error_is_stated(tmp_path: Path) -> None:
    _smooth_map(tmp_path / "sky.exr")
    scene = _scene(tmp_path, {"k_d": 0.5}, visible=False)
    env = scene.environment
    image = render(scene, RenderSettings(tessellation=96, aovs=True))
    reference = render_reference(scene, "unshadowed", spp=SPP, seed=4, cache_dir=None, progress=False)
    sphere = (image.shape_id == 0) & ~silhouette_band(image.shape_id, 2)
    normals = np.asarray(image.normal, np.float64)[sphere]
    exact = 0.5 * irradiance(env.texels, env.scale, to_map(normals, env.world_from_map), rows=128) / math.pi
    expected = np.zeros_like(np.asarray(reference.radiance, np.float64))
    expected[sphere] = exact
    result = z_test(
        image_true=reference.radiance,
        image_test=expected,
        variance_true=reference.variance_of_mean,
        min_variance_of_mean=mitsuba_variance_floor(SPP),
        exclude=~sphere,
    )
    truth = np.asarray(reference.radiance, np.float64)[sphere]
    ambient = np.asarray(image.radiance, np.float64)[sphere]  # k_a I_a: the lecture's constant
    np.testing.assert_allclose(ambient, np.broadcast_to(0.5 * env.ambient, ambient.shape), rtol=2e-7)
    seen = float(np.mean((ambient - truth) ** 2 / (truth**2 + 1e-2)))
    stated = ambient_error(env.texels, env.scale)
    print(
        f"\ndiffuse sphere under the map: rho E(n)/pi vs Mitsuba unshadowed: {result.summary()}; "
        f"k_a I_a vs Mitsuba on the visible sphere: relMSE {seen:.3g}; stated (all normals, rho = 1): {stated:.3g}"
    )
    assert result.passed, result.summary()
    assert seen > 10 * float(np.mean(np.asarray(reference.variance_of_mean)[sphere] / (truth**2 + 1e-2)))
    assert stated > 0.0


def test_museum_map_reads_as_mitsuba_reads_it(external_dir: Path, tmp_path: Path) -> None:
    museum = external_dir / "mitsuba-data" / "common" / "textures" / "museum.exr"
    table = {
        "camera": {"origin": [0.0, 0.0, 3.0], "target": [0.0, 0.0, 0.0], "fov": 40.0},
        "environment": {"map": str(museum), "scale": 3.0},
    }
    env = parse_scene(table, str(tmp_path / "museum.toml"), tmp_path).environment
    mi = import_mitsuba(select_variant())
    own = mi.load_dict({"type": "envmap", "filename": str(museum), "scale": 3.0})
    rng = np.random.default_rng(8)
    d = rng.normal(size=(4000, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    ours = env.scale * lookup(env.texels, to_map(d, env.world_from_map))
    np.testing.assert_allclose(ours, _emitter_eval(mi, own, d), rtol=1e-4, atol=1e-4)
    print(
        f"\nmuseum.exr x 3: I_a = {env.ambient.tolist()}, ambient relMSE (white, all normals) {ambient_error(env.texels, 3.0):.3g}"
    )


def test_import_references_the_map_and_reads_outside_only_when_allowed(tmp_path: Path) -> None:
    from reference.xmlimport import XMLImportError, import_xml
    from tests.support.import_probes import scene_xml

    (tmp_path / "sky").mkdir()
    _smooth_map(tmp_path / "sky" / "env.exr")
    scene_folder = tmp_path / "scene"
    scene_folder.mkdir()
    body = (
        '<shape type="sphere"><bsdf type="conductor"><string name="material" value="none"/></bsdf></shape>'
        '<emitter type="envmap"><string name="filename" value="../sky/env.exr"/><float name="scale" value="2"/>'
        '<transform name="to_world"><rotate y="1" angle="40"/><translate z="5"/></transform></emitter>'
    )
    (scene_folder / "s.xml").write_text(scene_xml(body))
    with pytest.raises(XMLImportError, match=r"env\.exr \(environment map\), outside the scene's folder"):
        import_xml(scene_folder / "s.xml", scene_folder / "s.toml", measure=False)
    imported = import_xml(scene_folder / "s.xml", scene_folder / "s.toml", measure=False, allow_outside=True)
    env = imported.scene.environment
    assert env is not None and env.file == str((tmp_path / "sky" / "env.exr").resolve()) and env.scale == 2.0
    assert not list(scene_folder.rglob("*.exr"))  # referenced, not copied
    angle = math.radians(40.0)
    rotation = [
        [math.cos(angle), 0.0, math.sin(angle)],
        [0.0, 1.0, 0.0],
        [-math.sin(angle), 0.0, math.cos(angle)],
    ]
    np.testing.assert_allclose(env.world_from_map, rotation, atol=1e-6)  # the translation dropped
    assert str(env.file) in (scene_folder / "s.toml").read_text()
