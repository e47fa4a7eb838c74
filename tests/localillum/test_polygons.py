"""Inline polygon meshes (issue 13, exact geometry): validation with file and key named, fan
triangulation, exact face normals, the same image as the same mesh from a file, the scene_table
round trip and the Mitsuba translation of the very arrays."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from localillum.database import build_world
from localillum.render import render
from localillum.scene import SceneError
from localillum.scenefile import parse_scene, scene_table
from localillum.settings import RenderSettings

QUAD = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]]


def _scene(shape: dict[str, Any]) -> dict[str, Any]:
    return {
        "camera": {
            "origin": [0.0, 0.0, 4.0],
            "target": [0.0, 0.0, 0.0],
            "fov": 45.0,
            "width": 32,
            "height": 32,
        },
        "materials": {"m": {"k_d": 0.7}},
        "shapes": [dict({"type": "mesh", "material": "m"}, **shape)],
        "lights": [{"type": "point", "intensity": 5.0, "position": [0.5, 0.7, 3.0]}],
    }


def _error(shape: dict[str, Any]) -> str:
    with pytest.raises(SceneError) as info:
        parse_scene(_scene(shape), source="box.toml")
    return str(info.value)


def test_polygons_are_fan_triangulated_with_exact_face_normals() -> None:
    scene = parse_scene(_scene({"vertices": QUAD, "faces": [[0, 1, 2, 3]]}))
    shape = scene.shapes[0]
    np.testing.assert_array_equal(shape.faces, [[0, 1, 2], [0, 2, 3]])
    assert shape.faces.dtype == np.int64 and not shape.faces.flags.writeable
    world = build_world(scene, RenderSettings(normals="analytic"))
    np.testing.assert_array_equal(world.n_world, np.tile([0.0, 0.0, 1.0], (world.n_world.shape[0], 1)))


@pytest.mark.parametrize(
    ("shape", "key", "words"),
    [
        (
            {"vertices": [[0, 0, 0], [1, 0, 0], [1, 1, 0.01], [0, 1, 0]], "faces": [[0, 1, 2, 3]]},
            "shapes[0].faces[0]",
            "non-planar",
        ),
        ({"vertices": QUAD, "faces": [[0, 1, 4]]}, "shapes[0].faces[0]", "out of range"),
        ({"vertices": QUAD, "faces": [[0, 1, 2], [0, 1, 1]]}, "shapes[0].faces[1]", "degenerate"),
        (
            {"vertices": [[0, 0, 0], [1, 0, 0], [2, 0, 0]], "faces": [[0, 1, 2]]},
            "shapes[0].faces[0]",
            "zero area",
        ),
        (
            {"vertices": [[0, 0, 0], [2, 0, 0], [0.5, 0.5, 0], [0, 2, 0]], "faces": [[0, 1, 2, 3]]},
            "shapes[0].faces[0]",
            "non-convex",
        ),
        ({"vertices": QUAD, "faces": [[0, 1]]}, "shapes[0].faces[0]", "at least 3"),
        (
            {"vertices": QUAD, "faces": [[0, 1, 2]], "normals": [[0, 0, 1]]},
            "shapes[0].normals",
            "one normal per vertex",
        ),
        (
            {"vertices": [[0, 0], [1, 0, 0], [1, 1, 0]], "faces": [[0, 1, 2]]},
            "shapes[0].vertices[0]",
            "3 numbers",
        ),
        ({"vertices": QUAD}, "shapes[0].file", "either a 'file' or inline"),
    ],
)
def test_bad_inline_meshes_name_file_key_and_problem(shape: dict[str, Any], key: str, words: str) -> None:
    message = _error(shape)
    assert message.startswith(f"box.toml: {key}: "), message
    assert words in message


def test_the_published_red_wall_as_one_quad_is_refused_as_non_planar() -> None:
    red = [[552.8, 0.0, 0.0], [549.6, 0.0, 559.2], [556.0, 548.8, 559.2], [556.0, 548.8, 0.0]]
    message = _error({"vertices": red, "faces": [[0, 1, 2, 3]]})
    assert "non-planar" in message
    spread = float(re.search(r"vertices are ([0-9.]+) scene units apart", message).group(1))
    assert spread == pytest.approx(1.6, abs=0.01)  # spread across the Newell (mean) plane


def test_inline_mesh_renders_exactly_like_the_same_mesh_from_a_file(tmp_path: Path) -> None:
    vertices = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.2, 1.0, 0.3], [-1.0, 1.0, 0.0]]
    faces = [[0, 1, 2], [0, 2, 3]]
    normals = [[0.0, 0.0, 1.0], [0.1, 0.0, 1.0], [0.0, 0.2, 1.0], [0.0, 0.0, 1.0]]
    obj = tmp_path / "m.obj"
    obj.write_text(
        "".join(f"v {x} {y} {z}\n" for x, y, z in vertices)
        + "".join(f"vn {x} {y} {z}\n" for x, y, z in normals)
        + "f 1//1 2//2 3//3\nf 1//1 3//3 4//4\n"
    )
    inline = parse_scene(_scene({"vertices": vertices, "faces": faces, "normals": normals}))
    from_file = parse_scene(_scene({"file": str(obj)}))
    # Tessellation 4: one cell, the inline polygons are not refined (file meshes never are).
    settings = RenderSettings(shading="phong", threads=1, tessellation=4)
    a, b = render(inline, settings), render(from_file, settings)
    assert np.any(a.radiance > 0)
    np.testing.assert_array_equal(a.radiance, b.radiance)


def test_scene_table_round_trip_keeps_inline_meshes() -> None:
    scene = parse_scene(_scene({"vertices": QUAD, "faces": [[0, 1, 2, 3]], "normals": [[0, 0, 1]] * 4}))
    again = parse_scene(scene_table(scene))
    assert again == scene and again.content_hash() == scene.content_hash()
    moved = parse_scene(_scene({"vertices": QUAD[::-1], "faces": [[3, 2, 1, 0]]}))
    assert moved.content_hash() != scene.content_hash()


def test_mitsuba_gets_the_inline_arrays_exactly() -> None:
    pytest.importorskip("mitsuba")
    from reference.translate import mitsuba_scene

    scene = parse_scene(
        _scene({"vertices": QUAD, "faces": [[0, 1, 2, 3]], "transform": [{"translate": [0.0, 0.0, -0.5]}]})
    )
    loaded, mapping = mitsuba_scene(scene, integrator="direct", variant=None)
    (mesh,) = loaded.shapes()
    positions = np.asarray(mesh.vertex_positions_buffer()).reshape(-1, 3)
    world = build_world(scene, RenderSettings())
    np.testing.assert_array_equal(positions, world.p_world.astype(np.float32))
    assert mapping["shapes[0]"].status == "exact"


def test_subdivision_refines_on_the_plane_and_keeps_the_corners() -> None:
    from localillum.meshio import TriangleMesh
    from localillum.polygons import subdivide

    corners = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 1.0], [0.0, 2.0, 1.0]])
    mesh = subdivide(TriangleMesh(corners, np.array([[0, 1, 2]])), 4)
    assert mesh.faces.shape == (16, 3)
    normal = np.cross(corners[1] - corners[0], corners[2] - corners[0])
    np.testing.assert_allclose((mesh.positions - corners[0]) @ normal, 0.0, atol=1e-12)
    for corner in corners:
        assert np.any(np.all(mesh.positions == corner, axis=1))
    p = mesh.positions
    areas = 0.5 * np.linalg.norm(
        np.cross(p[mesh.faces[:, 1]] - p[mesh.faces[:, 0]], p[mesh.faces[:, 2]] - p[mesh.faces[:, 0]]), axis=1
    )
    np.testing.assert_allclose(areas, 0.5 * np.linalg.norm(normal) / 16, rtol=1e-12)
    # Same winding as the input triangle everywhere.
    sub_normals = np.cross(
        p[mesh.faces[:, 1]] - p[mesh.faces[:, 0]], p[mesh.faces[:, 2]] - p[mesh.faces[:, 0]]
    )
    assert np.all(sub_normals @ normal > 0)


def test_translated_meshes_hold_only_their_own_triangles_beside_an_area_light() -> None:
    """Defect found with the exact Cornell box: ``reference.translate`` built each mesh from
    ``build_world`` of a scene keeping the lights, so every Mitsuba mesh also held the area
    light's rectangle (a black occluder on top of the emitter: the directly seen luminaire of
    the Cornell box came out at about 1/5 of L_e)."""
    pytest.importorskip("mitsuba")
    from reference.translate import mitsuba_scene

    raw = _scene({"vertices": QUAD, "faces": [[0, 1, 2, 3]]})
    raw["lights"].append(
        {"type": "area", "radiance": 2.0, "transform": [{"scale": 0.2}, {"translate": [0.0, 0.0, 1.0]}]}
    )
    scene = parse_scene(raw)
    loaded, _ = mitsuba_scene(scene, integrator="direct", variant=None)
    mesh = next(shape for shape in loaded.shapes() if shape.id() == "shape_0000")
    positions = np.asarray(mesh.vertex_positions_buffer()).reshape(-1, 3)
    world = build_world(dataclasses.replace(scene, lights=()), RenderSettings())
    assert positions.shape == world.p_world.shape
    np.testing.assert_array_equal(positions, world.p_world.astype(np.float32))
