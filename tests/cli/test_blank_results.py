"""Issue 16, problem 6: a blank or black result is said so (one warning line), and pixels beyond
float32 are a clear error instead of black pixels with NumPy warnings."""

from __future__ import annotations

from pathlib import Path

from localillum_cli.main import main

CAMERA = "[camera]\norigin = [0, 0, 4]\ntarget = [0, 0, 0]\nfov = 40\nwidth = 12\nheight = 10\n"
BODY = '[materials.m]\nk_d = 0.7\n[[shapes]]\ntype = "sphere"\nmaterial = "m"\n'
LIGHT = '[[lights]]\ntype = "point"\nposition = [1, 2, 4]\nintensity = 10\n'


def _run(tmp_path: Path, text: str, capsys) -> tuple[int, str]:
    scene = tmp_path / "s.toml"
    scene.write_text(text)
    code = main(["render", str(scene), "-o", str(tmp_path / "o.exr"), "--tessellation", "6"])
    return code, capsys.readouterr().err


def test_problem6_nothing_visible_is_reported(tmp_path: Path, capsys) -> None:
    code, err = _run(
        tmp_path, CAMERA.replace("target = [0, 0, 0]", "target = [0, 0, 8]") + BODY + LIGHT, capsys
    )
    assert code == 0 and (tmp_path / "o.exr").is_file()
    assert err.count("\n") == 1 and "warning" in err and "nothing is visible" in err


def test_problem6_black_image_is_reported(tmp_path: Path, capsys) -> None:
    code, err = _run(tmp_path, CAMERA + BODY, capsys)  # no light, black background
    assert code == 0
    assert err.count("\n") == 1 and "black" in err


def test_problem6_lit_image_has_no_warning(tmp_path: Path, capsys) -> None:
    code, err = _run(tmp_path, CAMERA + BODY + LIGHT, capsys)
    assert code == 0 and err == ""


def test_problem6_radiance_beyond_float32_is_a_clear_error(tmp_path: Path, capsys) -> None:
    # The largest allowed intensity with a tiny constant attenuation: radiance ~1e47, beyond
    # float32. Before: black pixels and NumPy RuntimeWarnings, exit 0.
    light = LIGHT.replace("intensity = 10", "intensity = 1e18\nattenuation = [1e-30, 0, 0]")
    code, err = _run(tmp_path, CAMERA + BODY + light, capsys)
    assert code == 2, err
    assert err.count("\n") == 1 and "float32" in err and "Warning" not in err
    assert not (tmp_path / "o.exr").exists()
