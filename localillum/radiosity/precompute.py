"""The radiosity precomputation of a scene, and its cache keyed by content.

:func:`precompute` runs the jobs in order: world triangles -> patches -> direct light of the point,
spot and directional lights (first shot) -> hemicube form factors and the solver -> vertex values
and light maps. The result (:class:`Baked`) depends on the scene's geometry, materials and lights
and on the settings listed in ``SOLUTION_SETTINGS``, not on the camera: the cache key is
:func:`localillum.hashing.stable_hash` of the scene's content without its camera and study table
(mesh files by their bytes) and of those settings. Cached solutions are ``.npz`` files written
atomically under ``<cache_dir>/radiosity/``.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..database import WorldGeometry, build_world
from ..frozen import lock_arrays
from ..hashing import stable_hash
from ..imageio import atomic_write
from ..scene import Scene
from ..settings import RenderSettings
from .direct import direct_irradiance
from .formfactors import HemicubeRows
from .patches import Patches, build_patches
from .solver import Solution, solve
from .storage import LightMaps, VertexRadiance, light_maps, vertex_radiance

__all__ = ["SOLUTION_SETTINGS", "Baked", "load_or_precompute", "precompute", "solution_key"]

#: The render settings a radiosity solution depends on (the rest only change the display).
SOLUTION_SETTINGS = (
    "tessellation",
    "normals",
    "shadow_map_resolution",
    "shadow_bias_constant",
    "shadow_bias_slope",
    "shadow_pcf",
    "radiosity_patches",
    "radiosity_max_edge",
    "hemicube_resolution",
    "radiosity_solver",
    "radiosity_tolerance",
    "radiosity_max_iterations",
    "lightmap_resolution",
)
# Bump when the stored arrays or their meaning change: old cache entries are then ignored.
_FORMAT = 1


@dataclass(frozen=True, eq=False)
class Baked:
    """A scene's radiosity, ready for display.

    patches: the patch mesh. world: the world triangles it was cut from (the light maps' mesh).
    reflected: (P, 3) float64 reflected radiance per patch [W m^-2 sr^-1]. vertex: vertex values
    on the patch mesh. lightmap: light maps on ``world``. key: the cache key.
    stats: iterations, converged, energy error, input/absorbed/escaped/unshot power, history (the
    convergence measure after each shot or sweep, ``Solution.history``), seconds per
    job (patches, direct, solve, storage; "hemicubes" inside "solve"), hemicube count.
    """

    patches: Patches
    world: WorldGeometry
    reflected: np.ndarray
    vertex: VertexRadiance
    lightmap: LightMaps
    key: str
    stats: dict[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)


def _scene_geometry_hash(scene: Scene) -> str:
    # The radiosity does not depend on the camera or on the report's study table.
    content = {k: v for k, v in scene.content().items() if k not in ("camera", "study")}
    return stable_hash(content)


def solution_key(scene: Scene, settings: RenderSettings) -> str:
    """Cache key of the radiosity of ``scene`` under ``settings`` (module docstring)."""
    chosen = {name: getattr(settings, name) for name in SOLUTION_SETTINGS}
    payload = {"format": _FORMAT, "scene": _scene_geometry_hash(scene), "settings": chosen}
    return stable_hash(payload)


def precompute(scene: Scene, settings: RenderSettings, *, world: WorldGeometry | None = None) -> Baked:
    """Compute the radiosity of ``scene`` (module docstring); no cache."""
    clock: dict[str, float] = {}
    start = time.perf_counter()
    world = world if world is not None else build_world(scene, settings)
    patches = build_patches(world, max_edge=settings.radiosity_max_edge, patches=settings.radiosity_patches)
    clock["patches"] = time.perf_counter() - start
    mark = time.perf_counter()
    # The scene's own point, spot and directional lights; area lights are emitting patches (their
    # point-sample expansion, ``lights.expand_lights``, is for the local model only).
    lights = tuple(light for light in scene.lights if light.kind in ("point", "spot", "directional"))
    direct = direct_irradiance(patches, world, lights, settings, shadows=True)
    clock["direct"] = time.perf_counter() - mark
    mark = time.perf_counter()
    rows = HemicubeRows(patches, world, settings.hemicube_resolution)
    solution = solve(
        patches,
        rows,
        direct,
        solver=settings.radiosity_solver,
        tolerance=settings.radiosity_tolerance,
        max_iterations=settings.radiosity_max_iterations,
    )
    clock["solve"] = time.perf_counter() - mark
    clock["hemicubes"] = rows.seconds
    mark = time.perf_counter()
    vertex = vertex_radiance(patches, solution.reflected)
    maps = light_maps(patches, vertex, world.triangle_count, settings.lightmap_resolution)
    clock["storage"] = time.perf_counter() - mark
    clock["total"] = time.perf_counter() - start
    return Baked(
        patches,
        world,
        solution.reflected,
        vertex,
        maps,
        solution_key(scene, settings),
        _stats(solution, rows.renders, clock),
    )


def _stats(solution: Solution, hemicubes: int, clock: dict[str, float]) -> dict[str, Any]:
    return {
        "solver": solution.solver,
        "iterations": solution.iterations,
        "converged": solution.converged,
        "final_fraction": float(solution.history[-1]) if solution.iterations else 0.0,
        "energy_error": solution.energy_error,
        "hemicubes": hemicubes,
        "input_power": solution.input_power.tolist(),
        "absorbed_power": solution.absorbed_power.tolist(),
        "escaped_power": solution.escaped_power.tolist(),
        "unshot_power": solution.unshot_power.tolist(),
        "history": solution.history.tolist(),
        "seconds": dict(clock),
    }


def load_or_precompute(
    scene: Scene,
    settings: RenderSettings,
    cache_dir: str | Path | None,
    *,
    world: WorldGeometry | None = None,
) -> Baked:
    """The cached radiosity for (scene, settings) under ``cache_dir`` (None: no cache), computed and
    stored on a miss. The patches are rebuilt from the scene on a hit (cheap and deterministic);
    only the solved radiance is stored, with its key and statistics."""
    if cache_dir is None:
        return precompute(scene, settings, world=world)
    key = solution_key(scene, settings)
    folder = Path(cache_dir) / "radiosity"
    path = folder / f"{key}.npz"
    if path.is_file():
        with np.load(path, allow_pickle=False) as stored:
            reflected = np.array(stored["reflected"])
            stats = json.loads(str(stored["stats"]))
        world = world if world is not None else build_world(scene, settings)
        patches = build_patches(
            world, max_edge=settings.radiosity_max_edge, patches=settings.radiosity_patches
        )
        if reflected.shape == (patches.count, 3):
            vertex = vertex_radiance(patches, reflected)
            maps = light_maps(patches, vertex, world.triangle_count, settings.lightmap_resolution)
            return Baked(patches, world, reflected, vertex, maps, key, dict(stats, cache_hit=True))
    baked = precompute(scene, settings, world=world)
    folder.mkdir(parents=True, exist_ok=True)

    def write(tmp: str) -> None:
        with open(tmp, "wb") as handle:
            np.savez(handle, reflected=baked.reflected, stats=np.array(json.dumps(baked.stats)))

    atomic_write(path, write)
    return baked
