"""The first shot of the point, spot and directional lights: their power on every patch, from the light.

Area lights are emitting patches and shoot through the hemicubes like any patch; the other lights
are points or directions, which a hemicube cannot see, so they shoot first, here, and they shoot
the way a patch does: from the light. The patch mesh is rendered from the light
(``localillum.lightview``: the six 90-degree faces of a cube map for a point light or a wide spot,
the frustum around the cone of a spot light, an orthographic view for a directional light), at
``shadow_map_resolution`` cells per side, cracks closed (``formfactors.fill_cracks``). Each cell
carries the power the light sends through it, and the patch its centre ray meets first receives
all of it:

    point, spot:  Phi_cell = pi L(p) r^2 Omega_cell,   directional:  Phi_cell = pi L(p) a_cell

with Omega_cell the cell's exact solid angle [sr] (the corner formula of a rectangle on the plane
at unit depth), a_cell its area across the beam [scene units^2], r the distance to the hit point p,
and L(p) the rasterizer's own illumination model at p (``illumination.illuminate``: attenuation,
spot falloff, exactly as the camera image computes them) with k_d = 1, k_s = 0, no ambient and
the normal turned to the light (n.l = 1): L = I_p f_att(r) falloff. For the physical light
(f_att = 1/r^2) a cell carries pi I_p falloff Omega_cell = I falloff Omega_cell, whatever it hits,
so a patch receives I Omega_patch (its solid angle seen from the light, visible part only): the
closed form of a point light on a polygon, up to the cells' aliasing at the patch's outline, and
the cells' powers sum to the light's emitted power 4 pi I exactly. Visibility is the cells' own:
a patch behind another receives nothing through the cells the other covers (no shadow-map bias,
no filter).

Books (:class:`DirectLight`): ``emitted`` is what the lights send through all their cells (cells
that hit nothing at the physical rate I falloff Omega_cell, since no distance is defined there);
it is exactly ``received + back + escaped``: received on front sides, absorbed by the back sides
of one-sided patches (black behind, as in Mitsuba), escaped (no patch in the cell).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..database import MaterialTable, WorldGeometry
from ..frozen import lock_arrays
from ..illumination import illuminate
from ..lightview import LightView, cube_views, orthographic_view, perspective_view
from ..scene import Light
from .formfactors import fill_cracks
from .patches import Patches, patch_world

__all__ = ["DirectLight", "cell_solid_angles", "direct_light"]

_KINDS = ("point", "spot", "directional")


@dataclass(frozen=True, eq=False)
class DirectLight:
    """The first shot of the point, spot and directional lights on P patches.

    irradiance: (P, 3) float64 H [W m^-2] on the front of each patch (power received / area).
    emitted, received, back, escaped: (3,) float64 [W] (module docstring); emitted = received +
        back + escaped to rounding.
    """

    irradiance: np.ndarray
    emitted: np.ndarray
    received: np.ndarray
    back: np.ndarray
    escaped: np.ndarray

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)

    @staticmethod
    def none(count: int) -> DirectLight:
        zero = np.zeros(3)
        return DirectLight(np.zeros((count, 3)), zero, zero, zero, zero)


def _unit_diffuse() -> MaterialTable:
    one = np.ones((1, 3))
    zero = np.zeros((1, 3))
    return MaterialTable(
        ("<irradiance / pi>",),
        zero,
        one,
        zero,
        np.ones(1),
        np.zeros(1, bool),
        np.zeros(1, bool),
        np.zeros(1, bool),
    )


def _corner_solid_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solid angle [sr] of the rectangle [0, a] x [0, b] on the plane at unit distance (signed)."""
    angle: np.ndarray = np.arctan(a * b / np.sqrt(1.0 + a * a + b * b))
    return angle


def cell_solid_angles(view: LightView) -> np.ndarray:
    """(H, W) float64 exact solid angles [sr] of the cells of a perspective ``view``."""
    sx, sy = view.clip_from_view[0, 0], view.clip_from_view[1, 1]
    x = (2.0 * np.arange(view.width + 1) / view.width - 1.0) / sx  # tan coordinates of the cell edges
    y = (1.0 - 2.0 * np.arange(view.height + 1) / view.height) / sy
    corner = _corner_solid_angle(x[None, :], y[:, None])  # (H + 1, W + 1)
    omega: np.ndarray = np.abs(corner[1:, 1:] - corner[1:, :-1] - corner[:-1, 1:] + corner[:-1, :-1])
    return omega


def _turn() -> np.ndarray:
    """(3, 3) float64 a fixed rotation by 0.5 rad about (1, 2, 3) / sqrt(14) (Rodrigues): light
    views turned off the world axes, so that their cell rows do not line up with the edges of
    axis-aligned geometry (whole rows of cell centres on one edge would all go to one side)."""
    axis = np.array([1.0, 2.0, 3.0]) / math.sqrt(14.0)
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    turn: np.ndarray = np.eye(3) + math.sin(0.5) * k + (1.0 - math.cos(0.5)) * (k @ k)
    return turn


