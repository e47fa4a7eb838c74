"""``localillum compare`` and ``comparison.measures.image_comparison`` on real Mitsuba references.

Acceptance (issue 13): against a 4096 spp reference with its variance, an image scaled by 1.01 fails
(exit 1) and an independent render of the same reference at the same spp (another seed) passes
(exit 0). Scene: ``scenes/lambert_sphere.toml`` at 32x32, the ``direct`` rung (seconds per render;
cached in the shared reference cache).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from comparison.measures.image_comparison import Tolerances, compare
from localillum.imageio import read_exr, write_exr, write_png_preview
from localillum.scenefile import load_scene
from localillum_cli.main import main
from reference.cache import default_cache_dir, write_reference_exr
from reference.render import render_reference
from reference.result import Reference

ROOT = Path(__file__).resolve().parents[2]
SPP = 4096


@pytest.fixture(scope="session")
def references() -> tuple[Reference, Reference]:
    """Two independent 4096 spp direct-light references (seeds 0 and 1) of the 32x32 Lambert sphere."""
    scene = load_scene(ROOT / "scenes" / "lambert_sphere.toml").with_camera(width=32, height=32)
    return tuple(
        render_reference(
            scene,
            "direct",
            SPP,
            seed,
            cache_dir=default_cache_dir(),  # type: ignore
            progress=False,
        )
        for seed in (0, 1)
    )


@pytest.fixture(scope="session")
def files(
    references: tuple[Reference, Reference], tmp_path_factory: pytest.TempPathFactory
) -> dict[str, Path]:
    """ref.exr (seed 0), independent.exr (seed 1), both with 'var'; scaled.exr = 1.01 x ref, no 'var';
    scaled_noisy.exr = 1.01 x independent with its variance scaled by 1.01^2."""
    directory = tmp_path_factory.mktemp("compare")
    ref, other = references
    paths = {name: directory / f"{name}.exr" for name in ("ref", "independent", "scaled", "scaled_noisy")}
    write_reference_exr(paths["ref"], ref)
    write_reference_exr(paths["independent"], other)
    write_exr(paths["scaled"], {"RGB": ref.radiance * np.float32(1.01)})
    write_exr(paths["scaled_noisy"], {"RGB": other.radiance * 1.01, "var": other.variance_of_mean * 1.01**2})
    return paths


def _cli(*argv: str | Path) -> tuple[int, str, str]:
    out = subprocess.run(
        [sys.executable, "-m", "localillum_cli", "compare", *map(str, argv)],
        cwd=ROOT,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
        capture_output=True,
        text=True,
        timeout=300,
    )
    return out.returncode, out.stdout, out.stderr


def test_acceptance_scaled_image_fails_and_independent_render_passes(files: dict[str, Path]) -> None:
    code, out, err = _cli(files["scaled"], files["ref"], "--json")
    assert code == 1, err
    scaled = json.loads(out)
    code_noisy, out_noisy, err_noisy = _cli(files["scaled_noisy"], files["ref"], "--json")
    assert code_noisy == 1, err_noisy
    scaled_noisy = json.loads(out_noisy)
    code, out, err = _cli(files["independent"], files["ref"], "--json")
    assert code == 0, out + err
    same = json.loads(out)
    for label, record in (("x1.01", scaled), ("x1.01 noisy", scaled_noisy), ("independent", same)):
        z = record["z_test"]
        print(
            f"{label}: relMSE {record['metrics']['relmse']:.3g}, z accepted {z['accepted_fraction']:.4%} "
            f"of {z['n_tests']} (rejected {z['n_rejected']}, |z| > {z['z_critical']:.3g}), "
            f"max z {z['max_z']:.3g}"
        )
    assert scaled["z_test"]["min_variance_of_mean"] == pytest.approx(1e-4 / SPP)
    assert not scaled["passed"] and scaled["failures"][0].startswith("z-test")
    assert same["passed"] and same["z_test"]["accepted_fraction"] >= 0.9975
    assert not scaled_noisy["passed"]


def test_noisy_test_image_adds_its_variance(files: dict[str, Path], tmp_path: Path) -> None:
    code, _, err = _cli(files["scaled_noisy"], files["ref"], "--diagnostics", tmp_path)
    assert code == 1, err
    z = read_exr(tmp_path / "z.exr")[0]["RGB"].astype(np.float64)
    ref, test = read_exr(files["ref"])[0], read_exr(files["scaled_noisy"])[0]
    both = ref["var"].astype(np.float64) + test["var"]
    expected = np.abs(test["RGB"].astype(np.float64) - ref["RGB"]) / np.sqrt(np.maximum(both, 1e-4 / SPP))
    np.testing.assert_allclose(z, expected, rtol=1e-6)
    # Where the summed variance is above the floor, the test image's own variance made a difference.
    above = both > 1e-4 / SPP
    print(f"pixel-channels whose summed variance exceeds the floor 1e-4/spp: {int(above.sum())}")
    assert above.sum() > 10


def test_text_output_and_diagnostics(files: dict[str, Path], tmp_path: Path) -> None:
    code, out, err = _cli(files["scaled"], files["ref"], "--diagnostics", tmp_path / "diag")
    assert code == 1, err
    assert "FAIL" in out and "worst pixel-channels:" in out and "psnr" in out and "flip_hdr" in out
    for name in ("diff.exr", "diff.png", "z.exr", "zmap.png", "relmse.png", "flip.png", "summary.json"):
        assert (tmp_path / "diag" / name).is_file(), name
    summary = json.loads((tmp_path / "diag" / "summary.json").read_text())
    assert summary["passed"] is False
    channels, _ = read_exr(tmp_path / "diag" / "z.exr")
    assert channels["RGB"].max() == pytest.approx(summary["z_test"]["max_z"], rel=1e-6)


def test_python_compare_matches_the_command(references: tuple[Reference, Reference]) -> None:
    ref, other = references
    result = compare(
        ref.radiance,
        other.radiance,
        variance=ref.variance_of_mean,
        image_variance=other.variance_of_mean,
        spp=ref.spp,
    )
    assert result.passed, result.summary()
    record = result.to_json()
    assert set(record["metrics"]) >= {"relmse", "psnr", "ssim", "flip_hdr", "delta_e2000", "max_abs_error"}
    json.dumps(record, allow_nan=False)
    # A tolerance the independent render cannot meet makes the same pair fail.
    strict = compare(
        ref.radiance,
        other.radiance,
        variance=ref.variance_of_mean,
        spp=ref.spp,
        image_variance=other.variance_of_mean,
        tolerances=Tolerances(min_psnr=200.0),
    )
    assert not strict.passed and strict.failures[0].startswith("psnr")


def test_masks_exclude_pixels(files: dict[str, Path], tmp_path: Path) -> None:
    ref = read_exr(files["ref"])[0]
    scaled = ref["RGB"].copy()
    scaled[:, 16:] *= 1.5  # the right half is wrong
    write_exr(tmp_path / "half.exr", {"RGB": scaled})
    mask = np.zeros((32, 32, 3))
    mask[:, :16] = 1.0
    write_png_preview(tmp_path / "left.png", mask)
    assert _cli(tmp_path / "half.exr", files["ref"])[0] == 1
    code, out, err = _cli(tmp_path / "half.exr", files["ref"], "--mask", tmp_path / "left.png", "--json")
    assert code == 0, out + err
    assert json.loads(out)["pixels"] == {"compared": 32 * 16, "total": 32 * 32}
    code, out, _ = _cli(files["independent"], files["ref"], "--exclude-background", "--json")
    coverage = read_exr(files["ref"])[0]["A"]
    assert code == 0 and json.loads(out)["pixels"]["compared"] == int((coverage > 0).sum())


def test_tolerances_without_variance(files: dict[str, Path], tmp_path: Path) -> None:
    ref = read_exr(files["ref"])[0]["RGB"]
    write_exr(tmp_path / "plain_ref.exr", {"RGB": ref})
    # No variance: the default relMSE bound 1e-4 accepts a 1 % scale, --max-abs-error does not.
    assert _cli(files["scaled"], tmp_path / "plain_ref.exr")[0] == 0
    code, out, _ = _cli(files["scaled"], tmp_path / "plain_ref.exr", "--max-abs-error", "1e-4")
    assert code == 1 and "max |diff|" in out


def test_bad_input_exits_2_with_one_line_naming_the_file(files: dict[str, Path], tmp_path: Path) -> None:
    missing = tmp_path / "missing.exr"
    not_exr = tmp_path / "text.exr"
    not_exr.write_text("not an image")
    small = tmp_path / "small.exr"
    write_exr(small, {"RGB": np.zeros((16, 32, 3), np.float32)})
    no_spp = tmp_path / "no_spp.exr"
    write_exr(no_spp, {"RGB": read_exr(files["ref"])[0]["RGB"], "var": read_exr(files["ref"])[0]["var"]})
    cases = [
        ((missing, files["ref"]), str(missing)),
        ((files["ref"], not_exr), str(not_exr)),
        ((small, files["ref"]), str(small)),
        ((files["scaled"], files["ref"], "--mask", missing), str(missing)),
        ((files["scaled"], no_spp), str(no_spp)),
        ((files["scaled"], files["scaled"], "--exclude-background"), str(files["scaled"])),
    ]
    for argv, named in cases:
        code, out, err = _cli(*argv)
        assert code == 2, (argv, out, err)
        assert len(err.strip().splitlines()) == 1 and named in err, err
    assert "is 32x16 but" in _cli(small, files["ref"])[2]


def test_in_process_entry_point(files: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compare", str(files["independent"]), str(files["ref"])]) == 0
    assert "PASS" in capsys.readouterr().out
