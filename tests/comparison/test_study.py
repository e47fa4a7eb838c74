"""The report's [study] table: kept opaque by the scene reader, validated by comparison.study.table."""

from pathlib import Path

import pytest

from comparison.artefact_measures import MEASURES as MEASURE_FUNCTIONS
from comparison.study.table import MEASURES, Study, study_of
from localillum.scene import SceneError
from localillum.scenefile import load_scene, parse_scene

CAMERA = {"origin": [0, 0, 5], "target": [0, 0, 0], "fov": 40}


def _scene(study=None, source="s.toml"):
    raw = {"camera": CAMERA}
    if study is not None:
        raw["study"] = study
    return parse_scene(raw, source=source)


def test_defaults_and_values():
    assert study_of(_scene()) == Study()
    study = study_of(
        _scene(
            {
                "shading": "phong",
                "tessellation": 24,
                "normals": "face",
                "tessellation_levels": [16, 4, 16],
                "error_budget": 0.5,
                "scan_row": 3,
                "measures": ["spot", "highlight"],
            }
        )
    )
    assert study == Study("phong", 24, "face", (4, 16), 0.5, 3, ("spot", "highlight"))


def test_the_renderer_keeps_the_table_unvalidated():
    # A study the report would refuse still loads as a scene (the renderer ignores [study]).
    scene = _scene({"tessellation": 1})
    assert scene.study_table["tessellation"] == 1
    with pytest.raises(SceneError, match="study: expected a table"):
        parse_scene({"camera": CAMERA, "study": 3}, source="s.toml")


@pytest.mark.parametrize(
    ("study", "key", "expected"),
    [
        ({"tessellation": 1}, "study.tessellation", "expected an integer >= 3"),
        ({"shading": "gourand"}, "study.shading", "did you mean 'gouraud'"),
        ({"normals": 3}, "study.normals", "expected a string"),
        ({"tessellation_levels": []}, "study.tessellation_levels", "non-empty list"),
        ({"tessellation_levels": [4, 2]}, "study.tessellation_levels", "3..4096"),
        ({"error_budget": 0}, "study.error_budget", "expected a number > 0"),
        ({"scan_row": -2}, "study.scan_row", "expected an integer >= -1"),
        ({"measures": "spot"}, "study.measures", "list of measure names"),
        ({"measures": ["spot", "mach_band"]}, "study.measures[1]", "did you mean 'mach_bands'"),
        ({"tesselation": 16}, "study.tesselation", "did you mean 'tessellation'"),
        ({"radiosity": "yes"}, "study.radiosity", "expected true or false"),
    ],
)
def test_bad_study_names_file_and_key(study, key, expected):
    with pytest.raises(SceneError) as info:
        study_of(_scene(study, source="scenes/x.toml"))
    assert info.value.source == "scenes/x.toml" and info.value.key == key
    assert str(info.value).startswith(f"scenes/x.toml: {key}: ") and expected in str(info.value)


def test_measure_names_match_the_measure_functions():
    assert set(MEASURES) == set(MEASURE_FUNCTIONS)


def test_built_in_scene_studies_are_valid():

    for path in sorted((Path(__file__).resolve().parents[2] / "scenes").glob("*.toml")):
        study_of(load_scene(path))
