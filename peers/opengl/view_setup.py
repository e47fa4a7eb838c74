"""What one camera view of a GL frame draws, decided on the NumPy side (no GL here).

A *view* is one camera looking at one world: the scene's camera, or one face of a mirror's cube
environment map (``environment_pass``). :func:`prepare_view` gathers, for one view, the arrays
``localillum.render`` would use: the world (precomputed static lighting's, the radiosity patch
mesh or light-map mesh, or ``build_world``), the expanded lights, the sample layout, the shadow
inputs (``inputs``), and the per-vertex tables (``tables``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from localillum.database import WorldGeometry, build_world, face_normals
from localillum.lights import expand_lights
from localillum.radiosity.patches import patch_world
from localillum.radiosity.precompute import Baked, precompute, solution_key
from localillum.scene import Camera, Light, Scene
from localillum.settings import RenderSettings
from localillum.static_lighting import StaticLighting

from .inputs import FrameLayout, ShadowInputs, frame_layout, shadow_inputs
from .tables import Layout, hi_lo, layout, vertex_table

__all__ = ["PRECISE_SHININESS", "ViewSetup", "needs_precision", "prepare_view", "resolve_world"]

#: Phong materials with a larger exponent take the double-precision path (``shading_glsl``).
PRECISE_SHININESS = 100.0


def needs_precision(settings: RenderSettings, k_s: np.ndarray, shininess: float) -> bool:
    """Whether a material is shaded on the double-precision path."""
    return settings.shading == "phong" and bool(np.any(k_s)) and float(shininess) > PRECISE_SHININESS


@dataclass(frozen=True, eq=False)
class ViewSetup:
    """One view's inputs.

    world: the mesh drawn (with k_d = k_a = 0 under radiosity). ambient: (3,) I_a (0 under
    radiosity). lights: expanded lights. frames: the sample layout. shadow: shadow inputs.
    vertex_tables: one (V stride, 4) float32 table per sample frame (they differ only in
    Gouraud's owner normals). table_layout: their layout. lightmap: (F, R, R, 3) texels or None.
    env_layers: mirror shape -> first layer of its cube map in the environment texture.
    mirrors: whether mirror materials add their environment term in this view.
    """

    scene: Scene
    settings: RenderSettings
    camera: Camera
    world: WorldGeometry
    ambient: np.ndarray
    lights: tuple[Light, ...]
    frames: FrameLayout
    shadow: ShadowInputs
    static: StaticLighting | None
    indirect: str
    vertex_tables: tuple[np.ndarray, ...]
    table_layout: Layout
    lightmap: np.ndarray | None
    lightmap_resolution: int
    env_layers: dict[int, int]
    mirrors: bool


def resolve_world(
    scene: Scene,
    settings: RenderSettings,
    world: WorldGeometry | None,
    static: StaticLighting | None,
    radiosity: Baked | None,
) -> tuple[WorldGeometry, Baked | None]:
    """As ``render._precomputed_world``: the world drawn and the radiosity solution shown."""
    if static is not None:
        static.check(scene, settings)
        if world is not None and world is not static.world:
            raise ValueError("render_opengl: pass either world or static (which carries its world), not both")
        world = static.world
    if settings.indirect == "none":
        return (world if world is not None else build_world(scene, settings)), None
    if static is not None:
        raise ValueError(
            "render_opengl: static lighting and radiosity both replace the diffuse term; pass one of them"
        )
    if radiosity is None:
        radiosity = precompute(scene, settings, world=world)
    elif radiosity.key != solution_key(scene, settings):
        raise ValueError(
            "render_opengl: the radiosity solution was computed for another scene or other solver settings"
        )
    if settings.indirect == "lightmap":
        return radiosity.world, radiosity
    return patch_world(radiosity.patches, radiosity.world), radiosity


def prepare_view(
    scene: Scene,
    settings: RenderSettings,
    camera: Camera,
    world: WorldGeometry,
    static: StaticLighting | None,
    radiosity: Baked | None,
    env_layers: dict[int, int],
) -> ViewSetup:
    """The NumPy-side inputs of one view (see the module docstring)."""
    lights = expand_lights(scene, settings)
    ambient = np.asarray(scene.ambient, dtype=np.float64)
    if radiosity is not None:
        materials = replace(
            world.materials, k_d=np.zeros_like(world.materials.k_d), k_a=np.zeros_like(world.materials.k_a)
        )
        world = replace(world, materials=materials)
        ambient = np.zeros(3)
    layout_frames = frame_layout(settings, camera.width, camera.height)
    stored = static is not None and static.visibility is not None
    # Under radiosity the lights add only their specular term: with k_s = 0 on every material no
    # shadow can change a pixel, so no shadow pass is drawn (the NumPy image is the same).
    idle = radiosity is not None and not np.any(world.materials.k_s)
    shadow = shadow_inputs(camera, settings, world, lights, layout_frames, static is not None or idle)
    vertex_vis = shadow.vertex_visible if shadow.vertex_visible is not None else None
    if stored and static is not None:
        vertex_vis = static.visibility
    owners = shadow.owners
    materials = world.materials
    precise = any(
        needs_precision(settings, materials.k_s[m], materials.shininess[m])
        for m in range(len(materials.names))
    )
    table_layout = layout(
        len(lights),
        vertex_vis is not None,
        static is not None,
        radiosity is not None and settings.indirect == "vertex",
        owners is not None,
        precise,
    )
    count = world.p_world.shape[0]
    entries: dict[str, np.ndarray] = {}
    if vertex_vis is not None:
        entries["vis"] = np.asarray(vertex_vis)
    if static is not None:
        entries["static_front"] = np.asarray(static.front)
        entries["static_back"] = np.asarray(static.back if static.back is not None else static.front)
    if radiosity is not None and settings.indirect == "vertex":
        entries["radiosity"] = np.asarray(radiosity.vertex.values)
    if precise:
        entries["pos_hi"], entries["pos_lo"] = hi_lo(world.p_world)
        entries["nrm_hi"], entries["nrm_lo"] = hi_lo(world.n_world)
    tables = []
    if owners is None:
        tables.append(vertex_table(count, table_layout, entries))
    else:
        n_face, _ = face_normals(world.p_world, world.faces)
        for owner in owners:
            normals = np.where((owner >= 0)[:, None], n_face[np.maximum(owner, 0)], 0.0)
            tables.append(vertex_table(count, table_layout, {**entries, "owner": normals}))
    lightmap = None
    resolution = 1
    if radiosity is not None and settings.indirect == "lightmap":
        lightmap = np.asarray(radiosity.lightmap.texels)
        resolution = int(radiosity.lightmap.resolution)
    return ViewSetup(
        scene,
        settings,
        camera,
        world,
        ambient,
        lights,
        layout_frames,
        shadow,
        static,
        settings.indirect if radiosity is not None else "none",
        tuple(tables),
        table_layout,
        lightmap,
        resolution,
        dict(env_layers),
        bool(env_layers),
    )
