"""The ``localillum render`` command and the EXR it writes (header, layers, preview)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from localillum import load_scene
from localillum.imageio import read_exr
from localillum_cli.main import main

ROOT = Path(__file__).resolve().parents[2]


def test_render_command_writes_exr_with_header_and_preview(tmp_path, capsys):
    out = tmp_path / "out.exr"
    scene_path = ROOT / "scenes" / "lambert_sphere.toml"
    code = main(
        [
            "render",
            str(scene_path),
            "--shading",
            "gouraud",
            "--tessellation",
            "12",
            "--width",
            "40",
            "--height",
            "30",
            "-o",
            str(out),
        ]
    )
    assert code == 0
    assert "40x30" in capsys.readouterr().out
    channels, header = read_exr(out)
    assert channels["RGB"].shape == (30, 40, 3) and channels["RGB"].dtype == np.float32
    assert channels["Z"].shape == (30, 40) and channels["N"].shape == (30, 40, 3)
    assert (
        header["localillum_scene_hash"]
        == load_scene(scene_path).with_camera(width=40, height=30).content_hash()
    )
    assert header["localillum_settings"]["shading"] == "gouraud"
    assert header["localillum_settings"]["tessellation"] == 12
    covered = channels["ID"] > 0
    assert covered.any() and np.all(np.isfinite(channels["Z"][covered]))
    assert np.all(np.isinf(channels["Z"][~covered]))
    assert out.with_suffix(".png").stat().st_size > 100
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.exr", "out.png"]  # no temp files


def test_bad_scene_exits_2_with_the_file_and_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[camera]\norigin = [0, 0, 5]\ntarget = [0, 0, 0]\nfov = 40\nwidht = 3\n")
    result = subprocess.run(
        [sys.executable, "-m", "localillum_cli.main", "render", str(bad), "-o", str(tmp_path / "x.exr")],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert result.returncode == 2
    assert str(bad) in result.stderr and "camera.widht" in result.stderr and "'width'" in result.stderr
    assert not (tmp_path / "x.exr").exists()


def test_render_never_imports_mitsuba(tmp_path):
    code = (
        "import sys, localillum\n"
        "from localillum_cli.main import main\n"
        f"main(['render', {str(ROOT / 'scenes' / 'lambert_sphere.toml')!r}, '--width', '16', "
        f"'--height', '16', '-o', {str(tmp_path / 'o.exr')!r}])\n"
        "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in ('mitsuba', 'drjit', 'reference'))))"
    )
    result = subprocess.run(
        [sys.executable, "-c", "import json\n" + code], capture_output=True, text=True, cwd=ROOT, check=True
    )
    assert json.loads(result.stdout.strip().splitlines()[-1]) == []


def test_render_option_defaults_are_the_render_settings_defaults():
    from dataclasses import fields

    from localillum.settings import RenderSettings
    from localillum_cli.main import build_parser, render_settings

    args = build_parser().parse_args(["render", "s.toml", "-o", "o.exr"])
    settings, defaults = render_settings(args), RenderSettings()
    for f in fields(RenderSettings):
        assert getattr(settings, f.name) == getattr(defaults, f.name), f.name


def test_render_options_reach_the_settings_threads_included():
    from localillum_cli.main import build_parser, render_settings

    args = build_parser().parse_args(
        [
            "render",
            "s.toml",
            "-o",
            "o.exr",
            "--threads",
            "3",
            "--no-culling",
            "--non-local-viewer",
            "--shading",
            "flat",
            "--tessellation",
            "7",
        ]
    )
    settings = render_settings(args)
    assert (settings.threads, settings.culling, settings.local_viewer) == (3, False, False)
    assert (settings.shading, settings.tessellation) == ("flat", 7)


def test_report_size_option_builds_the_config():
    from comparison.study.config import quick_config
    from localillum_cli.main import build_parser, report_config

    config = report_config(build_parser().parse_args(["report", "--quick", "--size", "24"]))
    assert config == quick_config().replace(size=24)
    assert report_config(build_parser().parse_args(["report", "--quick"])).size == quick_config().size


def test_report_size_below_minimum_exits_2(capsys):
    assert main(["report", "--quick", "--size", "3", "--scenes", "lambert_sphere"]) == 2
    assert "size" in capsys.readouterr().err
