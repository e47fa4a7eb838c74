"""The light-view matrices of the shadow maps, without rendering them (read-only helper).

:func:`localillum.shadows.build_shadow_map` chooses a view per light (orthographic for a
directional light, perspective for a spot of cutoff < 89 degrees, a cube or a hemicube for the
rest), fits it to the scene and *rasterizes* it. Another engine that renders the same depth
buffers itself (the OpenGL peer, ``peers.opengl``) needs only the first two steps: this module
returns the same matrices, resolutions and skipped cube faces as ``build_shadow_map`` /
``build_shadowing`` for the same inputs, bit for bit (``tests/localillum/test_shadow_frames.py``
checks them against the :class:`~localillum.lightview.LightView` of every built-in scene's lights).
It reuses the fitting code of ``lightview`` and ``shadows`` where that is a separate function
and repeats the few lines that are not (the view fits inside ``orthographic_view`` and
``perspective_view``, which rasterize straight after fitting).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .database import WorldGeometry
from .frozen import lock_arrays
from .lightview import (
    _NEAR_FRACTION,
    CUBE_FACES,
    _any_up,
    _perspective_clip,
    depth_range,
    look_at,
)
from .raycast import caster_faces
from .scene import Light
from .settings import RenderSettings
from .shadow_maps import frame_about, unreached_cube_faces

__all__ = ["ShadowFrames", "ViewFrame", "shadow_frames", "shadowing_frames"]


@dataclass(frozen=True, eq=False)
class ViewFrame:
    """One light view's matrices (those of :class:`~localillum.lightview.LightView`, no buffers).

    projection: "perspective" or "orthographic". view_from_world: (4, 4) float64 rigid.
    clip_from_view: (4, 4) float64 (depth near -> NDC 0, far -> 1). raster_from_world: (3, 4)
    float64 world point -> (x w, y w, w) in texels (y down). width, height: texels. near, far:
    the depth range [scene units]. Arrays read-only.
    """

    projection: str
    view_from_world: np.ndarray
    clip_from_view: np.ndarray
    raster_from_world: np.ndarray
    width: int
    height: int
    near: float
    far: float

    def __post_init__(self) -> None:
        lock_arrays(self)

    @property
    def clip_from_world(self) -> np.ndarray:
        """(4, 4) float64 clip_from_view @ view_from_world."""
        matrix: np.ndarray = self.clip_from_view @ self.view_from_world
        return matrix


@dataclass(frozen=True, eq=False)
class ShadowFrames:
    """The views of one light's shadow map (:class:`~localillum.shadows.ShadowMap` without depth).

    kind: "orthographic", "perspective" or "cube"; views: one frame, or six (None: a face that is
    not rendered); position: (3,) float64 world (None for directional); cube_from_world: (3, 3)
    float64. Invariant: as ``ShadowMap``.
    """

    kind: str
    views: tuple[ViewFrame | None, ...]
    position: np.ndarray | None
    cube_from_world: np.ndarray
    casters: np.ndarray

    def __post_init__(self) -> None:
        lock_arrays(self)


def _frame(
    projection: str, view: np.ndarray, clip: np.ndarray, width: int, height: int, near: float, far: float
) -> ViewFrame:
    """As ``lightview.render_view`` builds its matrices."""
    viewport = np.array(
        [[width / 2.0, 0.0, width / 2.0], [0.0, -height / 2.0, height / 2.0], [0.0, 0.0, 1.0]]
    )
    raster_from_world = viewport @ (clip @ view)[[0, 1, 3]]
    return ViewFrame(projection, view, clip, raster_from_world, width, height, float(near), float(far))


def _perspective(
    world: WorldGeometry,
    eye: np.ndarray,
    forward: np.ndarray,
    up: np.ndarray,
    tan_half: float,
    resolution: int,
    faces: np.ndarray,
    near: float | None = None,
    far: float | None = None,
) -> ViewFrame:
    """As ``lightview.perspective_view`` fits its frustum."""
    view = look_at(eye, forward, up)
    if far is None:
        far = max(1.01 * depth_range(world, view, faces)[1], 1e-9)
    if near is None:
        near = _NEAR_FRACTION * far
    clip = _perspective_clip(tan_half, near, far)
    return _frame("perspective", view, clip, resolution, resolution, near, far)


def _orthographic(
    world: WorldGeometry,
    direction: np.ndarray,
    resolution: int,
    bounds_world: np.ndarray | None,
    faces: np.ndarray,
) -> ViewFrame:
    """As ``lightview.directional_view`` / ``orthographic_view`` fit the view."""
    ids = np.asarray(faces, np.int64)
    casters = world.p_world[np.unique(world.faces[ids])] if ids.size else np.zeros((1, 3))
    points = casters if bounds_world is None else np.asarray(bounds_world, dtype=np.float64)
    if points.size == 0:
        points = casters
    rotation = look_at(np.zeros(3), direction, _any_up(direction))[:3, :3]
    lateral = points @ rotation[:2].T
    lo, hi = lateral.min(axis=0), lateral.max(axis=0)
    centre = 0.5 * (lo + hi)
    half = max(0.5 * float((hi - lo).max()), 1e-9) * (1.0 + 2.0 / resolution)
    along = -(np.concatenate([casters, points]) @ rotation[2])
    span = max(float(along.max() - along.min()), 1e-9)
    start = float(along.min()) - 0.01 * span
    eye = rotation.T @ np.array([centre[0], centre[1], -start])
    view = np.eye(4)
    view[:3, :3] = rotation
    view[:3, 3] = -rotation @ eye
    near, far = 0.005 * span, 1.02 * span
    clip = np.zeros((4, 4))
    clip[0, 0] = clip[1, 1] = 1.0 / half
    clip[2, 2] = -1.0 / (far - near)
    clip[2, 3] = -near / (far - near)
    clip[3, 3] = 1.0
    return _frame("orthographic", view, clip, resolution, resolution, near, far)


def shadow_frames(
    world: WorldGeometry,
    light: Light,
    resolution: int,
    *,
    receivers_world: np.ndarray | None = None,
    receiver_faces: np.ndarray | None = None,
    margin_texels: int = 2,
) -> ShadowFrames:
    """The views ``shadows.build_shadow_map`` renders for ``light`` (same arguments), unrendered."""
    casters = caster_faces(world)
    if light.kind == "directional":
        view = _orthographic(world, np.asarray(light.direction), resolution, receivers_world, casters)
        return ShadowFrames("orthographic", (view,), None, np.eye(3), casters)
    position = np.asarray(light.position, dtype=np.float64)
    if light.kind == "spot" and light.cutoff < 89.0:
        axis = np.asarray(light.direction)
        tan_half = math.tan(math.radians(light.cutoff)) / (1.0 - 2.0 * margin_texels / resolution)
        view = _perspective(world, position, axis, _any_up(axis), tan_half, resolution, casters)
        return ShadowFrames("perspective", (view,), position, np.eye(3), casters)
    if light.kind not in ("point", "spot"):
        raise ValueError(f"shadow_frames: expected a directional, point or spot light, got {light.kind!r}")
    world_from_cube = np.eye(3) if light.normal is None else frame_about(light.normal)
    skip: tuple[int, ...] = () if light.normal is None else (5,)
    if receiver_faces is not None:
        unused = unreached_cube_faces(
            world, np.asarray(receiver_faces, np.int64), position, world_from_cube.T
        )
        skip = tuple(sorted(set(skip) | set(unused)))
    tan_half = 1.0 / (1.0 - 2.0 * margin_texels / resolution)
    p = world.p_world[np.unique(world.faces[casters])] if casters.size else np.zeros((1, 3))
    far = max(1.01 * float(np.abs(p - position).max()) * math.sqrt(3.0), 1e-9)
    views: list[ViewFrame | None] = []
    for index, (forward, up) in enumerate(CUBE_FACES):
        if index in skip:
            views.append(None)
            continue
        views.append(
            _perspective(
                world,
                position,
                world_from_cube @ forward,
                world_from_cube @ up,
                tan_half,
                resolution,
                casters,
                near=_NEAR_FRACTION * far,
                far=far,
            )
        )
    return ShadowFrames("cube", tuple(views), position, world_from_cube.T, casters)


def shadowing_frames(
    world: WorldGeometry, lights: tuple[Light, ...], settings: RenderSettings, visible_faces: np.ndarray
) -> tuple[ShadowFrames, ...]:
    """The frames of every map ``shadows.build_shadowing`` builds with ``shadows = "map"`` for the
    same world, lights, settings and visible faces (one :class:`ShadowFrames` per light)."""
    faces = np.asarray(visible_faces, dtype=np.int64)
    vertices = np.unique(world.faces[faces]) if faces.size else np.zeros(0, np.int64)
    receivers = world.p_world[vertices] if vertices.size else None
    margin = settings.shadow_pcf // 2 + 2
    return tuple(
        shadow_frames(
            world,
            light,
            settings.shadow_map_resolution,
            receivers_world=receivers,
            receiver_faces=faces,
            margin_texels=margin,
        )
        for light in lights
    )
