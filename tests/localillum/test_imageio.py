"""Tests for localillum.imageio: EXR round trips, errors on bad files, atomic writes, tone mapping."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from PIL import Image

from localillum.imageio import (
    ImageFileError,
    read_exr,
    to_display_linear,
    to_display_srgb,
    write_exr,
    write_png_preview,
)


def _srgb_oetf_closed_form(y):
    """IEC 61966-2-1 encoding, written out here independently of colour-science."""
    y = np.asarray(y, dtype=np.float64)
    return np.where(y <= 0.0031308, 12.92 * y, 1.055 * np.power(y, 1.0 / 2.4) - 0.055)


def _bits(a):
    return np.ascontiguousarray(a, dtype=np.float32).view(np.uint32)


def _leftover_temp_files(directory):
    return [name for name in os.listdir(directory) if name.endswith(".tmp")]


# ---------------------------------------------------------------------------------------------
# round trips


def test_float32_round_trip_is_bit_exact(tmp_path):
    rng = np.random.default_rng(1)
    rgb = rng.standard_normal((7, 9, 3)).astype(np.float32) * 10
    # values that lossy or half-float storage would change
    rgb[0, 0] = [np.float32(1e-40), -0.0, np.finfo(np.float32).max]
    rgb[0, 1] = [np.inf, -np.inf, np.float32(1.0 + 2**-23)]
    z = rng.random((7, 9)).astype(np.float32)
    path = tmp_path / "a.exr"
    write_exr(path, {"RGB": rgb, "Z": z})
    channels, header = read_exr(path)
    assert set(channels) == {"RGB", "Z"}
    assert channels["RGB"].dtype == np.float32 and channels["RGB"].shape == (7, 9, 3)
    np.testing.assert_array_equal(_bits(channels["RGB"]), _bits(rgb))
    np.testing.assert_array_equal(_bits(channels["Z"]), _bits(z))
    assert header == {}


@pytest.mark.parametrize(
    "make_view",
    [
        lambda a: a.transpose(1, 0, 2),  # transposed view: the case OpenEXR scrambles silently
        lambda a: a[:, ::2, :],  # strided view
        lambda a: a[::-1, :, ::-1],  # negative strides
    ],
    ids=["transposed", "strided", "reversed"],
)
def test_non_contiguous_input_round_trips(tmp_path, make_view):
    rng = np.random.default_rng(2)
    base = rng.random((6, 10, 3)).astype(np.float32)
    view = make_view(base)
    assert not view.flags["C_CONTIGUOUS"]
    path = tmp_path / "view.exr"
    write_exr(path, {"RGB": view, "Y": view[..., 1]})
    channels, _ = read_exr(path)
    np.testing.assert_array_equal(channels["RGB"], view)
    np.testing.assert_array_equal(channels["Y"], view[..., 1])


def test_layers_and_single_channels_are_named_as_documented(tmp_path):
    import OpenEXR

    h, w = 4, 5
    rgb = np.full((h, w, 3), 0.25, np.float32)
    var = np.arange(h * w * 3, dtype=np.float32).reshape(h, w, 3)
    normal_x = np.linspace(-1, 1, h * w, dtype=np.float32).reshape(h, w)
    ids = np.arange(h * w).reshape(h, w)  # int64 in, uint32 out
    path = tmp_path / "layers.exr"
    write_exr(path, {"RGB": rgb, "var": var, "N.x": normal_x, "prim_id": ids})
    # what is in the file, read by OpenEXR itself
    names = {c.name for c in OpenEXR.File(str(path), header_only=True).header()["channels"]}
    assert names == {"R", "G", "B", "var.R", "var.G", "var.B", "N.x", "prim_id"}
    channels, _ = read_exr(path)
    assert set(channels) == {"RGB", "var", "N.x", "prim_id"}
    np.testing.assert_array_equal(channels["var"], var)
    np.testing.assert_array_equal(channels["N.x"], normal_x)
    assert channels["prim_id"].dtype == np.uint32
    np.testing.assert_array_equal(channels["prim_id"], ids)


def test_float64_is_stored_as_float32(tmp_path):
    a = np.random.default_rng(3).random((3, 4, 3))  # float64
    path = tmp_path / "f64.exr"
    write_exr(path, {"RGB": a})
    channels, _ = read_exr(path)
    assert channels["RGB"].dtype == np.float32
    np.testing.assert_array_equal(channels["RGB"], a.astype(np.float32))


def test_float64_overflowing_float32_is_refused(tmp_path):
    a = np.ones((2, 2, 3))
    a[1, 1, 2] = 1e300
    with pytest.raises(ValueError, match="float32 range"):
        write_exr(tmp_path / "big.exr", {"RGB": a})
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize(
    ("channels", "message"),
    [
        ({"RGB": np.zeros((4, 4, 2), np.float32)}, "expected \\(H, W, 3\\) or \\(H, W\\)"),
        ({"RGB": np.zeros((4, 4), np.float32)}, "'RGB' has shape"),
        ({"RGB": np.zeros((4, 4, 3)), "Z": np.zeros((4, 5))}, "same \\(H, W\\)"),
        ({"ids": -np.ones((2, 2), np.int32)}, "outside \\[0, 2\\*\\*32 - 1\\]"),
        ({"s": np.array([["a", "b"]])}, "dtype"),
        ({"var": np.zeros((2, 2, 3)), "var.R": np.zeros((2, 2))}, "given twice"),
        ({}, "non-empty dict"),
    ],
)
def test_bad_channels_raise_and_leave_no_file(tmp_path, channels, message):
    path = tmp_path / "bad.exr"
    with pytest.raises(ValueError, match=message) as info:
        write_exr(path, channels)
    assert "bad.exr" in str(info.value)
    assert os.listdir(tmp_path) == []


# ---------------------------------------------------------------------------------------------
# header metadata


def test_header_json_round_trip(tmp_path):
    header = {
        "settings": {"spp": 64, "integrator": {"type": "path", "max_depth": 2}, "seeds": [1, 2, 3]},
        "scene": "cornell — ä",
        "exposure": -1.5,
        "flag": True,
        "nothing": None,
        "numpy_scalar": np.float32(0.25),
        "numpy_array": np.array([1, 2]),
    }
    path = tmp_path / "h.exr"
    write_exr(path, {"RGB": np.zeros((2, 3, 3), np.float32)}, header)
    _, back = read_exr(path)
    expected = json.loads(json.dumps({**header, "numpy_scalar": 0.25, "numpy_array": [1, 2]}))
    assert back == expected
    assert type(back["settings"]["spp"]) is int and back["flag"] is True and back["nothing"] is None


def test_foreign_attributes_are_returned_as_openexr_gives_them(tmp_path):
    import OpenEXR

    path = tmp_path / "foreign.exr"
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage, "owner": "3"}
    OpenEXR.File(header, {"RGB": np.zeros((2, 2, 3), np.float32)}).write(str(path))
    _, back = read_exr(path)
    assert back == {"owner": "3"}  # a plain string, not JSON-decoded to the int 3


@pytest.mark.parametrize(
    ("header", "message"),
    [
        ({"compression": 1}, "reserved"),
        ({"localillum_json_keys": "[]"}, "reserved"),
        ({"x": float("nan")}, "not JSON-serialisable"),
        ({"x": object()}, "not JSON-serialisable"),
        ({3: "a"}, "non-empty string"),
    ],
)
def test_bad_header_is_refused(tmp_path, header, message):
    with pytest.raises(ValueError, match=message):
        write_exr(tmp_path / "h.exr", {"Z": np.zeros((2, 2))}, header)
    assert os.listdir(tmp_path) == []


# ---------------------------------------------------------------------------------------------
# bad files


def test_missing_file_names_the_file(tmp_path):
    path = tmp_path / "nope.exr"
    with pytest.raises(ImageFileError, match=r"nope\.exr.*does not exist"):
        read_exr(path)


@pytest.mark.parametrize("keep_fraction", [0.3, 0.9, 0.999])
def test_truncated_file_raises_image_file_error_naming_it(tmp_path, keep_fraction):
    rng = np.random.default_rng(4)
    path = tmp_path / "whole.exr"
    write_exr(path, {"RGB": rng.random((40, 30, 3)).astype(np.float32)})
    data = path.read_bytes()
    cut = tmp_path / "cut.exr"
    cut.write_bytes(data[: int(len(data) * keep_fraction)])
    with pytest.raises(ImageFileError, match=r"cut\.exr") as info:
        read_exr(cut)
    assert isinstance(info.value, ValueError)


def test_non_exr_file_raises(tmp_path):
    path = tmp_path / "fake.exr"
    path.write_bytes(b"this is not an EXR file" * 10)
    with pytest.raises(ImageFileError, match=r"fake\.exr"):
        read_exr(path)
    with pytest.raises(ImageFileError, match="not a regular file"):
        read_exr(tmp_path)


# ---------------------------------------------------------------------------------------------
# atomic writes


def test_failed_write_keeps_old_file_and_leaves_no_temp(tmp_path):
    path = tmp_path / "img.exr"
    good = np.full((3, 3, 3), 0.5, np.float32)
    write_exr(path, {"RGB": good})
    before = path.read_bytes()
    with pytest.raises(ValueError):
        write_exr(path, {"RGB": np.zeros((3, 3, 4), np.float32)})  # invalid channel
    assert path.read_bytes() == before
    assert _leftover_temp_files(tmp_path) == []


def test_failure_after_the_temp_file_was_written_removes_it(tmp_path):
    # The destination is a directory: OpenEXR writes the temporary file, os.replace then fails.
    target = tmp_path / "is_a_dir.exr"
    target.mkdir()
    with pytest.raises(OSError):
        write_exr(target, {"RGB": np.zeros((2, 2, 3), np.float32)})
    assert sorted(os.listdir(tmp_path)) == ["is_a_dir.exr"]
    assert os.listdir(target) == []
    with pytest.raises(OSError):
        write_png_preview(target, np.zeros((2, 2, 3)))
    assert sorted(os.listdir(tmp_path)) == ["is_a_dir.exr"]


def test_missing_directory_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="does not exist"):
        write_exr(tmp_path / "no" / "such" / "a.exr", {"Z": np.zeros((2, 2))})


# ---------------------------------------------------------------------------------------------
# tone mapping and PNG previews


def test_to_display_srgb_closed_form():
    x = np.array([[[0.0, 0.001, 0.0031308], [0.18, 0.5, 1.0], [2.0, -0.3, 0.75]]])
    clipped = np.clip(x, 0.0, 1.0)
    np.testing.assert_allclose(to_display_srgb(x), _srgb_oetf_closed_form(clipped), atol=1e-12)
    reinhard = np.maximum(x, 0) / (1 + np.maximum(x, 0))
    np.testing.assert_allclose(
        to_display_srgb(x, tonemap="reinhard"), _srgb_oetf_closed_form(reinhard), atol=1e-12
    )
    # exposure is in stops: +1 doubles the linear value before the tone map
    np.testing.assert_allclose(to_display_linear(x, exposure=1.0), np.clip(2 * x, 0, 1))
    assert to_display_linear(np.full((1, 1, 3), 1e30), tonemap="reinhard").max() <= 1.0


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_to_display_refuses_non_finite(bad):
    x = np.zeros((2, 2, 3))
    x[1, 0, 2] = bad
    with pytest.raises(ValueError, match=r"non-finite.*\(1, 0, 2\)"):
        to_display_srgb(x)


def test_unknown_tonemap_is_refused():
    with pytest.raises(ValueError, match=r"unknown tonemap 'aces'.*clip"):
        to_display_srgb(np.zeros((1, 1, 3)), tonemap="aces")


def test_png_preview_values(tmp_path):
    x = np.array([[[0.5, 0.0, 1.0], [0.0031308, 4.0, 0.2]]], dtype=np.float32)
    path = tmp_path / "p.png"
    write_png_preview(path, x)
    with Image.open(path) as image:
        assert image.mode == "RGB" and image.size == (2, 1)
        pixels = np.asarray(image)
    expected = np.floor(_srgb_oetf_closed_form(np.clip(x, 0, 1)) * 255 + 0.5).astype(np.uint8)
    np.testing.assert_array_equal(pixels, expected)
    assert pixels[0, 0, 0] == 188  # linear 0.5 -> sRGB 0.7354 -> 188
    assert _leftover_temp_files(tmp_path) == []


def test_png_preview_refuses_nan_and_leaves_nothing(tmp_path):
    x = np.zeros((2, 2, 3))
    x[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        write_png_preview(tmp_path / "nan.png", x)
    assert os.listdir(tmp_path) == []
