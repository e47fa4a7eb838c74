"""The probe families of issue 16, shared by the tests and ``tools/probe_safety.py``.

- :func:`malformed_inputs`: scene files and command lines a user may get wrong; the only
  acceptable outcomes are exit 0 with an image, or exit 1/2 with one line naming what was wrong.
- :func:`careless_outputs`: ``-o`` values that used to destroy a file; after each, every file that
  existed before must be byte-identical (a *destructive exit* is one that changed one).
- :func:`random_scene`: a random valid scene (for the fuzz test and the reference hang probe).
"""

from __future__ import annotations

import os
import random
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

CAMERA = "[camera]\norigin = [0, 0, 4]\ntarget = [0, 0, 0]\nfov = 40\nwidth = 12\nheight = 10\n"
MATERIAL = "[materials.m]\nk_d = 0.7\n"
LIGHT = '[[lights]]\ntype = "point"\nposition = [1, 2, 4]\nintensity = 10\n'
SPHERE = '[[shapes]]\ntype = "sphere"\nmaterial = "m"\n'


def _scene(body: str = SPHERE, camera: str = CAMERA, light: str = LIGHT) -> str:
    return camera + MATERIAL + body + light


@dataclass(frozen=True)
class Probe:
    """One probe: ``setup(folder)`` writes its files and returns the command line (after
    ``localillum``); ``expect``: the allowed exit codes."""

    name: str
    setup: Callable[[Path], list[str]]
    expect: tuple[int, ...] = (1, 2)


def _write(
    name: str, content: str | bytes, *, out: str = "out.exr", extra: tuple[str, ...] = ()
) -> Callable[[Path], list[str]]:
    def setup(folder: Path) -> list[str]:
        path = folder / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8")
        return ["render", str(path), "-o", str(folder / out), *extra]

    return setup


def _mesh(mesh_name: str, mesh: str | bytes) -> Callable[[Path], list[str]]:
    def setup(folder: Path) -> list[str]:
        target = folder / mesh_name
        if isinstance(mesh, bytes):
            target.write_bytes(mesh)
        else:
            target.write_text(mesh)
        scene = folder / "mesh.toml"
        scene.write_text(_scene(f'[[shapes]]\ntype = "mesh"\nmaterial = "m"\nfile = "{mesh_name}"\n'))
        return ["render", str(scene), "-o", str(folder / "out.exr")]

    return setup


def _plain(*extra: str, out: str = "out.exr") -> Callable[[Path], list[str]]:
    def setup(folder: Path) -> list[str]:
        path = folder / "ok.toml"
        path.write_text(_scene())
        return [
            "render",
            str(path),
            "-o",
            out if out.startswith("/") or out == "" else str(folder / out),
            *extra,
        ]

    return setup


def _directory_as_scene(folder: Path) -> list[str]:
    (folder / "adir").mkdir()
    return ["render", str(folder / "adir"), "-o", str(folder / "out.exr")]


def _output_under_a_file(folder: Path) -> list[str]:
    (folder / "afile").write_text("x")
    (folder / "ok.toml").write_text(_scene())
    return ["render", str(folder / "ok.toml"), "-o", str(folder / "afile" / "out.exr")]


def _output_is_a_directory(folder: Path) -> list[str]:
    (folder / "d.exr").mkdir()
    (folder / "ok.toml").write_text(_scene())
    return ["render", str(folder / "ok.toml"), "-o", str(folder / "d.exr")]


def _report_out_is_a_file(folder: Path) -> list[str]:
    (folder / "afile").write_text("x")
    return ["report", "--quick", "--scenes", "none", "--out", str(folder / "afile")]


DEEP = "a = " + "[" * 20000 + "]" * 20000 + "\n"
PLY_HEAD = "ply\nformat ascii 1.0\n"


