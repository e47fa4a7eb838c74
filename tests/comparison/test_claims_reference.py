"""The claims measured against Mitsuba references: each rule on the claim's own scene and on one
where its verdict flips (issue 21, scope 1), from real renders (32-64 px, a few dozen spp)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("mitsuba")

from support.claims import builtin, context, edited, verdict

from comparison.artefact_measures.context import ArtefactContext
from comparison.artefact_measures.mirror import mirror_effect
from comparison.course.claims import CONTRARY, PREDICTED
from comparison.gap.chain import SHADOW_SPLIT_CHAIN_NAMES as CHAIN_NAMES
from comparison.gap.chain import ChainImage, decompose, raster_shadowed_image
from comparison.gap.radiosity import compare_radiosity
from comparison.study.variants import physical_scene
from localillum.radiosity.precompute import load_or_precompute
from localillum.render import render


def test_first_order_leaves_out_the_room_s_bounces_not_a_lone_sphere_s(tmp_path):
    result, measured = verdict(
        "local_first_order", context(builtin("cornell_box", 32), tmp_path, ("direct", "gi"))
    )
    assert result == PREDICTED and measured.value > 0.15
    result, measured = verdict(
        "local_first_order", context(builtin("lambert_sphere", 32), tmp_path, ("direct", "gi"))
    )
    assert result == CONTRARY and abs(measured.value) < 0.02


def test_ambient_stands_in_for_a_room_not_for_a_lone_sphere(tmp_path):
    assert (
        verdict("ambient_stands_in", context(builtin("ambient_only", 32), tmp_path, ("gi",), 32))[0]
        == PREDICTED
    )
    result, measured = verdict(
        "ambient_stands_in", context(builtin("lambert_sphere", 32), tmp_path, ("gi",), 32)
    )
    assert result == CONTRARY and measured.value < 0.2


@pytest.mark.parametrize(
    ("key", "scene"),
    [
        ("lambert_cosine", "lambert_sphere"),
        ("inverse_square", "attenuation"),
        ("lights_mapping", "lights_spot"),
    ],
)
def test_light_mappings_hold_and_the_empirical_law_breaks_them(tmp_path, key, scene):
    assert verdict(key, context(builtin(scene, 32), tmp_path, ("unshadowed",), 64))[0] == PREDICTED
    result, measured = verdict(
        key, context(builtin("attenuation_empirical", 32), tmp_path, ("unshadowed",), 64)
    )
    assert result == CONTRARY and measured.value > 0.01


def _glossy(table):
    table["materials"]["diffuse"].update(k_d=0.4, k_s=0.5, shininess=20.0)


def test_view_dependence_flips_between_lambert_and_a_glossy_sphere(tmp_path):
    matte = context(builtin("lambert_sphere", 48), tmp_path, ("direct",), 64)
    glossy = context(edited(builtin("lambert_sphere", 48), "glossy", _glossy), tmp_path, ("direct",), 64)
    assert verdict("lambert_view_independent", matte)[0] == PREDICTED
    assert verdict("specular_view_dependent", matte)[0] == CONTRARY
    assert verdict("lambert_view_independent", glossy)[0] == CONTRARY
    assert verdict("specular_view_dependent", glossy)[0] == PREDICTED


def _no_blocker(table):
    table["shapes"] = [s for s in table["shapes"] if s["type"] == "rectangle"]


def test_shadow_maps_matter_only_where_something_casts_a_shadow(tmp_path):
    scene = builtin("lights_point", 32)
    assert verdict("shadow_rays", context(scene, tmp_path, ("direct",), 64))[0] == PREDICTED
    result, _measured = verdict(
        "shadow_rays", context(edited(scene, "floor only", _no_blocker), tmp_path, ("direct",), 64)
    )
    assert result != PREDICTED


def _tiny_light(table):
    light = table["lights"][0]
    light["transform"] = [{"scale": [0.03, 0.03, 1.0]}, *light["transform"][1:]]
    light["radiance"] = 8.0 * (0.5 / 0.03) ** 2  # the same power from a 3 cm square


@pytest.mark.slow  # about 13 s on 2 shared cores: 2 x 16 shadow maps of 1024^2
def test_area_light_samples_matter_only_for_a_large_light(tmp_path):
    scene = builtin("lights_area", 32)
    assert verdict("area_penumbra", context(scene, tmp_path, ("direct",), 64))[0] == PREDICTED
    result, _ = verdict(
        "area_penumbra", context(edited(scene, "tiny light", _tiny_light), tmp_path, ("direct",), 64)
    )
    assert result != PREDICTED


def test_gouraud_misses_highlights_on_a_coarse_mesh_only(tmp_path):
    scene = builtin("phong_highlights", 96)
    coarse = context(scene, tmp_path, ("unshadowed",), 32)
    result, measured = verdict("gouraud_misses_highlight", coarse)
    assert result == PREDICTED and measured.value > 0.1
    fine = context(scene, tmp_path, ("unshadowed",), 32, chosen=coarse.chosen.replace(tessellation=128))
    assert verdict("gouraud_misses_highlight", fine)[0] != PREDICTED


def test_a_polygonal_silhouette_only_at_a_coarse_tessellation(tmp_path):
    scene = builtin("interpolation_silhouette", 48)
    ctx = context(scene, tmp_path, ("unshadowed",), 16)
    assert (
        verdict("silhouette_polygonal", replace(ctx, chosen=ctx.chosen.replace(tessellation=8)))[0]
        == PREDICTED
    )
    assert (
        verdict("silhouette_polygonal", replace(ctx, chosen=ctx.chosen.replace(tessellation=128)))[0]
        == CONTRARY
    )


def test_bad_vertex_normals_flip_with_analytic_normals(tmp_path):
    scene = builtin("interpolation_bad_normals", 48)
    ctx = context(scene, tmp_path, ("unshadowed",), 32)
    assert verdict("bad_vertex_normals", ctx)[0] == PREDICTED
    good = context(scene, tmp_path, ("unshadowed",), 32, chosen=ctx.chosen.replace(normals="analytic"))
    result, measured = verdict("bad_vertex_normals", good)
    assert result != PREDICTED and measured.value < 1.2


def _boxes(table):
    for shape, x in zip(table["shapes"], (-1.3, 1.3), strict=True):
        shape.update(type="box", transform=[{"scale": [0.7, 0.7, 0.7]}, {"translate": [x, 0.0, 0.0]}])
        for key in ("center", "radius", "p0", "p1"):
            shape.pop(key, None)
    table["lights"] = [{"type": "directional", "direction": [-0.4, -0.5, -1.0], "intensity": 1.0}]


def test_refinement_pays_on_curved_shapes_not_on_boxes(tmp_path):
    scene = builtin("shading_lowpoly", 48)
    assert verdict("refine_triangulation", context(scene, tmp_path, ("unshadowed",), 32))[0] == PREDICTED
    result, measured = verdict(
        "refine_triangulation", context(edited(scene, "boxes", _boxes), tmp_path, ("unshadowed",), 32)
    )
    assert result == CONTRARY and measured.value < 2.0


def _mirror_alone(table):
    table["shapes"] = [s for s in table["shapes"] if s["name"] == "mirror"]


def test_the_cube_map_helps_only_where_there_is_something_to_reflect(tmp_path):
    for scene, expected in (
        (builtin("reflection_mirror", 40), PREDICTED),
        (edited(builtin("reflection_mirror", 40), "mirror alone", _mirror_alone), None),
    ):
        ctx = context(scene, tmp_path / scene.source[-12:].replace("/", "_"), ("gi",), 32)
        artefact = ArtefactContext(ctx.scene, ctx.config, ctx.refs, ctx.chosen, ctx.scene_dir, ctx.scene)
        ctx = replace(ctx, artefacts={"measures": [mirror_effect(artefact)]})
        result = verdict("mirror_cube_map", ctx)[0]
        # nothing to reflect: both errors at the reference's noise, the rule's 2 x not met
        assert result == expected if expected else result != PREDICTED, scene.source


def _gap_with_radiosity(ctx, max_shots: int | None = None) -> dict:
    """The gap chain of ``ctx``'s scene and its radiosity comparison, as comparison.analysis.scene
    builds them (the claims stage reads ``gap["radiosity"]``)."""
    scene, config = ctx.scene, ctx.config
    physical, _ = physical_scene(scene)
    arrays = {
        "empirical": render(scene, ctx.chosen).radiance,
        "fine_phong": render(scene, config.fine).radiance,
        "physical": render(physical, config.fine).radiance,
        **{k: ctx.refs[k].radiance for k in ("unshadowed", "direct", "gi")},
    }
    shadowed = render(physical, config.fine.replace(shadows="map", shadow_map_resolution=256)).radiance
    arrays = {k: np.asarray(v, np.float64) for k, v in arrays.items()}
    arrays["raster_shadowed"] = raster_shadowed_image(arrays["unshadowed"], arrays["physical"], shadowed)
    chain = [ChainImage(n, label, arrays[n], None) for n, label in CHAIN_NAMES]
    gap = decompose(chain)
    settings = config.radiosity_for(scene).replace(radiosity_patches=128)
    if max_shots is not None:
        settings = settings.replace(radiosity_max_iterations=max_shots)
    baked = load_or_precompute(scene, settings, ctx.references.cache_dir)
    image = render(scene, settings, radiosity=baked).radiance
    comparison = compare_radiosity(
        gap,
        arrays["empirical"],
        arrays["gi"],
        image,
        label="test",
        settings={},
        precompute_seconds=0.0,
        frame_seconds=0.0,
    )
    return {**gap.to_dict(), "radiosity": comparison.to_dict()}


def test_radiosity_recovers_the_indirect_light_once_it_has_shot(tmp_path):
    ctx = context(builtin("cornell_box", 24), tmp_path, ("unshadowed", "direct", "gi"), 16)
    assert verdict("radiosity_recovers", replace(ctx, gap=_gap_with_radiosity(ctx)))[0] == PREDICTED
    assert (
        verdict("radiosity_recovers", replace(ctx, gap=_gap_with_radiosity(ctx, max_shots=1)))[0] == CONTRARY
    )


@pytest.mark.slow  # about 30 s on 2 shared cores: three million triangles
def test_the_physical_image_is_expensive_unless_the_raster_has_a_million_triangles(tmp_path):
    result, measured = verdict("global_expensive", context(builtin("cornell_box", 32), tmp_path, ("gi",), 64))
    assert result == PREDICTED and measured.value > 1
    # 30 spheres at tessellation 320 (about 3 million triangles) on 12 x 12 pixels against a
    # 4-spp path-traced image of the same size
    heavy = builtin("heavy", 16)
    ctx = context(heavy, tmp_path, ("gi",), 4)
    result, measured = verdict("global_expensive", replace(ctx, chosen=ctx.chosen.replace(tessellation=320)))
    assert result == CONTRARY and measured.value < 1
