"""The probe families of issue 23 for ``compare``, the ``report``/``render`` options and
``--baseline`` (cases and verdicts: ``tests/support/import_probes``), shared by the tests and
``tools/probe_safety.py``."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tests.support.import_probes import ROOT, Case

# --------------------------------------------------------------------------------- compare inputs


def _exr(name: str, layers: dict[str, np.ndarray]) -> Callable[[Path], None]:
    def write(folder: Path) -> None:
        from localillum.imageio import write_exr

        write_exr(folder / name, layers)

    return write


RGB = np.random.default_rng(3).uniform(0.1, 0.9, (8, 8, 3)).astype(np.float32)
VAR = np.full((8, 8, 3), 1e-4, np.float32)


def _compare(
    *extra: str,
    test: dict | None = None,
    ref: dict | None = None,
    mangle: Callable[[Path], None] | None = None,
) -> Callable[[Path], list[str]]:
    def setup(folder: Path) -> list[str]:
        _exr("test.exr", test if test is not None else {"RGB": RGB})(folder)
        _exr("ref.exr", ref if ref is not None else {"RGB": RGB, "var": VAR})(folder)
        if mangle is not None:
            mangle(folder)
        return ["compare", str(folder / "test.exr"), str(folder / "ref.exr"), "--spp", "64", *extra]

    return setup


def _truncate(name: str, keep: float = 0.5) -> Callable[[Path], None]:
    def mangle(folder: Path) -> None:
        data = (folder / name).read_bytes()
        (folder / name).write_bytes(data[: int(len(data) * keep)])

    return mangle


def compare_inputs() -> list[Case]:
    """Malformed images and options through ``localillum compare``."""
    f = "compare inputs"
    partial = {"RGB": RGB, "var.R": VAR[..., 0]}
    return [
        Case(f, "reference_truncated", _compare(mangle=_truncate("ref.exr")), 2, "not a readable EXR file"),
        Case(f, "test_truncated", _compare(mangle=_truncate("test.exr", 0.3)), 2, "not a readable EXR file"),
        Case(
            f, "reference_not_exr", _compare(mangle=lambda d: (d / "ref.exr").write_text("{}")), 2, "ref.exr"
        ),
        Case(f, "variance_partial", _compare(ref=partial), 2, "has only the channels var.R"),
        Case(f, "test_variance_partial", _compare(test=partial), 2, "has only the channels var.R"),
        Case(f, "variance_negative", _compare(ref={"RGB": RGB, "var": -VAR}), 2, "negative"),
        Case(f, "rgb_uint32", _compare(ref={"RGB": (RGB * 100).astype(np.uint32)}), 2, "uint32 integers"),
        Case(
            f,
            "reference_nan",
            _compare(ref={"RGB": np.where(RGB > 0.5, np.nan, RGB).astype(np.float32)}),
            2,
            "non-finite",
        ),
        Case(f, "exposure_1e6", _compare("--exposure", "1e6"), 2, "--exposure"),
        Case(f, "alpha_2", _compare("--alpha", "2"), 2, "--alpha"),
        Case(f, "percentile_200", _compare("--percentile", "200"), 2, "--percentile"),
        Case(f, "spp_0", _compare("--spp", "0"), 2, "--spp"),
        Case(f, "max_relmse_nan", _compare("--max-relmse", "nan"), 2, "--max-relmse"),
        Case(f, "z_fraction_0", _compare("--z-fraction", "0"), 2, "--z-fraction"),
        Case(f, "sizes_differ", _compare(ref={"RGB": RGB[:4], "var": VAR[:4]}), 2, "same size"),
    ]


# --------------------------------------------------------------------------------- report options


def _plain_scene(folder: Path) -> Path:
    shutil.copy(ROOT / "scenes" / "lambert_sphere.toml", folder / "s.toml")
    return folder / "s.toml"


def report_options() -> list[Case]:
    """``localillum report`` / ``render`` options that used to run unbounded or pass silently."""
    f = "report options"
    return [
        Case(
            f,
            "scenes_unknown_name",
            lambda d: ["report", "--quick", "--scenes", "nosuchscene", "--out", str(d / "r")],
            2,
            "not found",
        ),
        Case(
            f,
            "workers_100000",
            lambda d: [
                "report",
                "--quick",
                "--scenes",
                str(_plain_scene(d)),
                "--workers",
                "100000",
                "--out",
                str(d / "r"),
            ],
            2,
            "--workers 100000",
        ),
        Case(
            f,
            "workers_0",
            lambda d: [
                "report",
                "--quick",
                "--scenes",
                str(_plain_scene(d)),
                "--workers",
                "0",
                "--out",
                str(d / "r"),
            ],
            2,
            "--workers 0",
        ),
        Case(
            f,
            "baseline_is_out",
            lambda d: [
                "report",
                "--quick",
                "--scenes",
                str(_plain_scene(d)),
                "--out",
                str(d / "r"),
                "--baseline",
                str(d / "r"),
            ],
            2,
            "is --out",
        ),
        Case(
            f,
            "baseline_missing",
            lambda d: [
                "report",
                "--quick",
                "--scenes",
                str(_plain_scene(d)),
                "--out",
                str(d / "r"),
                "--baseline",
                str(d / "none"),
            ],
            2,
            "not a report directory",
        ),
        Case(f, "baseline_index_not_json", _index_not_json, 2, "not a JSON object"),
        Case(
            f,
            "render_exposure_1e6",
            lambda d: [
                "render",
                str(_plain_scene(d)),
                "-o",
                str(d / "o.exr"),
                "--exposure",
                "1e6",
                "--width",
                "8",
                "--height",
                "8",
            ],
            2,
            "--exposure",
            lambda d: "EXR written" if (d / "o.exr").exists() else "",
        ),
    ]


def _index_not_json(folder: Path) -> list[str]:
    (folder / "base").mkdir()
    (folder / "base" / "index.json").write_text("{not json")
    return [
        "report",
        "--quick",
        "--scenes",
        str(_plain_scene(folder)),
        "--out",
        str(folder / "r"),
        "--baseline",
        str(folder / "base"),
    ]


# -------------------------------------------------------------------------------- baseline inputs


def _tamper(change: Callable[[Path], None]) -> Callable[[Path, Path], Path]:
    """Copy the finished report ``base`` to ``folder/baseline`` and tamper with it."""

    def make(folder: Path, base: Path) -> Path:
        target = folder / "baseline"
        shutil.copytree(base, target)
        change(next(p for p in target.iterdir() if (p / "results.json").is_file() and p.name != "stability"))
        return target

    return make


def _results(edit: Callable[[dict], None]) -> Callable[[Path], None]:
    def change(scene: Path) -> None:
        data = json.loads((scene / "results.json").read_text())
        edit(data)
        (scene / "results.json").write_text(json.dumps(data))

    return change


def _exr_file(name: str, edit: Callable[[Path], None]) -> Callable[[Path], None]:
    return lambda scene: edit(scene / name)


def _truncated(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _negative(path: Path) -> None:
    from localillum.imageio import read_exr, write_exr

    write_exr(path, {"RGB": -np.abs(read_exr(path)[0]["RGB"]) - 1e-3})


def _partial_rgb(path: Path) -> None:
    from localillum.imageio import read_exr, write_exr

    write_exr(path, {"R": read_exr(path)[0]["RGB"][..., 0]})


def _integers(path: Path) -> None:
    from localillum.imageio import read_exr, write_exr

    write_exr(path, {"RGB": (np.abs(read_exr(path)[0]["RGB"]) * 100).astype(np.uint32)})


def _nan(path: Path) -> None:
    from localillum.imageio import read_exr, write_exr

    rgb = read_exr(path)[0]["RGB"]
    rgb[0, 0, 0] = np.nan
    write_exr(path, {"RGB": rgb})


def _resized(path: Path) -> None:
    from localillum.imageio import read_exr, write_exr

    write_exr(path, {"RGB": np.ascontiguousarray(read_exr(path)[0]["RGB"][:-2])})


@dataclass(frozen=True)
class BaselineCase:
    """A tampered baseline: ``make(folder, base)`` returns its folder; the report against it must
    exit ``expect`` with ``fragment`` in its one error line, and still write its index."""

    family: str
    name: str
    make: Callable[[Path, Path], Path]
    expect: int
    fragment: str


def baseline_inputs() -> list[BaselineCase]:
    f = "baseline inputs"
    headline = lambda key, value: _results(lambda d: d["headline"].__setitem__(key, value))  # noqa: E731
    return [
        BaselineCase(
            f, "string_total_relmse", _tamper(headline("total_relmse", "0.5")), 2, "headline.total_relmse"
        ),
        BaselineCase(
            f,
            "string_fraction",
            _tamper(_results(lambda d: d["headline"]["fractions"].__setitem__("brdf", "x"))),
            2,
            "headline.fractions.brdf",
        ),
        BaselineCase(f, "number_as_pick", _tamper(headline("pick", 3)), 2, "headline.pick"),
        BaselineCase(
            f,
            "headline_a_list",
            _tamper(_results(lambda d: d.__setitem__("headline", [1, 2]))),
            2,
            "key 'headline'",
        ),
        BaselineCase(
            f,
            "scene_marked_failed",
            _tamper(_results(lambda d: d.__setitem__("status", "failed"))),
            2,
            "key 'status' is 'failed'",
        ),
        BaselineCase(
            f,
            "results_not_json",
            _tamper(lambda s: (s / "results.json").write_text("{truncated")),
            2,
            "not a JSON object",
        ),
        BaselineCase(
            f,
            "image_truncated",
            _tamper(_exr_file("img_empirical.exr", _truncated)),
            2,
            "not a readable EXR file",
        ),
        BaselineCase(f, "variance_truncated", _tamper(_exr_file("var_gi.exr", _truncated)), 2, "var_gi.exr"),
        BaselineCase(
            f, "variance_negative", _tamper(_exr_file("var_gi.exr", _negative)), 2, "negative values"
        ),
        BaselineCase(
            f, "image_partial_rgb", _tamper(_exr_file("img_gi.exr", _partial_rgb)), 2, "no RGB layer"
        ),
        BaselineCase(f, "image_integers", _tamper(_exr_file("img_fine_phong.exr", _integers)), 2, "integers"),
        BaselineCase(f, "image_nan", _tamper(_exr_file("img_physical.exr", _nan)), 2, "non-finite"),
        BaselineCase(f, "image_other_size", _tamper(_exr_file("img_direct.exr", _resized)), 1, ""),
        BaselineCase(f, "image_missing", _tamper(lambda s: (s / "img_unshadowed.exr").unlink()), 1, ""),
    ]
