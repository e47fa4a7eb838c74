"""Issue 24, CLI parity: every RenderSettings field has a ``localillum render`` option, generated
from the settings dataclass, that reaches the settings; radiosity and static lighting from the
command line give the API's image bit for bit; the module docstring names every command."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

import localillum_cli.main as cli
from localillum import RenderSettings, load_scene, render
from localillum.imageio import read_exr
from localillum.static_lighting import precompute_static_lighting
from localillum_cli.main import build_parser, main, render_settings

ROOT = Path(__file__).resolve().parents[2]

#: A valid value other than the default for every field (a new field must be added here, with
#: an option that reaches it: the test below fails until then).
CHANGED = {
    "shading": "flat",
    "tessellation": 7,
    "normals": "face",
    "interpolation": "screen",
    "culling": False,
    "local_viewer": False,
    "flat_at": "last",
    "area_light_samples": 3,
    "max_fragments": 4096,
    "threads": 2,
    "aovs": False,
    "samples_per_pixel": 4,
    "shadows": "map",
    "shadow_map_resolution": 256,
    "shadow_bias_constant": 2.5,
    "shadow_bias_slope": 0.5,
    "shadow_pcf": 5,
    "indirect": "lightmap",
    "radiosity_patches": 300,
    "radiosity_max_edge": 0.25,
    "hemicube_resolution": 16,
    "radiosity_solver": "gauss_seidel",
    "radiosity_tolerance": 0.01,
    "radiosity_max_iterations": 50,
    "lightmap_resolution": 4,
    "radiosity_refinement": 0.3,
    "radiosity_emitter_ratio": 0.25,
    "light_constants": False,
    "skip_zero_specular": False,
    "prenormalised_normals": True,
    "one_sided_lighting": True,
    "environment_maps": False,
    "environment_resolution": 32,
}


def _render_parser():
    commands = next(a for a in build_parser()._actions if a.dest == "command")
    return commands.choices["render"]


def test_every_render_setting_has_an_option():
    options = {action.dest: action.option_strings for action in _render_parser()._actions}
    missing = [f.name for f in fields(RenderSettings) if not options.get(f.name)]
    assert missing == [], f"RenderSettings fields without a `localillum render` option: {missing}"
    assert set(CHANGED) == {f.name for f in fields(RenderSettings)}, "add the new field to CHANGED"


def _argv(name: str, value) -> list[str]:
    flag = "--" + name.replace("_", "-")
    if isinstance(value, bool):
        return [flag] if value else ["--no-" + name.replace("_", "-")]
    return [flag, str(value)]


@pytest.mark.parametrize("name", sorted(CHANGED))
def test_each_render_option_reaches_its_setting(name):
    value = CHANGED[name]
    assert value != getattr(RenderSettings(), name)
    args = build_parser().parse_args(["render", "s.toml", "-o", "o.exr", *_argv(name, value)])
    settings = render_settings(args)
    assert getattr(settings, name) == value
    others = {f.name for f in fields(RenderSettings)} - {name}
    assert all(getattr(settings, other) == getattr(RenderSettings(), other) for other in others)


def test_a_refused_value_names_its_option(tmp_path, capsys):
    scene = str(ROOT / "scenes" / "cornell_box.toml")
    assert main(["render", scene, "-o", str(tmp_path / "x.exr"), "--hemicube-resolution", "33"]) == 2
    assert "--hemicube-resolution" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_the_docstring_names_every_command():
    first = (cli.__doc__ or "").splitlines()[0]
    assert all(name in first for name in cli.COMMANDS), first


def _small(scene):
    return scene.with_camera(width=24, height=24)


@pytest.mark.parametrize("mode", ["vertex", "lightmap"])
def test_indirect_from_the_command_line_is_the_api_image_bit_for_bit(tmp_path, mode):
    out = tmp_path / "cornell.exr"
    argv = [
        "render",
        str(ROOT / "scenes" / "cornell_box.toml"),
        "-o",
        str(out),
        "--width",
        "24",
        "--height",
        "24",
        "--indirect",
        mode,
        "--shading",
        "gouraud",
        "--tessellation",
        "4",
        "--radiosity-patches",
        "48",
        "--hemicube-resolution",
        "16",
    ]
    assert main(argv) == 0
    settings = RenderSettings(
        indirect=mode, shading="gouraud", tessellation=4, radiosity_patches=48, hemicube_resolution=16
    )
    expected = render(_small(load_scene(ROOT / "scenes" / "cornell_box.toml")), settings).radiance
    channels, _ = read_exr(out)
    assert channels["RGB"].tobytes() == np.ascontiguousarray(expected).tobytes()
    # And with the solution cached in a folder (the second run reads it).
    cache = tmp_path / "cache"
    for _ in range(2):
        assert main([*argv, "--radiosity-cache", str(cache)]) == 0
        assert read_exr(out)[0]["RGB"].tobytes() == np.ascontiguousarray(expected).tobytes()
    assert len(list((cache / "radiosity").glob("*.npz"))) == 1


def test_static_lighting_from_the_command_line_is_the_api_image_bit_for_bit(tmp_path):
    out = tmp_path / "s.exr"
    scene_path = ROOT / "scenes" / "lambert_sphere.toml"
    argv = ["render", str(scene_path), "-o", str(out), "--width", "24", "--height", "24"]
    assert main([*argv, "--static-lighting", "--tessellation", "12"]) == 0
    scene = _small(load_scene(scene_path))
    settings = RenderSettings(tessellation=12)
    expected = render(scene, settings, static=precompute_static_lighting(scene, settings)).radiance
    assert read_exr(out)[0]["RGB"].tobytes() == np.ascontiguousarray(expected).tobytes()
    assert main([*argv, "--static-lighting", "--indirect", "vertex"]) == 2  # one or the other
