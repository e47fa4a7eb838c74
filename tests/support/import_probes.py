"""The probe families of issue 23 (users' scenes), shared by the tests and ``tools/probe_safety.py``.

Each :class:`Case` writes its files into an empty folder and returns a command line (after
``localillum``), with the exit code it must end in, a fragment of the one line it must print on
stderr (exit 2) or of what it must print on stdout (exit 0: e.g. that something was dropped or
approximated, so that a pass is never silent), and optionally a check of the files it leaves.
:func:`judge` turns what a run did into the verdicts counted per family:

- *destructive*: a file that existed before the run changed or vanished;
- *internal error*: a traceback or "internal error" on stderr, or an exit code outside 0/1/2/130;
- *silent pass*: exit 0 where the case expects a refusal, or a statement missing from stdout;
- *unclear*: the expected exit but not one stderr line with the fragment (or files left wrong).

Families here: :func:`import_inputs`, :func:`import_outputs`; in ``tests/support/input_probes``:
``compare_inputs``, ``report_options``, ``baseline_inputs`` (those take a finished report to tamper
with).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from tests.support.probes import snapshot

ROOT = Path(__file__).resolve().parents[2]

SENSOR = (
    '<sensor type="perspective"><float name="fov" value="40"/><transform name="to_world">'
    '<lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform><film type="hdrfilm">'
    '<integer name="width" value="8"/><integer name="height" value="8"/><rfilter type="box"/></film>'
    "</sensor>"
)
LIGHT = '<emitter type="point"><point name="position" x="1" y="2" z="3"/><rgb name="intensity" value="10"/></emitter>'
SPHERE = '<shape type="sphere"/>'


def scene_xml(body: str = SPHERE + LIGHT, sensor: str = SENSOR) -> str:
    return f'<scene version="3.0.0">{sensor}{body}</scene>'


@dataclass(frozen=True)
class Case:
    """One probe (module docstring). ``setup(folder)`` writes files, returns the command line;
    ``left(folder)`` returns what is wrong with the files afterwards ("" when nothing)."""

    family: str
    name: str
    setup: Callable[[Path], list[str]]
    expect: int
    fragment: str = ""
    left: Callable[[Path], str] | None = None


@dataclass(frozen=True)
class Verdict:
    destructive: bool
    internal: bool
    silent: bool
    unclear: str  # "" when the case behaved as expected

    @property
    def ok(self) -> bool:
        return not (self.destructive or self.internal or self.silent or self.unclear)


def judge(case: Case, folder: Path, before: dict, code: int, out: str, err: str) -> Verdict:
    """The verdicts of one run of ``case`` in ``folder`` (``before``: its snapshot)."""
    after = snapshot(folder)
    destructive = any(after.get(key) != value for key, value in before.items())
    internal = "Traceback" in err or "internal error" in err or code not in (0, 1, 2, 130)
    lines = [line for line in err.strip().splitlines() if line.strip()]
    silent = code == 0 and case.expect != 0
    unclear = ""
    if code != case.expect:
        unclear = f"exit {code}, expected {case.expect}"
    elif code == 0 and case.fragment and case.fragment not in out:
        silent = True
        unclear = f"stdout lacks {case.fragment!r}"
    elif code != 0 and (len(lines) != 1 or case.fragment not in lines[0]):
        unclear = f"stderr is not one line with {case.fragment!r}: {err.strip()[-400:]!r}"
    if not unclear and case.left is not None:
        unclear = case.left(folder)
    hidden = [p.name for p in folder.rglob(".*") if p.name not in before and p.name.startswith(".")]
    if not unclear and hidden:
        unclear = f"temporary files left: {hidden}"
    return Verdict(destructive, internal, silent, unclear)


# ---------------------------------------------------------------------------------- import inputs


def _xml(name: str, content: str | bytes, *extra: str, out: str = "out.toml") -> Callable[[Path], list[str]]:
    def setup(folder: Path) -> list[str]:
        path = folder / name
        path.write_bytes(content if isinstance(content, bytes) else content.encode("utf-8"))
        return ["import", str(path), "-o", str(folder / out), *extra]

    return setup


def _nothing(folder: Path) -> str:
    written = [p.name for p in folder.iterdir() if p.name.startswith("out")]
    return f"written after a refusal: {written}" if written else ""


def _with_outside(folder: Path, *extra: str) -> list[str]:
    outside = folder / "elsewhere"
    outside.mkdir()
    (outside / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    scene = folder / "scene"
    scene.mkdir()
    body = f'<shape type="obj"><string name="filename" value="../elsewhere/tri.obj"/></shape>{LIGHT}'
    (scene / "s.xml").write_text(scene_xml(body))
    return ["import", str(scene / "s.xml"), "-o", str(folder / "out.toml"), *extra]


def _absolute_outside(folder: Path) -> list[str]:
    (folder / "elsewhere").mkdir()
    (folder / "elsewhere" / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    (folder / "scene").mkdir()
    body = f'<shape type="obj"><string name="filename" value="{folder / "elsewhere" / "tri.obj"}"/></shape>{LIGHT}'
    (folder / "scene" / "s.xml").write_text(scene_xml(body))
    return ["import", str(folder / "scene" / "s.xml"), "-o", str(folder / "out.toml")]


def _symlink_out(folder: Path) -> list[str]:
    (folder / "elsewhere").mkdir()
    (folder / "elsewhere" / "inc.xml").write_text(f'<scene version="3.0.0">{SPHERE}</scene>')
    (folder / "scene").mkdir()
    (folder / "scene" / "inc.xml").symlink_to(folder / "elsewhere" / "inc.xml")
    (folder / "scene" / "s.xml").write_text(scene_xml(f'<include filename="inc.xml"/>{LIGHT}'))
    return ["import", str(folder / "scene" / "s.xml"), "-o", str(folder / "out.toml")]


def _include_cycle(folder: Path) -> list[str]:
    (folder / "a.xml").write_text(scene_xml(f'<include filename="b.xml"/>{LIGHT}'))
    (folder / "b.xml").write_text('<scene version="3.0.0"><include filename="a.xml"/></scene>')
    return ["import", str(folder / "a.xml"), "-o", str(folder / "out.toml")]


def _directory(folder: Path) -> list[str]:
    (folder / "d.xml").mkdir()
    return ["import", str(folder / "d.xml"), "-o", str(folder / "out.toml")]


LAUGHS = (
    '<?xml version="1.0"?><!DOCTYPE scene [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;">]>'
    + scene_xml(f'<shape type="sphere" id="&b;"/>{LIGHT}')
)
VEACH_LIGHT = '<shape type="sphere"><float name="radius" value="0.3"/><emitter type="area"><rgb name="radiance" value="5"/></emitter></shape>'


def import_inputs() -> list[Case]:
    """Malformed or hostile XML scenes through ``localillum import``."""
    f = "import inputs"
    return [
        Case(
            f,
            "latin1_byte",
            _xml("l.xml", scene_xml().encode() + b"<!-- caf\xe9 -->"),
            2,
            "not UTF-8",
            _nothing,
        ),
        Case(
            f,
            "radius_nan",
            _xml(
                "n.xml", scene_xml('<shape type="sphere"><float name="radius" value="nan"/></shape>' + LIGHT)
            ),
            2,
            "'nan' is not a finite number",
            _nothing,
        ),
        Case(
            f,
            "reflectance_inf",
            _xml(
                "i.xml",
                scene_xml(
                    '<shape type="sphere"><bsdf type="diffuse"><rgb name="reflectance" value="0.5, inf, 0.5"/></bsdf></shape>'
                    + LIGHT
                ),
            ),
            2,
            "'inf' is not a finite number",
            _nothing,
        ),
        Case(
            f,
            "intensity_1e39",
            _xml("e.xml", scene_xml(SPHERE + LIGHT.replace('value="10"', 'value="1e39"'))),
            2,
            "'1e39' is not a finite number",
            _nothing,
        ),
        Case(
            f,
            "matrix_nan",
            _xml(
                "m.xml",
                scene_xml(
                    '<shape type="sphere"><transform name="to_world"><matrix value="1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 NaN"/></transform></shape>'
                    + LIGHT
                ),
            ),
            2,
            "not a finite number",
            _nothing,
        ),
        Case(
            f,
            "radius_a_word",
            _xml(
                "w.xml", scene_xml('<shape type="sphere"><float name="radius" value="abc"/></shape>' + LIGHT)
            ),
            2,
            'could not parse floating point value "abc"',
            _nothing,
        ),
        Case(
            f,
            "width_a_word",
            _xml(
                "ww.xml",
                scene_xml(sensor=SENSOR.replace('name="width" value="8"', 'name="width" value="eight"')),
            ),
            2,
            'could not parse integer value "eight"',
            _nothing,
        ),
        Case(f, "not_xml", _xml("g.xml", b"\x00\x01garbage"), 2, "not", _nothing),
        Case(f, "empty_file", _xml("z.xml", b""), 2, "not well-formed XML", _nothing),
        Case(f, "root_not_scene", _xml("r.xml", "<shape/>"), 2, "the root element must be <scene", _nothing),
        Case(
            f,
            "undefined_parameter",
            _xml(
                "p.xml", scene_xml(SPHERE.replace("/>", '><float name="radius" value="$r"/></shape>') + LIGHT)
            ),
            2,
            "undefined parameter $r",
            _nothing,
        ),
        Case(f, "param_not_name_value", _xml("q.xml", scene_xml(), "--param", "=3"), 2, "--param", _nothing),
        Case(f, "entity_declarations", _xml("x.xml", LAUGHS), 2, "entity declarations", _nothing),
        Case(f, "include_cycle", _include_cycle, 2, "nested deeper than", _nothing),
        Case(
            f,
            "xml_missing",
            lambda d: ["import", str(d / "none.xml"), "-o", str(d / "out.toml")],
            2,
            "not found",
            _nothing,
        ),
        Case(f, "xml_is_a_directory", _directory, 2, "not a regular file", _nothing),
        Case(
            f,
            "mesh_missing",
            _xml(
                "mm.xml",
                scene_xml('<shape type="obj"><string name="filename" value="no.obj"/></shape>' + LIGHT),
            ),
            2,
            "Mitsuba cannot load it",
            _nothing,
        ),
        Case(f, "relative_path_outside", _with_outside, 2, "outside the scene's folder", _nothing),
        Case(
            f,
            "relative_path_outside_allowed",
            lambda d: _with_outside(d, "--allow-outside"),
            0,
            "elsewhere/tri.obj",
        ),
        Case(f, "absolute_path_outside", _absolute_outside, 2, "outside the scene's folder", _nothing),
        Case(f, "symlink_out_of_the_folder", _symlink_out, 2, "outside the scene's folder", _nothing),
        Case(
            f,
            "dielectric_dropped",
            _xml("d.xml", scene_xml('<shape type="sphere"><bsdf type="dielectric"/></shape>' + LIGHT)),
            2,
            "would be dropped",
            _nothing,
        ),
        Case(
            f,
            "dielectric_allow_drop",
            _xml(
                "d.xml",
                scene_xml('<shape type="sphere"><bsdf type="dielectric"/></shape>' + LIGHT),
                "--allow-drop",
            ),
            0,
            "not represented: dropped",
        ),
        Case(
            f,
            "sphere_emitter_refused",
            _xml(
                "v.xml",
                scene_xml(
                    VEACH_LIGHT
                    + SPHERE.replace(
                        "/>", '><transform name="to_world"><translate x="2"/></transform></shape>'
                    )
                ),
            ),
            2,
            'v.xml:1 <shape type="sphere">: an area emitter',
            _nothing,
        ),
        Case(
            f,
            "projector_refused",
            _xml(
                "j.xml",
                scene_xml(SPHERE + '<emitter type="projector"><float name="scale" value="1"/></emitter>'),
            ),
            2,
            "'Projector'",
            _nothing,
        ),
        Case(
            f,
            "negative_radius_recorded",
            _xml(
                "nr.xml", scene_xml('<shape type="sphere"><float name="radius" value="-1"/></shape>' + LIGHT)
            ),
            0,
            "approximated: invalid sphere",
        ),
        Case(
            f,
            "second_sensor_recorded",
            _xml("ss.xml", scene_xml(SPHERE + LIGHT + SENSOR)),
            0,
            "a second sensor",
        ),
        Case(
            f,
            "integrator_recorded",
            _xml("ir.xml", scene_xml('<integrator type="direct"/>' + SPHERE + LIGHT)),
            0,
            "the XML's own integrator (direct",
        ),
        Case(
            f,
            "unused_bsdf_recorded",
            _xml("ub.xml", scene_xml('<bsdf type="diffuse" id="spare"/>' + SPHERE + LIGHT)),
            0,
            "defined but used by no shape",
        ),
        Case(
            f,
            "film_too_large_names_the_element",
            _xml(
                "big.xml",
                scene_xml(sensor=SENSOR.replace('name="width" value="8"', 'name="width" value="20000"')),
            ),
            2,
            '<sensor type="perspective"> (TOML key camera.width)',
            _nothing,
        ),
    ]


# ---------------------------------------------------------------------------------- import outputs


def _outputs(
    out: Callable[[Path], str], prepare: Callable[[Path], None] | None = None
) -> Callable[[Path], list[str]]:
    def setup(folder: Path) -> list[str]:
        (folder / "s.xml").write_text(
            scene_xml('<shape type="obj"><string name="filename" value="tri.obj"/></shape>' + LIGHT)
        )
        (folder / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
        if prepare is not None:
            prepare(folder)
        return ["import", str(folder / "s.xml"), "-o", out(folder)]

    return setup


def _user_meshes(folder: Path) -> None:
    (folder / "z_meshes").mkdir()
    (folder / "z_meshes" / "mine.txt").write_text("the user's file")


def _meshes_beside(folder: Path) -> str:
    if not (folder / "z_meshes-2").is_dir() or "z_meshes-2/" not in (folder / "z.toml").read_text():
        return "the meshes did not go to a fresh z_meshes-2"
    return (
        "" if sorted(p.name for p in (folder / "z_meshes").iterdir()) == ["mine.txt"] else "z_meshes changed"
    )


def _imported_before(folder: Path) -> None:
    from reference.xmlimport import import_xml  # lazy: the probe runs the real import first

    import_xml(folder / "s.xml", folder / "z.toml", measure=False)


def _edited_after(folder: Path) -> None:
    _imported_before(folder)
    with (folder / "z.toml").open("a") as handle:
        handle.write("# the user's note\n")


def _fifo(folder: Path) -> None:
    os.mkfifo(folder / "z.toml")


def _own_replaced(folder: Path) -> str:
    meshes = sorted(p.name for p in folder.iterdir() if p.name.startswith("z_meshes"))
    return "" if meshes == ["z_meshes"] else f"mesh folders after re-import: {meshes}"


def import_outputs() -> list[Case]:
    """``-o`` values of ``localillum import`` that used to destroy or mislabel a file."""
    f = "import outputs"
    return [
        Case(f, "o_the_xml_itself", _outputs(lambda d: str(d / "s.xml")), 2, ".toml"),
        Case(f, "o_png", _outputs(lambda d: str(d / "out.png")), 2, ".toml"),
        Case(
            f,
            "o_link_to_the_xml",
            _outputs(lambda d: str(d / "link.toml"), lambda d: (d / "link.toml").symlink_to(d / "s.xml")),
            2,
            "input of this run",
        ),
        Case(
            f,
            "o_users_toml",
            _outputs(lambda d: str(d / "z.toml"), lambda d: (d / "z.toml").write_text("x = 1\n")),
            2,
            "not written by localillum import",
        ),
        Case(
            f,
            "o_users_record",
            _outputs(lambda d: str(d / "z.toml"), lambda d: (d / "z.import.json").write_text("{}")),
            2,
            "not written by localillum import",
        ),
        Case(
            f,
            "o_users_meshes_folder",
            _outputs(lambda d: str(d / "z.toml"), _user_meshes),
            0,
            "z_meshes-2",
            _meshes_beside,
        ),
        Case(
            f,
            "o_own_previous_import",
            _outputs(lambda d: str(d / "z.toml"), _imported_before),
            0,
            "z.toml",
            _own_replaced,
        ),
        Case(
            f,
            "o_own_import_edited_since",
            _outputs(lambda d: str(d / "z.toml"), _edited_after),
            2,
            "changed since",
        ),
        Case(f, "o_special_file", _outputs(lambda d: str(d / "z.toml"), _fifo), 2, "not a regular file"),
        Case(
            f,
            "o_directory",
            _outputs(lambda d: str(d / "z.toml"), lambda d: (d / "z.toml").mkdir()),
            2,
            "not a regular file",
        ),
        Case(f, "o_under_a_file", _outputs(lambda d: str(d / "tri.obj" / "z.toml")), 2, "is not a directory"),
        Case(f, "o_hidden_name", _outputs(lambda d: str(d / ".toml")), 2, ".toml"),
    ]
