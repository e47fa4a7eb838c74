"""Scene builders of the sweeps (camera, plane, scene tables, OBJ files) and the render helpers."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from localillum.render import render
from localillum.scene import Scene
from localillum.scenefile import parse_scene
from localillum.settings import RenderSettings

from .pinhole import _Pinhole, _plane_points


def _render(scene: Scene, settings: RenderSettings):
    start = time.perf_counter()
    image = render(scene, settings)
    seconds = time.perf_counter() - start
    return np.asarray(image.radiance, dtype=np.float64), image, seconds


def _camera(origin, target, size: int, *, fov: float = 40.0, up=(0.0, 1.0, 0.0), **extra) -> dict:
    return {
        "origin": [float(v) for v in origin],
        "target": [float(v) for v in target],
        "up": [float(v) for v in up],
        "fov": float(fov),
        "width": int(size),
        "height": int(size),
        **extra,
    }


def _plane(material: str, half_size: float = 2.0) -> dict:
    """A rectangle in the y = 0 plane, normal +y, [-half_size, half_size]^2."""
    return {
        "type": "rectangle",
        "material": material,
        "name": "plane",
        "transform": [
            {"scale": [half_size, half_size, 1.0]},
            {"rotate": {"axis": [1.0, 0.0, 0.0], "angle": -90.0}},
        ],
    }


def _scene(name: str, raw: dict, base_dir: str | Path = ".") -> Scene:
    raw = {"name": name, **raw}
    return parse_scene(raw, source=f"<stability:{name}>", base_dir=base_dir)


def _render_plane(scene: Scene, settings: RenderSettings):
    """Render a one-plane scene; returns (radiance, coverage, plane normal, unit view vectors at
    the exact ray-plane points of every pixel centre)."""
    radiance, image, _ = _render(scene, settings)
    pinhole = _Pinhole.of(scene)
    n_plane = _plane_normal(scene)
    p = _plane_points(pinhole, n_plane, scene.shapes[0].world_from_object[:3, 3])
    v = pinhole.eye - p
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    return radiance, image.coverage, n_plane, v


def _plane_normal(scene: Scene) -> np.ndarray:
    """(3,) unit world normal of the scene's first shape, a rectangle (normal +z in its frame).

    From the scene's transform (inverse transpose), not from the renderer: a rotation by -90
    degrees about x leaves a 6e-17 z component, which decides the sign of n.l at exactly 90 deg.
    """
    matrix = scene.shapes[0].world_from_object[:3, :3]
    n = np.linalg.inv(matrix).T @ np.array([0.0, 0.0, 1.0])
    return n / np.linalg.norm(n)


def _write_obj(directory: Path, name: str, positions: np.ndarray, faces: np.ndarray) -> str:
    """Write an OBJ (positions only, 1-based faces) with full float64 precision; returns its name."""
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in np.asarray(positions, dtype=np.float64).tolist()]
    lines += ["f " + " ".join(str(int(i) + 1) for i in face) for face in np.asarray(faces)]
    path = directory / f"{name}.obj"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path.name
