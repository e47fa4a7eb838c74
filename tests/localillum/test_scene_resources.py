"""``localillum.scenes``: the built-in scenes as a package resource, found by name from any directory."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from comparison.report.run import resolve_scenes
from localillum import scenes
from localillum.imageio import read_exr
from localillum_cli.main import main

ROOT = Path(__file__).resolve().parents[2]


def test_names_are_the_scene_files_of_the_repository() -> None:
    assert scenes.names() == sorted(p.stem for p in (ROOT / "scenes").glob("*.toml"))
    assert "lambert_sphere" in scenes.names()
    for name in scenes.names():
        assert scenes.path(name).resolve() == (ROOT / "scenes" / f"{name}.toml").resolve()


def test_unknown_name_is_refused_naming_it_and_the_known_ones() -> None:
    with pytest.raises(FileNotFoundError, match=r"'no_such_scene'.*lambert_sphere"):
        scenes.path("no_such_scene")


def test_render_command_takes_a_builtin_scene_by_name_outside_the_checkout(
    tmp_path, monkeypatch, capsys
) -> None:
    monkeypatch.chdir(tmp_path)
    assert (
        main(
            [
                "render",
                "lambert_sphere",
                "--tessellation",
                "8",
                "--width",
                "24",
                "--height",
                "16",
                "-o",
                "x.exr",
            ]
        )
        == 0
    )
    channels, _ = read_exr(tmp_path / "x.exr")
    assert channels["RGB"].shape == (16, 24, 3)
    assert np.isfinite(channels["RGB"]).all() and channels["RGB"].max() > 0
    # An unknown name is a bad input (exit 2, localillum.errors) naming it, not a SystemExit.
    assert main(["render", "no_such_scene", "-o", "y.exr"]) == 2
    assert "no_such_scene" in capsys.readouterr().err
    assert not (tmp_path / "y.exr").exists()


def test_report_resolves_builtin_names_outside_the_checkout(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    (job,) = resolve_scenes(["lambert_sphere"])
    assert job.problem is None and job.path == (ROOT / "scenes" / "lambert_sphere.toml").resolve()
    assert [j.name for j in resolve_scenes(None)] == scenes.names()
