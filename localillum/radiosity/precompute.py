"""The radiosity precomputation of a scene, and its cache keyed by content.

:func:`precompute` runs the jobs in order: the radiosity world (``patches.radiosity_world``) ->
the uniform mesh -> refinement rounds (``refinement``: a quick solve, with hemicubes and light
views at half resolution and a tenfold tolerance, then the patches of largest error estimate cut)
-> the first shot of the point, spot and directional lights from the lights (``direct``) ->
hemicube form factors and the solver -> vertex values and light maps on the display world (the
camera image's triangles, ``storage.display_map``). The result (:class:`Baked`) depends on the
scene's geometry, materials and lights and on the settings listed in ``SOLUTION_SETTINGS``, not on
the camera: the cache key is :func:`localillum.hashing.stable_hash` of the scene's content without
its camera and study table (mesh files by their bytes), of those settings and of the solver's
format version ``FORMAT`` (bumped whenever a change of the method changes the results, so that a
stale solution is never reused). Cached solutions are ``.npz`` files written atomically under
``<cache_dir>/radiosity/``, with the patch mesh (parents and corner barycentrics: the refined
mesh depends on the intermediate solves, so it is stored, not rebuilt).
"""

from __future__ import annotations

import json
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..database import WorldGeometry, build_world
from ..frozen import lock_arrays
from ..hashing import stable_hash
from ..imageio import atomic_write
from ..scene import Light, Scene
from ..settings import RenderSettings
from .direct import direct_light
from .formfactors import HemicubeRows
from .patches import EMITTER_SHARE, Patches, build_patches, patches_from, radiosity_world
from .reciprocity import ReciprocalRows
from .refinement import refine, rounds
from .solver import MAX_MATRIX_PATCHES, Solution, solve
from .storage import DisplayMap, LightMaps, VertexRadiance, display_map, light_maps, vertex_radiance

__all__ = ["FORMAT", "SOLUTION_SETTINGS", "Baked", "load_or_precompute", "precompute", "solution_key"]

#: The render settings a radiosity solution depends on (the rest only change the display).
SOLUTION_SETTINGS = (
    "tessellation",
    "normals",
    "shadow_map_resolution",
    "radiosity_patches",
    "radiosity_max_edge",
    "radiosity_refinement",
    "radiosity_emitter_ratio",
    "hemicube_resolution",
    "radiosity_solver",
    "radiosity_tolerance",
    "radiosity_max_iterations",
    "lightmap_resolution",
)
#: The solver's format version: bump it when the stored arrays, their meaning or the method's
#: results change; old cache entries are then ignored. 2: meshing by error (radiosity world,
#: emitters by distance, refinement), the lights' first shot from the lights, exact hemicube cells.
FORMAT = 2


