"""Scene loader: every kind of bad input is reported with file, key path and what was expected."""

import textwrap

import numpy as np
import pytest

from localillum.scene import SceneError
from localillum.scenefile import load_scene, parse_scene

BASE = """
[camera]
origin = [0, 0, 5]
target = [0, 0, 0]
fov = 40

[materials.white]
k_d = 0.5

[[shapes]]
type = "sphere"
material = "white"

[[lights]]
type = "point"
position = [1, 1, 1]
intensity = 2.0
"""


def write(tmp_path, text, name="scene.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def error_of(tmp_path, text):
    path = write(tmp_path, text)
    with pytest.raises(SceneError) as info:
        load_scene(path)
    message = str(info.value)
    assert str(path) in message, message
    return message


def test_valid_scene_loads_with_units_and_defaults(tmp_path):
    scene = load_scene(write(tmp_path, BASE))
    assert scene.name == "scene"
    np.testing.assert_array_equal(scene.lights[0].intensity, [2.0, 2.0, 2.0])
    assert scene.lights[0].attenuation == (0.0, 0.0, 1.0) and not scene.lights[0].clamp
    np.testing.assert_array_equal(scene.materials["white"].k_a, [0.5] * 3)  # k_a defaults to k_d
    assert scene.camera.fov_axis == "x"


def test_unknown_key_suggests_the_closest(tmp_path):
    message = error_of(tmp_path, BASE.replace("k_d = 0.5", "k_d = 0.5\nshinines = 3"))
    assert "materials.white.shinines" in message and "did you mean 'shininess'" in message


def test_wrong_type_names_key_and_expectation(tmp_path):
    message = error_of(tmp_path, BASE.replace("fov = 40", 'fov = "wide"'))
    assert "camera.fov" in message and "expected a number" in message


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("k_d = 0.5", "k_d = 1.5", "materials.white.k_d[0]"),
        ("fov = 40", "fov = 180", "camera.fov"),
        ("intensity = 2.0", "intensity = -1.0", "lights[0].intensity[0]"),
        ("intensity = 2.0", "intensity = [1, 2]", "lights[0].intensity"),
        ('type = "point"', 'type = "spott"', "lights[0].type"),
    ],
)
def test_out_of_range_and_bad_values(tmp_path, old, new, key):
    assert key in error_of(tmp_path, BASE.replace(old, new))


def test_unknown_material_and_choice_suggestion(tmp_path):
    message = error_of(tmp_path, BASE.replace('material = "white"', 'material = "whit"'))
    assert "shapes[0].material" in message and "did you mean 'white'" in message
    message = error_of(tmp_path, BASE.replace('type = "sphere"', 'type = "sphear"'))
    assert "shapes[0].type" in message and "'sphere'" in message


def test_missing_mesh_file(tmp_path):
    text = BASE.replace('type = "sphere"', 'type = "mesh"\nfile = "nowhere.obj"')
    message = error_of(tmp_path, text)
    assert "shapes[0].file" in message and "not found" in message


def test_empty_and_non_manifold_meshes(tmp_path):
    (tmp_path / "empty.obj").write_text("# nothing\nv 0 0 0\n")
    message = error_of(tmp_path, BASE.replace('type = "sphere"', 'type = "mesh"\nfile = "empty.obj"'))
    assert "empty mesh" in message and "shapes[0].file" in message
    # Three triangles sharing the edge (0, 1): not a manifold.
    (tmp_path / "fin.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n"
    )
    message = error_of(tmp_path, BASE.replace('type = "sphere"', 'type = "mesh"\nfile = "fin.obj"'))
    assert "non-manifold" in message


def test_nan_in_mesh_is_an_error(tmp_path):
    (tmp_path / "nan.obj").write_text("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n")
    message = error_of(tmp_path, BASE.replace('type = "sphere"', 'type = "mesh"\nfile = "nan.obj"'))
    assert "non-finite" in message


def test_bad_toml_and_missing_camera(tmp_path):
    assert "not valid TOML" in error_of(tmp_path, "[camera\n")
    assert "camera" in error_of(tmp_path, "[materials.a]\nk_d = 0.5\n")


def test_camera_consistency(tmp_path):
    assert "camera.far" in error_of(tmp_path, BASE.replace("fov = 40", "fov = 40\nnear = 2\nfar = 1"))
    assert "camera.up" in error_of(tmp_path, BASE.replace("fov = 40", "fov = 40\nup = [0, 0, 1]"))


def test_spot_needs_direction_or_target_and_beam_inside_cutoff():
    base = {"camera": {"origin": [0, 0, 5], "target": [0, 0, 0], "fov": 40}}
    with pytest.raises(SceneError, match=r"lights\[0\]\.direction"):
        parse_scene({**base, "lights": [{"type": "spot", "position": [0, 0, 1], "intensity": 1}]})
    with pytest.raises(SceneError, match="beam_width"):
        parse_scene(
            {
                **base,
                "lights": [
                    {
                        "type": "spot",
                        "position": [0, 0, 1],
                        "intensity": 1,
                        "target": [0, 0, 0],
                        "cutoff": 10,
                        "beam_width": 20,
                    }
                ],
            }
        )


def test_physical_material_must_conserve_energy():
    with pytest.raises(SceneError, match="k_d \\+ k_s <= 1"):
        parse_scene(
            {
                "camera": {"origin": [0, 0, 5], "target": [0, 0, 0], "fov": 40},
                "materials": {"m": {"k_d": 0.7, "k_s": 0.5, "normalization": "physical"}},
            }
        )


def test_transform_operations_compose_in_order():
    scene = parse_scene(
        {
            "camera": {"origin": [0, 0, 5], "target": [0, 0, 0], "fov": 40},
            "materials": {"m": {}},
            "shapes": [
                {
                    "type": "rectangle",
                    "material": "m",
                    "transform": [
                        {"scale": 2},
                        {"rotate": {"axis": [0, 0, 1], "angle": 90}},
                        {"translate": [1, 0, 0]},
                    ],
                }
            ],
        }
    )
    m = scene.shapes[0].world_from_object
    np.testing.assert_allclose(m @ [1, 0, 0, 1], [1, 2, 0, 1], atol=1e-12)
    with pytest.raises(SceneError, match=r"transform\[0\]"):
        parse_scene(
            {
                "camera": {"origin": [0, 0, 5], "target": [0, 0, 0], "fov": 40},
                "materials": {"m": {}},
                "shapes": [{"type": "sphere", "material": "m", "transform": [{"scael": 2}]}],
            }
        )


def test_content_hash_depends_on_mesh_bytes(tmp_path):
    (tmp_path / "t.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    path = write(tmp_path, BASE.replace('type = "sphere"', 'type = "mesh"\nfile = "t.obj"'))
    first = load_scene(path).content_hash()
    assert load_scene(path).content_hash() == first
    (tmp_path / "t.obj").write_text("v 0 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\n")
    assert load_scene(path).content_hash() != first