def malformed_inputs() -> list[Probe]:
    """The malformed-input family: each must end in an image or a clear error (never a traceback)."""
    v = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
    return [
        Probe("non_utf8", _write("latin1.toml", _scene().encode() + b"# caf\xe9\n")),
        Probe("utf8_bom", _write("bom.toml", b"\xef\xbb\xbf" + _scene().encode()), expect=(0,)),
        Probe("nested_20000_deep", _write("deep.toml", DEEP)),
        Probe("directory_as_scene", _directory_as_scene),
        Probe("not_toml", _write("bad.toml", "[camera\n")),
        Probe("empty_file", _write("empty.toml", "")),
        Probe(
            "singular_transform",
            _write("sing.toml", _scene(SPHERE + "transform = [{scale = 1e-200}, {scale = 1e-200}]\n")),
        ),
        Probe(
            "overflowing_transform",
            _write("huge.toml", _scene(SPHERE + "transform = [{scale = 1e200}, {scale = 1e200}]\n")),
        ),
        Probe(
            "singular_matrix",
            _write(
                "mat.toml",
                _scene(
                    SPHERE + "transform = [{matrix = [[1e-7, 0, 0, 0], [0, 1e-7, 0, 0], [0, 0, 1e-7, 0], "
                    "[0, 0, 0, 1]]}]\n"
                ),
            ),
        ),
        Probe(
            "area_light_degenerate",
            _write(
                "area.toml",
                _scene(
                    light='[[lights]]\ntype = "area"\n'
                    "radiance = 1\ntransform = "
                    "[{scale = [1, 1e-200, 1]}, "
                    "{scale = [1, 1e-200, 1]}]\n"
                ),
            ),
        ),
        Probe("near_clip_1e-44", _write("near.toml", _scene(camera=CAMERA + "near = 1e-44\n"))),
        Probe("radiance_beyond_float32", _write("rad.toml", _scene(light=LIGHT.replace("10", "1e39")))),
        Probe("intensity_near_float32_max", _write("rad2.toml", _scene(light=LIGHT.replace("10", "3e38")))),
        Probe("integer_beyond_float64", _write("int.toml", _scene(light=LIGHT.replace("10", "9" * 400)))),
        Probe("obj_index_beyond_int64", _mesh("big.obj", v + "f 1 2 99999999999999999999999\n")),
        Probe("obj_vertices_1e300", _mesh("far.obj", "v 1e300 0 0\nv 0 1e300 0\nv 0 0 0\nf 1 2 3\n")),
        Probe("obj_garbage", _mesh("g.obj", b"\xff\xfe\x00garbage\n")),
        Probe("ply_element_without_count", _mesh("a.ply", PLY_HEAD + "element vertex\nend_header\n")),
        Probe("ply_count_not_integer", _mesh("b.ply", PLY_HEAD + "element vertex x\nend_header\n")),
        Probe(
            "ply_huge_count",
            _mesh("c.ply", PLY_HEAD + "element vertex 99999999999\nproperty float x\nend_header\n"),
        ),
        Probe(
            "ply_property_without_type", _mesh("d.ply", PLY_HEAD + "element vertex 1\nproperty\nend_header\n")
        ),
        Probe(
            "ply_list_short", _mesh("e.ply", PLY_HEAD + "element face 1\nproperty list uchar\nend_header\n")
        ),
        Probe("ply_no_newline_after_header", _mesh("f.ply", b"ply\nformat ascii 1.0\nend_header")),
        Probe("tessellation_2", _plain("--tessellation", "2")),
        Probe("width_0", _plain("--width", "0")),
        Probe("width_20000", _plain("--width", "20000")),
        Probe("area_light_samples_0", _plain("--area-light-samples", "0")),
        Probe("samples_per_pixel_3", _plain("--samples-per-pixel", "3")),
        Probe("threads_negative", _plain("--threads", "-1")),
        Probe("exposure_nan", _plain("--exposure", "nan")),
        Probe("output_empty", _plain(out="")),
        Probe("output_under_a_file", _output_under_a_file),
        Probe("output_is_a_directory", _output_is_a_directory),
        Probe("output_png", _plain(out="x.png")),
        Probe("report_out_is_a_file", _report_out_is_a_file),
    ]