def _up(turn: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """A turned world axis far from parallel to ``axis``."""
    up: np.ndarray = turn @ np.array([0.0, 1.0, 0.0])
    if abs(float(up @ axis)) > 0.9 * float(np.linalg.norm(axis)):
        up = turn @ np.array([0.0, 0.0, 1.0])
    return up


def _views(mesh: WorldGeometry, light: Light, resolution: int, bounds: np.ndarray) -> list[LightView]:
    turn = _turn()
    if light.kind == "directional":
        assert light.direction is not None, "a directional light has a direction"
        direction = np.asarray(light.direction, dtype=np.float64)
        return [orthographic_view(mesh, direction, resolution, bounds_world=bounds, up=_up(turn, direction))]
    assert light.position is not None, "a point or spot light has a position"
    if light.kind == "spot" and light.cutoff < 89.0:
        assert light.direction is not None, "a spot light has an axis"
        axis = np.asarray(light.direction, dtype=np.float64)
        # The square frustum around the cone (no margin: a cell outside the cone carries nothing).
        tan_half = math.tan(math.radians(light.cutoff))
        return [perspective_view(mesh, light.position, axis, _up(turn, axis), tan_half, resolution)]
    views = cube_views(mesh, light.position, resolution, margin_texels=0, rotation=turn)
    return [view for view in views if view is not None]


def _model(light: Light, p: np.ndarray) -> np.ndarray:
    """(N, 3) L = I_p f_att falloff at points p (N, 3): the illumination model with k_d = 1 and
    the normal turned to the light."""
    if light.kind == "directional":
        assert light.direction is not None
        n = np.broadcast_to(-np.asarray(light.direction), p.shape)
    else:
        assert light.position is not None
        to_light = np.asarray(light.position) - p
        n = to_light / np.maximum(np.linalg.norm(to_light, axis=1, keepdims=True), 1e-300)
    material = np.zeros(p.shape[0], dtype=np.int64)
    radiance: np.ndarray = illuminate(
        p,
        np.ascontiguousarray(n),
        None,
        material,
        _unit_diffuse(),
        (light,),
        np.zeros(3),
        v_constant=np.array([0.0, 0.0, 1.0]),  # no specular term: any unit vector will do
    )
    return radiance


def _shoot(
    light: Light, view: LightView, normals: np.ndarray, count: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(P, 3) power on front sides, (3,) on back sides, (3,) escaped, of one view of one light."""
    ids = fill_cracks(view.face).ravel()
    rows, cols = np.divmod(np.arange(ids.size), view.width)
    origin, direction = view.texel_rays(np.stack([cols + 0.5, rows + 0.5], axis=1))
    hit = ids >= 0
    depth = np.where(hit, view.depth.ravel(), 1.0)
    if view.projection == "perspective":
        omega = cell_solid_angles(view).ravel()
        unit = direction / np.linalg.norm(direction, axis=1, keepdims=True)
        # Empty cells (and cells whose crack was filled, depth inf) at unit distance.
        finite = np.isfinite(depth)
        distance = np.where(finite, depth * np.linalg.norm(direction, axis=1), 1.0)
        p = origin + unit * distance[:, None]
        weight = omega * distance**2
        physical = dataclasses.replace(
            light, attenuation=(0.0, 0.0, 1.0), clamp=False, attenuation_power=None
        )
        power = np.pi * weight[:, None] * np.where((hit & finite)[:, None], _model(light, p), 0.0)
        free = ~(hit & finite)
        power[free] = np.pi * weight[free, None] * _model(physical, p[free])
    else:
        cell = (2.0 / (view.clip_from_view[0, 0] * view.width)) ** 2
        p = origin + direction * np.where(np.isfinite(depth), depth, 1.0)[:, None]
        power = np.pi * cell * _model(light, p)
    front = np.zeros(ids.size, dtype=bool)
    front[hit] = np.einsum("kc,kc->k", direction[hit], normals[ids[hit]]) < 0.0
    received = np.zeros((count, 3))
    for c in range(3):
        received[:, c] = np.bincount(ids[front], weights=power[front, c], minlength=count)
    back = power[hit & ~front].sum(axis=0)
    escaped = power[~hit].sum(axis=0)
    return received, back, escaped


def direct_light(
    patches: Patches, world: WorldGeometry, lights: tuple[Light, ...], resolution: int
) -> DirectLight:
    """The first shot of ``lights`` (point, spot, directional; others are skipped: area lights are
    patches, ambient light is not transported) on ``patches`` (module docstring), with
    ``resolution`` cells per side of each light view."""
    count = patches.count
    kinds = [light for light in lights if light.kind in _KINDS]
    if count == 0 or not kinds:
        return DirectLight.none(count)
    mesh = patch_world(patches, world)
    normals = np.asarray(patches.normal_world)
    bounds = np.asarray(patches.p_world)
    received = np.zeros((count, 3))
    back = np.zeros(3)
    escaped = np.zeros(3)
    for light in kinds:
        for view in _views(mesh, light, resolution, bounds):
            r, b, e = _shoot(light, view, normals, count)
            received += r
            back += b
            escaped += e
    area = np.asarray(patches.area)
    irradiance = received / np.where(area > 0, area, 1.0)[:, None]
    total = received.sum(axis=0)
    return DirectLight(irradiance, total + back + escaped, total, back, escaped)