@dataclass(frozen=True, eq=False)
class Baked:
    """A scene's radiosity, ready for display.

    patches: the patch mesh (cut from the radiosity world, ``patches.radiosity_world``). world: the
    display world (the camera image's triangles, the light maps' mesh). reflected: (P, 3) float64
    reflected radiance per patch [W m^-2 sr^-1]. vertex: vertex values on the patch mesh.
    lightmap: light maps on ``world``. key: the cache key.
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
    payload = {"format": FORMAT, "scene": _scene_geometry_hash(scene), "settings": chosen}
    return stable_hash(payload)


_COARSE_MAX_ITERATIONS = 100000


def _lights(scene: Scene) -> tuple[Light, ...]:
    # The scene's own point, spot and directional lights; area lights are emitting patches (their
    # point-sample expansion, ``lights.expand_lights``, is for the local model only).
    return tuple(light for light in scene.lights if light.kind in ("point", "spot", "directional"))


def _solve(
    patches: Patches, source: WorldGeometry, lights: tuple[Light, ...], settings: RenderSettings, coarse: bool
) -> tuple[Solution, HemicubeRows | ReciprocalRows, float]:
    """The first shot and the solve on ``patches`` (coarse: a refinement round's quick solve);
    also the seconds of the first shot."""
    start = time.perf_counter()
    light_resolution = max(16, settings.shadow_map_resolution // (2 if coarse else 1))
    hemicube = (
        max(4, (settings.hemicube_resolution // 2) // 2 * 2) if coarse else settings.hemicube_resolution
    )
    direct = direct_light(patches, source, lights, light_resolution)
    seconds = time.perf_counter() - start
    hemicubes = HemicubeRows(patches, source, hemicube)
    # Reciprocal rows need the full matrix; above its size the shots use the raw rows.
    rows = ReciprocalRows(hemicubes) if patches.count <= MAX_MATRIX_PATCHES else hemicubes
    tolerance = min(0.5, 10.0 * settings.radiosity_tolerance) if coarse else settings.radiosity_tolerance
    solution = solve(
        patches,
        rows,
        direct,
        solver=settings.radiosity_solver,
        tolerance=tolerance,
        # The rounds' quick solves run to their tolerance whatever the final solve's cap (the
        # refined mesh must not depend on it: the ladder of capped solves shares one mesh).
        max_iterations=_COARSE_MAX_ITERATIONS if coarse else settings.radiosity_max_iterations,
    )
    return solution, rows, seconds


def mesh(scene: Scene, settings: RenderSettings, source: WorldGeometry) -> tuple[Patches, int]:
    """The refined patch mesh of ``scene`` (module docstring) and the hemicubes its rounds drew."""
    target = settings.radiosity_patches
    cap = int(EMITTER_SHARE * target)
    ratio = settings.radiosity_emitter_ratio
    if settings.radiosity_max_edge > 0:
        return build_patches(
            source, max_edge=settings.radiosity_max_edge, emitter_ratio=ratio, emitter_cap=cap
        ), 0
    initial, steps = rounds(target, settings.radiosity_refinement)
    patches = build_patches(source, patches=initial, emitter_ratio=ratio, emitter_cap=cap)
    lights = _lights(scene)
    hemicubes = 0
    for splits in steps:
        if patches.count == 0:
            break
        solution, rows, _ = _solve(patches, source, lights, settings, coarse=True)
        hemicubes += rows.renders
        patches = refine(patches, source, solution.reflected, splits)
    return patches, hemicubes


def precompute(scene: Scene, settings: RenderSettings, *, world: WorldGeometry | None = None) -> Baked:
    """Compute the radiosity of ``scene`` (module docstring); no cache. world: the display world
    (``build_world(scene, settings)``) when already built."""
    clock: dict[str, float] = {}
    start = time.perf_counter()
    world = world if world is not None else build_world(scene, settings)
    source = radiosity_world(scene, settings)
    patches, coarse_hemicubes = mesh(scene, settings, source)
    clock["patches"] = time.perf_counter() - start
    mark = time.perf_counter()
    solution, rows, clock["direct"] = _solve(patches, source, _lights(scene), settings, coarse=False)
    clock["solve"] = time.perf_counter() - mark - clock["direct"]
    clock["hemicubes"] = rows.seconds
    mark = time.perf_counter()
    vertex, maps = _storage(patches, source, world, solution.reflected, settings)
    clock["storage"] = time.perf_counter() - mark
    clock["total"] = time.perf_counter() - start
    stats = _stats(solution, rows.renders, clock)
    stats["refinement_hemicubes"] = coarse_hemicubes
    return Baked(patches, world, solution.reflected, vertex, maps, solution_key(scene, settings), stats)


def _storage(
    patches: Patches,
    source: WorldGeometry,
    world: WorldGeometry,
    reflected: np.ndarray,
    settings: RenderSettings,
) -> tuple[VertexRadiance, LightMaps]:
    vertex = vertex_radiance(patches, reflected, source)
    mapping: DisplayMap = display_map(world, source)
    return vertex, light_maps(patches, vertex, mapping, settings.lightmap_resolution)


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


def _read_solution(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, Any]] | None:
    """(reflected, parent, bary, stats) of a stored solution, or None when the file is not one
    this module wrote: truncated, not a zip, a missing array, stats that are not JSON, or object
    arrays (never unpickled: a cache folder may be shared). The caller recomputes and replaces it."""
    try:
        with np.load(path, allow_pickle=False) as stored:
            reflected = np.array(stored["reflected"])
            parent = np.array(stored["parent"])
            bary = np.array(stored["bary"])
            stats = json.loads(str(stored["stats"]))
    except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile):
        return None
    return (reflected, parent, bary, stats) if isinstance(stats, dict) else None


def load_or_precompute(
    scene: Scene,
    settings: RenderSettings,
    cache_dir: str | Path | None,
    *,
    world: WorldGeometry | None = None,
) -> Baked:
    """The cached radiosity for (scene, settings) under ``cache_dir`` (None: no cache), computed and
    stored on a miss. A hit rebuilds the patches from the stored mesh (parents and corner
    barycentrics) and the vertex values and light maps from the stored radiance."""
    if cache_dir is None:
        return precompute(scene, settings, world=world)
    key = solution_key(scene, settings)
    folder = Path(cache_dir) / "radiosity"
    path = folder / f"{key}.npz"
    stored = _read_solution(path) if path.is_file() else None
    if stored is not None:
        reflected, parent, bary, stats = stored
        world = world if world is not None else build_world(scene, settings)
        source = radiosity_world(scene, settings)
        if parent.size == 0 or int(parent.max()) < source.triangle_count:
            patches = patches_from(source, parent, bary)
            if reflected.shape == (patches.count, 3):
                vertex, maps = _storage(patches, source, world, reflected, settings)
                return Baked(patches, world, reflected, vertex, maps, key, dict(stats, cache_hit=True))
    baked = precompute(scene, settings, world=world)
    folder.mkdir(parents=True, exist_ok=True)

    def write(tmp: str) -> None:
        with open(tmp, "wb") as handle:
            np.savez(
                handle,
                reflected=baked.reflected,
                parent=np.asarray(baked.patches.parent),
                bary=np.asarray(baked.patches.bary),
                stats=np.array(json.dumps(baked.stats)),
            )

    atomic_write(path, write)
    return baked