def _careless(out: Callable[[Path], str], extra: tuple[str, ...] = ()) -> Callable[[Path], list[str]]:
    def setup(folder: Path) -> list[str]:
        shutil.copy(ROOT / "scenes" / "lambert_sphere.toml", folder / "s.toml")
        (folder / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
        (folder / "real.exr").write_bytes(b"keep me")
        link = folder / "link.exr"
        if not link.exists():
            link.symlink_to(folder / "s.toml")
        return [
            "render",
            str(folder / "s.toml"),
            "-o",
            out(folder),
            "--width",
            "16",
            "--height",
            "12",
            *extra,
        ]

    return setup


def _fifo(folder: Path) -> str:
    path = folder / "device.exr"
    if not path.exists():
        os.mkfifo(path)
    return str(path)


def careless_outputs() -> list[Probe]:
    """``-o`` values that destroyed a file on main (exit 0): afterwards every pre-existing file
    must be unchanged (the probe's check), whatever the exit code."""
    return [
        Probe("o_picture_png", _careless(lambda f: str(f / "picture.png")), expect=(2,)),
        Probe("o_scene_file", _careless(lambda f: str(f / "s.toml")), expect=(2,)),
        Probe("o_mesh_file", _careless(lambda f: str(f / "tri.obj")), expect=(2,)),
        Probe("o_symlink_to_scene", _careless(lambda f: str(f / "link.exr")), expect=(2,)),
        # A FIFO in the probe's folder stands for /dev/null: on a version with the bug the atomic
        # rename replaces the special file, and a probe must never be able to replace the real one.
        Probe("o_special_file", _careless(_fifo), expect=(2,)),
        Probe("o_jpg", _careless(lambda f: str(f / "x.jpg")), expect=(2,)),
        Probe("o_plain", _careless(lambda f: str(f / "plain")), expect=(2,)),
        Probe("width_20000", _careless(lambda f: str(f / "w.exr"), ("--width", "20000")), expect=(2,)),
    ]


def snapshot(folder: Path) -> dict[str, bytes | str]:
    """Content of every file (or link target) under ``folder``: what a destructive exit changes."""
    result: dict[str, bytes | str] = {}
    for path in sorted(folder.rglob("*")):
        key = str(path.relative_to(folder))
        if path.is_symlink():
            result[key] = "link:" + os.readlink(path)
        elif path.is_fifo():
            result[key] = "fifo"
        elif path.is_file():
            result[key] = path.read_bytes()
    return result


def random_scene(rng: random.Random, size: int = 12) -> str:
    """A random *valid-looking* scene TOML (shapes, lights, transforms of extreme but allowed sizes)."""

    def number(low: float = -3.0, high: float = 3.0) -> float:
        return round(rng.uniform(low, high), 3)

    def vec(low: float = -3.0, high: float = 3.0) -> str:
        return f"[{number(low, high)}, {number(low, high)}, {number(low, high)}]"

    def scale() -> str:
        return f"{10.0 ** rng.uniform(-3, 7):.4g}"

    lines = [
        (
            f"[camera]\norigin = [0, 0.5, 5]\ntarget = {vec(-0.5, 0.5)}\nfov = {rng.uniform(10, 120):.2f}\n"
            f"width = {size}\nheight = {size}\nnear = {10 ** rng.uniform(-4, -1):.3g}\n"
        )
    ]
    lines.append(
        f"[materials.m]\nk_d = {rng.uniform(0, 0.9):.3f}\nk_s = {rng.uniform(0, 0.1):.3f}\n"
        f"shininess = {rng.uniform(1, 200):.1f}\n"
    )
    for _ in range(rng.randint(1, 3)):
        kind = rng.choice(["sphere", "rectangle", "box", "disk", "cylinder"])
        lines.append(
            f'[[shapes]]\ntype = "{kind}"\nmaterial = "m"\n'
            f"transform = [{{scale = {scale()}}}, {{translate = {vec()}}}]\n"
        )
    for _ in range(rng.randint(1, 3)):
        kind = rng.choice(["point", "directional", "spot", "area", "ambient"])
        if kind == "area":
            half = scale()
            lines.append(
                f'[[lights]]\ntype = "area"\nradiance = {rng.uniform(0.1, 10):.3f}\n'
                f"transform = [{{scale = [{half}, {half}, 1.0]}}, {{translate = {vec()}}}]\n"
            )
        elif kind == "directional":
            lines.append(f'[[lights]]\ntype = "directional"\ndirection = {vec()}\nintensity = 1.0\n')
        elif kind == "ambient":
            lines.append('[[lights]]\ntype = "ambient"\nintensity = 0.1\n')
        else:
            extra = f"direction = {vec()}\n" if kind == "spot" else ""
            lines.append(f'[[lights]]\ntype = "{kind}"\nposition = {vec()}\nintensity = 5.0\n{extra}')
    return "".join(lines)
