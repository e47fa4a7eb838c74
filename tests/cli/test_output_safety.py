"""Issue 16, problem 1: nothing a user types as ``-o`` destroys a file.

Each test is one careless use that main exited 0 on while destroying or mislabelling a file.
Symlinks are written *through* (the link is kept, its target replaced); special files refused.
"""

from __future__ import annotations

import os
import shutil
import stat
from pathlib import Path

import pytest

from localillum.imageio import read_exr
from localillum_cli.main import main

ROOT = Path(__file__).resolve().parents[2]
SMALL = ["--width", "16", "--height", "12", "--tessellation", "6"]


@pytest.fixture
def scene(tmp_path: Path) -> Path:
    path = tmp_path / "s.toml"
    shutil.copy(ROOT / "scenes" / "lambert_sphere.toml", path)
    return path


def _render(scene: Path, output: str, *extra: str) -> int:
    return main(["render", str(scene), "-o", output, *SMALL, *extra])


def test_problem1_png_output_is_refused_and_no_file_written(scene: Path, tmp_path: Path, capsys) -> None:
    # Before: the EXR went to picture.png and the 8-bit preview then overwrote it (exit 0).
    assert _render(scene, str(tmp_path / "picture.png")) == 2
    assert ".exr" in capsys.readouterr().err
    assert not (tmp_path / "picture.png").exists()


@pytest.mark.parametrize("name", ["x.jpg", "plain"])
def test_problem1_non_exr_extension_is_refused(scene: Path, tmp_path: Path, name: str, capsys) -> None:
    assert _render(scene, str(tmp_path / name)) == 2
    assert name in capsys.readouterr().err
    assert not (tmp_path / name).exists()


def test_problem1_output_onto_the_scene_file_is_refused(scene: Path, capsys) -> None:
    before = scene.read_bytes()
    assert _render(scene, str(scene)) == 2  # before: the scene file was replaced by an EXR
    assert scene.read_bytes() == before
    # Any .exr path resolving to the scene is refused as well.
    link = scene.parent / "scene_link.exr"
    link.symlink_to(scene)
    assert _render(scene, str(link)) == 2
    assert "input of this run" in capsys.readouterr().err
    assert scene.read_bytes() == before and link.is_symlink()


def test_problem1_output_onto_the_mesh_is_refused(tmp_path: Path, capsys) -> None:
    mesh = tmp_path / "tri.exr.obj"
    mesh.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    mesh_as_exr = tmp_path / "tri.exr"
    mesh_as_exr.symlink_to(mesh)
    scene = tmp_path / "m.toml"
    scene.write_text(
        "[camera]\norigin = [0, 0, 3]\ntarget = [0, 0, 0]\nfov = 40\nwidth = 8\nheight = 8\n"
        '[materials.m]\n[[shapes]]\ntype = "mesh"\nfile = "tri.exr.obj"\nmaterial = "m"\n'
        '[[lights]]\ntype = "point"\nposition = [0, 0, 3]\nintensity = 1\n'
    )
    before = mesh.read_bytes()
    assert main(["render", str(scene), "-o", str(mesh_as_exr)]) == 2
    assert "input of this run" in capsys.readouterr().err
    assert mesh.read_bytes() == before


def test_problem1_symlink_is_written_through(scene: Path, tmp_path: Path) -> None:
    real = tmp_path / "real" / "target.exr"
    real.parent.mkdir()
    real.write_bytes(b"old")
    link = tmp_path / "link.exr"
    link.symlink_to(real)
    assert _render(scene, str(link)) == 0
    assert link.is_symlink() and os.readlink(link) == str(real)
    channels, _ = read_exr(real)
    assert channels["RGB"].shape == (12, 16, 3)
    assert sorted(p.name for p in real.parent.iterdir()) == ["target.exr"]  # no temporary left


def test_problem1_special_file_is_refused(scene: Path, tmp_path: Path, capsys) -> None:
    fifo = tmp_path / "pipe.exr"
    os.mkfifo(fifo)
    assert _render(scene, str(fifo)) == 2
    assert "special file" in capsys.readouterr().err
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pipe.exr", "s.toml"]


def test_problem1_special_file_through_a_symlink_is_refused(scene: Path, tmp_path: Path) -> None:
    # (A FIFO of our own stands for /dev/null: a test must never risk replacing the real device.)
    fifo = tmp_path / "device"
    os.mkfifo(fifo)
    link = tmp_path / "null.exr"
    link.symlink_to(fifo)
    assert _render(scene, str(link)) == 2
    assert stat.S_ISFIFO(os.stat(fifo).st_mode) and link.is_symlink()


def test_problem1_width_override_keeps_the_16384_limit(scene: Path, tmp_path: Path, capsys) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["render", str(scene), "-o", str(tmp_path / "a.exr"), "--width", "20000"])
    assert exit_info.value.code == 2
    assert "--width" in capsys.readouterr().err
    assert not (tmp_path / "a.exr").exists()


def test_problem1_render_and_reference_create_a_missing_output_directory(scene: Path, tmp_path: Path) -> None:
    # One behaviour for every command: a missing output directory is created (render did this,
    # reference refused). The reference side is checked without Mitsuba through output_paths,
    # the function both commands call before writing.
    from localillum.output import output_paths

    assert _render(scene, str(tmp_path / "new" / "deeper" / "a.exr")) == 0
    assert (tmp_path / "new" / "deeper" / "a.png").is_file()
    exr, png = output_paths(tmp_path / "other" / "b.exr")
    assert exr.parent.is_dir() and png == tmp_path / "other" / "b.png"


def test_problem1_output_inside_the_reference_cache_is_refused(tmp_path: Path) -> None:
    from localillum.errors import OutputError
    from localillum.output import output_paths

    with pytest.raises(OutputError, match="cache"):
        output_paths(tmp_path / "cache" / "ref.exr", protected=[tmp_path / "cache"])
