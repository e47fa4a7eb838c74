"""The scene file: TOML read into the validated model of :mod:`localillum.scene`.

Everything is validated on load; a bad file raises :class:`~localillum.scene.SceneError` naming the
file, the key path (``shapes[2].radius``) and what was expected (with the closest valid key for a
misspelt one). The units of every key are those of the model (:mod:`localillum.scene`).

The optional ``[environment]`` table is the scene's light at infinity (:class:`~localillum.scene.Environment`):
``map`` (an OpenEXR lat-long map of linear RGB radiance, relative to the scene file; read with the
project's own reader, never copied), ``scale`` (default 1), ``transform`` (operations as for
shapes, composing a rotation: the map's ``to_world``) and ``visible`` (default true: the camera
sees the map where it sees no surface, so ``background`` may not be set as well).

The optional ``[study]`` table says how the report studies the scene; the renderer ignores it. It
is kept, checked only to be a table, as :attr:`Scene.study_table` and validated by
``comparison.study.table``.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from .latlong import MapError, read_map
from .meshio import MeshError, read_mesh
from .polygons import PolygonError, triangulate_polygons
from .scene import (
    LIGHTING_MODES,
    Camera,
    DepthCue,
    Environment,
    Light,
    Material,
    Scene,
    SceneError,
    Shape,
    thaw_table,
)
from .tables import TableReader
from .transforms import transform_from_ops

__all__ = [
    "FOV_AXES",
    "LIGHT_KINDS",
    "MAX_IMAGE_SIZE",
    "NORMALIZATIONS",
    "SHAPE_KINDS",
    "SPECULAR_MODELS",
    "SPOT_FALLOFFS",
    "load_scene",
    "parse_scene",
    "scene_table",
]

SHAPE_KINDS = ("sphere", "rectangle", "box", "disk", "cylinder", "mesh")
LIGHT_KINDS = ("ambient", "directional", "point", "spot", "area")
FOV_AXES = ("x", "y", "smaller", "larger")
SPECULAR_MODELS = ("phong", "blinn")
NORMALIZATIONS = ("classic", "physical")
SPOT_FALLOFFS = ("warn", "linear")
#: Largest image side, in pixels (also the limit of the command line's --width/--height).
MAX_IMAGE_SIZE = 16384
#: Smallest near clip distance, relative to the far one: Mitsuba builds its projection in float32,
#: and below ~1e-7 far the near plane rounds into the far one (or to a denormal) and is refused.
MIN_NEAR_OVER_FAR = 1e-7
#: Largest light intensity or radiance: the physical side works in float32 and its variance image
#: holds the *square* of the radiance, so above ~1.8e19 the variance overflows float32 (3.4e38).
MAX_INTENSITY = 1e18


def load_scene(path: str | Path) -> Scene:
    """Load and validate a scene TOML file (UTF-8, an optional byte-order mark is skipped).

    Every problem with the file is a :class:`SceneError` naming it: missing, a directory,
    unreadable, not UTF-8, not TOML, nested too deeply, or any invalid key.
    """
    path = Path(path)
    source = str(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise SceneError(source, "<file>", "scene file not found") from None
    except IsADirectoryError:
        raise SceneError(source, "<file>", "is a directory; expected a scene .toml file") from None
    except OSError as error:
        raise SceneError(source, "<file>", f"cannot read the scene file: {error.strerror or error}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise SceneError(
            source,
            "<file>",
            f"expected UTF-8 text, got the byte {data[error.start]:#04x} at offset {error.start}",
        ) from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise SceneError(source, "<toml>", f"not valid TOML: {error}") from None
    except RecursionError:
        raise SceneError(source, "<toml>", "nested too deeply to be a scene file") from None
    try:
        return parse_scene(raw, source=source, base_dir=path.parent)
    except RecursionError:
        raise SceneError(source, "<toml>", "nested too deeply to be a scene file") from None


def parse_scene(raw: dict[str, Any], source: str = "<dict>", base_dir: str | Path = ".") -> Scene:
    """Validate a scene given as a dictionary (the parsed TOML)."""
    root = TableReader(source, "", raw)
    name = root.string("name", Path(source).stem if source != "<dict>" else "scene")
    description = root.string("description", "")
    background = root.vector("background", [0.0, 0.0, 0.0], allow_scalar=True, minimum=0.0)
    root.used.update({"camera", "materials", "shapes", "lights", "depth_cue", "study", "environment"})
    if "camera" not in raw:
        raise SceneError(source, "camera", "missing required table [camera]")
    camera = _parse_camera(source, raw["camera"])
    materials = _parse_materials(source, raw.get("materials", {}))
    shapes_raw = raw.get("shapes", [])
    if not isinstance(shapes_raw, list):
        raise SceneError(source, "shapes", "expected an array of tables [[shapes]]")
    shapes = tuple(
        _parse_shape(source, f"shapes[{i}]", item, materials, Path(base_dir))
        for i, item in enumerate(shapes_raw)
    )
    lights_raw = raw.get("lights", [])
    if not isinstance(lights_raw, list):
        raise SceneError(source, "lights", "expected an array of tables [[lights]]")
    lights = tuple(_parse_light(source, f"lights[{i}]", item) for i, item in enumerate(lights_raw))
    depth_cue = _parse_depth_cue(source, raw["depth_cue"]) if "depth_cue" in raw else None
    environment = (
        _parse_environment(source, raw["environment"], Path(base_dir)) if "environment" in raw else None
    )
    if environment is not None and environment.visible and np.any(background > 0):
        raise root.error(
            "background",
            "expected no background with a visible [environment] (the camera sees the map where it "
            "sees no surface); set environment.visible = false to see the background instead",
        )
    study_table = raw.get("study", {})
    if not isinstance(study_table, dict):
        raise SceneError(source, "study", "expected a table [study]")
    root.finish()
    return Scene(
        name=name,
        description=description,
        camera=camera,
        materials=materials,
        shapes=shapes,
        lights=lights,
        depth_cue=depth_cue,
        background=background,
        study_table=study_table,
        source=source,
        environment=environment,
    )


def _parse_environment(source: str, table: Any, base_dir: Path) -> Environment:
    r = TableReader(source, "environment", table)
    path = (base_dir / r.string("map", required=True)).resolve()
    try:
        texels, digest = read_map(path, MAX_INTENSITY)
    except MapError as error:
        raise r.error("map", str(error)) from None
    scale = r.number("scale", 1.0, minimum=0.0)
    matrix = transform_from_ops(r.get("transform", [], False), source, "environment.transform")
    visible = r.boolean("visible", True)
    r.finish()
    linear = matrix[:3, :3]
    if not np.allclose(linear.T @ linear, np.eye(3), rtol=0.0, atol=1e-6):
        singular = np.linalg.svd(linear, compute_uv=False)
        raise r.error(
            "transform",
            "expected a rotation (an environment at infinity has no scale or shear), got singular "
            f"values {', '.join(f'{v:.6g}' for v in singular)}",
        )
    if np.any(matrix[:3, 3] != 0.0):
        raise r.error("transform", "expected no translation: an environment at infinity has no position")
    if scale * float(texels.max()) > MAX_INTENSITY:
        raise r.error("scale", f"expected scale x the brightest texel <= {MAX_INTENSITY:g}, got {scale:g}")
    return Environment(str(path), digest, texels, scale, linear.copy(), visible)


def _parse_camera(source: str, table: Any) -> Camera:
    r = TableReader(source, "camera", table)
    origin = r.vector("origin", required=True)
    target = r.vector("target", required=True)
    up = r.vector("up", [0.0, 1.0, 0.0], nonzero=True)
    fov = r.number("fov", required=True, minimum=0.0, maximum=179.0, exclusive_minimum=True)
    fov_axis = r.string("fov_axis", "x", FOV_AXES)
    width = r.integer("width", 256, minimum=1, maximum=MAX_IMAGE_SIZE)
    height = r.integer("height", 256, minimum=1, maximum=MAX_IMAGE_SIZE)
    near = r.number("near", 0.01, minimum=0.0, exclusive_minimum=True)
    far = r.number("far", 1000.0, minimum=0.0, exclusive_minimum=True)
    r.finish()
    if far <= near:
        raise r.error("far", f"expected far > near ({near}), got {far}")
    if near < MIN_NEAR_OVER_FAR * far:
        raise r.error(
            "near",
            f"expected near >= {MIN_NEAR_OVER_FAR:g} * far ({MIN_NEAR_OVER_FAR * far:g}: "
            f"a float32 projection cannot separate the planes), got {near}",
        )
    forward = target - origin
    if np.linalg.norm(forward) == 0:
        raise r.error("target", "expected a target different from the origin")
    if np.linalg.norm(np.cross(up, forward)) < 1e-9 * np.linalg.norm(up) * np.linalg.norm(forward):
        raise r.error("up", "expected an up vector not parallel to the viewing direction")
    return Camera(origin, target, up, fov, fov_axis, width, height, near, far)


def _parse_materials(source: str, table: Any) -> dict[str, Material]:
    if not isinstance(table, dict):
        raise SceneError(source, "materials", "expected a table of named materials")
    materials = {}
    for name, item in table.items():
        r = TableReader(source, f"materials.{name}", item)
        k_d = r.vector("k_d", [0.5, 0.5, 0.5], allow_scalar=True, minimum=0.0, maximum=1.0)
        k_a = r.vector("k_a", k_d.tolist(), allow_scalar=True, minimum=0.0, maximum=1.0)
        k_s = r.vector("k_s", [0.0, 0.0, 0.0], allow_scalar=True, minimum=0.0, maximum=1.0)
        shininess = r.number("shininess", 1.0, minimum=0.0, maximum=1e6)
        specular = r.string("specular", "phong", SPECULAR_MODELS)
        normalization = r.string("normalization", "classic", NORMALIZATIONS)
        two_sided = r.boolean("two_sided", False)
        lighting = r.string("lighting", "full", LIGHTING_MODES)
        # Perfect-specular (mirror) reflectance: absent = no mirror (None keeps older hashes).
        k_m = r.vector("k_m", allow_scalar=True, minimum=0.0, maximum=1.0) if r.has("k_m") else None
        r.finish()
        if normalization == "physical" and np.any(k_d + k_s > 1.0 + 1e-9):
            raise r.error(
                "k_s",
                "expected k_d + k_s <= 1 per channel for a physical (energy "
                f"conserving) material, got k_d + k_s = {(k_d + k_s).tolist()}",
            )
        materials[name] = Material(
            name, k_a, k_d, k_s, shininess, specular, normalization, two_sided, lighting, k_m
        )
    return materials


def _parse_shape(source: str, path: str, table: Any, materials: dict[str, Material], base_dir: Path) -> Shape:
    r = TableReader(source, path, table)
    kind = r.string("type", required=True, choices=SHAPE_KINDS)
    material = r.string("material", required=True)
    if material not in materials:
        close = difflib.get_close_matches(material, list(materials), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        known = ", ".join(materials) or "none defined"
        raise r.error("material", f"unknown material {material!r}; defined: {known}{hint}")
    name = r.string("name", f"{kind}{path[path.index('[') :]}")
    flip = r.boolean("flip_normals", False)
    world_from_object = transform_from_ops(r.get("transform", [], False), source, f"{path}.transform")
    fields: dict[str, Any] = {}
    if kind == "sphere":
        fields["center"] = r.vector("center", [0.0, 0.0, 0.0])
        fields["radius"] = r.number("radius", 1.0, minimum=0.0, exclusive_minimum=True)
    elif kind == "cylinder":
        fields["p0"] = r.vector("p0", [0.0, 0.0, 0.0])
        fields["p1"] = r.vector("p1", [0.0, 0.0, 1.0])
        fields["radius"] = r.number("radius", 1.0, minimum=0.0, exclusive_minimum=True)
        if np.linalg.norm(fields["p1"] - fields["p0"]) == 0:
            raise r.error("p1", "expected p1 different from p0")
    elif kind == "mesh" and not r.has("file"):
        fields.update(_inline_mesh(r))
    elif kind == "mesh":
        file_name = r.string("file", required=True)
        file_path = (base_dir / file_name).resolve()
        if not file_path.is_file():
            raise r.error("file", f"mesh file not found: {file_path}")
        if file_path.suffix.lower() not in (".obj", ".ply"):
            raise r.error("file", f"expected an .obj or .ply file, got {file_path.name}")
        fields["file"] = str(file_path)
    r.finish()
    shape = Shape(
        kind=kind,
        material=material,
        world_from_object=world_from_object,
        flip_normals=flip,
        name=name,
        **fields,
    )
    if kind == "mesh" and shape.file is not None:
        # Validate the mesh now so that a bad file is reported against the scene key.
        try:
            read_mesh(shape.file)
        except MeshError as error:
            raise SceneError(source, f"{path}.file", str(error)) from None
    return shape


def _inline_mesh(r: TableReader) -> dict[str, Any]:
    """``vertices``/``faces``/``normals`` of an inline mesh (:mod:`localillum.polygons`)."""
    if not r.has("vertices") or not r.has("faces"):
        raise r.error("file", "a mesh needs either a 'file' or inline 'vertices' and 'faces'")
    try:
        mesh = triangulate_polygons(r.get("vertices"), r.get("faces"), r.get("normals"))
    except PolygonError as error:
        raise r.error(error.key, str(error)) from None
    return {"vertices": mesh.positions, "faces": mesh.faces, "normals": mesh.normals}


def _unit(vector: np.ndarray) -> np.ndarray:
    """``vector`` scaled to unit length; kept as is when it is unit to rounding (2 ulp), so that a
    scene written back by :func:`scene_table` parses to the very same floats."""
    norm = float(np.linalg.norm(vector))
    return vector if abs(norm - 1.0) <= 2.0 * np.finfo(np.float64).eps else vector / norm


def _parse_light(source: str, path: str, table: Any) -> Light:
    r = TableReader(source, path, table)
    kind = r.string("type", required=True, choices=LIGHT_KINDS)
    fields: dict[str, Any] = {"kind": kind}
    if kind == "area":
        fields["intensity"] = r.vector(
            "radiance", required=True, allow_scalar=True, minimum=0.0, maximum=MAX_INTENSITY
        )
        fields["world_from_object"] = transform_from_ops(
            r.get("transform", [], False), source, f"{path}.transform"
        )
        matrix = fields["world_from_object"]
        fields["position"] = matrix[:3, 3].copy()
        normal = np.cross(matrix[:3, 0], matrix[:3, 1])
        length = float(np.linalg.norm(normal))
        if not (math.isfinite(length) and length > 0.0):
            raise r.error(
                "transform",
                "expected a transform that keeps the light's rectangle a finite, non-degenerate rectangle",
            )
        fields["normal"] = normal / length
    else:
        fields["intensity"] = r.vector(
            "intensity", required=True, allow_scalar=True, minimum=0.0, maximum=MAX_INTENSITY
        )
    if kind == "directional":
        direction = r.vector("direction", required=True, nonzero=True)
        fields["direction"] = _unit(direction)
    if kind in ("point", "spot"):
        fields["position"] = r.vector("position", required=True)
        attenuation = r.vector("attenuation", [0.0, 0.0, 1.0], minimum=0.0, nonzero=True)
        fields["attenuation"] = tuple(float(a) for a in attenuation)
        fields["clamp"] = r.boolean("clamp", False)
        if r.has("attenuation_power"):
            if r.has("attenuation"):
                raise r.error(
                    "attenuation_power", "expected either 'attenuation' or 'attenuation_power', not both"
                )
            fields["attenuation_power"] = _power_law(r, "attenuation_power")
    if kind == "spot":
        if r.has("direction") == r.has("target"):
            raise r.error("direction", "expected exactly one of 'direction' or 'target' for a spot")
        if r.has("direction"):
            axis = r.vector("direction", nonzero=True)
        else:
            axis = r.vector("target") - fields["position"]
            if not np.any(axis):
                raise r.error("target", "expected a target different from the position")
        fields["direction"] = _unit(axis)
        fields["cutoff"] = r.number("cutoff", 20.0, minimum=0.0, maximum=90.0, exclusive_minimum=True)
        fields["falloff"] = r.string("falloff", "warn", SPOT_FALLOFFS)
        fields["exponent"] = r.number("exponent", 0.0, minimum=0.0, maximum=1e4)
        fields["beam_width"] = r.number("beam_width", 0.75 * fields["cutoff"], minimum=0.0)
        if fields["beam_width"] > fields["cutoff"]:
            raise r.error("beam_width", f"expected beam_width <= cutoff ({fields['cutoff']})")
        if fields["falloff"] == "linear" and r.table.get("exponent"):
            raise r.error("exponent", "a 'linear' falloff has no exponent (use falloff = 'warn')")
    r.finish()
    return Light(**fields)


def _power_law(r: TableReader, name: str) -> tuple[float, float, float]:
    """The lecture's I/(a d^n + b): a table {a, n, b} (defaults 1, 2, 0), a >= 0, b >= 0, not both 0."""
    law = TableReader(r.source, r.key(name), r.get(name))
    a = law.number("a", 1.0, minimum=0.0)
    n = law.number("n", 2.0, minimum=0.0, maximum=16.0)
    b = law.number("b", 0.0, minimum=0.0)
    law.finish()
    if a == 0.0 and b == 0.0:
        raise law.error("b", "expected a > 0 or b > 0 (1/(a d^n + b) would be infinite)")
    return a, n, b


def _parse_depth_cue(source: str, table: Any) -> DepthCue:
    r = TableReader(source, "depth_cue", table)
    mode = r.string("mode", "linear", ("linear", "power"))
    if mode == "power":
        power = _power_law(r, "power")
        colour = r.vector("colour", [0.0, 0.0, 0.0], allow_scalar=True, minimum=0.0)
        r.finish()
        return DepthCue(0.0, 1.0, colour=colour, power=power)
    front = r.number("front", required=True, minimum=0.0)
    back = r.number("back", required=True, minimum=0.0)
    s_front = r.number("s_front", 1.0, minimum=0.0, maximum=1.0)
    s_back = r.number("s_back", 0.0, minimum=0.0, maximum=1.0)
    colour = r.vector("colour", [0.0, 0.0, 0.0], allow_scalar=True, minimum=0.0)
    r.finish()
    if back <= front:
        raise r.error("back", f"expected back > front ({front}), got {back}")
    return DepthCue(front, back, s_front, s_back, colour)


def scene_table(scene: Scene) -> dict[str, Any]:
    """The inverse of :func:`parse_scene`: a fresh, writable table that parses back to ``scene``.

    Placements are written as one ``matrix`` operation, spot axes as ``direction``, mesh files by
    absolute path, inline meshes as their triangles, so the table does not depend on the working directory. Used to build validated
    variants of a scene (edit the table, parse it again).
    """

    def vec(array: np.ndarray) -> list[float]:
        return [float(v) for v in np.asarray(array).ravel()]

    def matrix(array: np.ndarray) -> list[dict[str, Any]]:
        return [{"matrix": [vec(row) for row in array]}]

    cam = scene.camera
    table: dict[str, Any] = {
        "name": scene.name,
        "description": scene.description,
        "background": vec(scene.background),
        "camera": {
            "origin": vec(cam.origin),
            "target": vec(cam.target),
            "up": vec(cam.up),
            "fov": cam.fov,
            "fov_axis": cam.fov_axis,
            "width": cam.width,
            "height": cam.height,
            "near": cam.near,
            "far": cam.far,
        },
        "materials": {
            name: {
                "k_a": vec(m.k_a),
                "k_d": vec(m.k_d),
                "k_s": vec(m.k_s),
                "shininess": m.shininess,
                "specular": m.specular,
                "normalization": m.normalization,
                "two_sided": m.two_sided,
                "lighting": m.lighting,
                **({"k_m": vec(m.k_m)} if m.k_m is not None else {}),
            }
            for name, m in scene.materials.items()
        },
        "shapes": [],
        "lights": [],
    }
    for shape in scene.shapes:
        entry: dict[str, Any] = {
            "type": shape.kind,
            "material": shape.material,
            "name": shape.name,
            "flip_normals": shape.flip_normals,
            "transform": matrix(shape.world_from_object),
        }
        if shape.kind in ("sphere", "cylinder"):
            entry["radius"] = shape.radius
        for key in ("center", "p0", "p1"):
            if getattr(shape, key) is not None:
                entry[key] = vec(getattr(shape, key))
        if shape.file is not None:
            entry["file"] = shape.file
        elif shape.vertices is not None and shape.faces is not None:
            entry["vertices"] = [vec(row) for row in shape.vertices]
            entry["faces"] = [[int(i) for i in face] for face in shape.faces]
            if shape.normals is not None:
                entry["normals"] = [vec(row) for row in shape.normals]
        table["shapes"].append(entry)
    for light in scene.lights:
        entry = {"type": light.kind}
        if light.kind == "area":
            assert light.world_from_object is not None
            entry["radiance"] = vec(light.intensity)
            entry["transform"] = matrix(light.world_from_object)
        else:
            entry["intensity"] = vec(light.intensity)
        if light.kind in ("directional", "spot"):
            assert light.direction is not None
            entry["direction"] = vec(light.direction)
        if light.kind in ("point", "spot"):
            assert light.position is not None
            entry.update(position=vec(light.position), clamp=light.clamp)
            if light.attenuation_power is None:
                entry["attenuation"] = list(light.attenuation)
            else:
                entry["attenuation_power"] = dict(zip("anb", light.attenuation_power, strict=True))
        if light.kind == "spot":
            entry.update(cutoff=light.cutoff, falloff=light.falloff, beam_width=light.beam_width)
            if light.falloff == "warn":
                entry["exponent"] = light.exponent
        table["lights"].append(entry)
    if scene.depth_cue is not None:
        cue = scene.depth_cue
        table["depth_cue"] = (
            {
                "front": cue.front,
                "back": cue.back,
                "s_front": cue.s_front,
                "s_back": cue.s_back,
                "colour": vec(cue.colour),
            }
            if cue.power is None
            else {
                "mode": "power",
                "power": dict(zip("anb", cue.power, strict=True)),
                "colour": vec(cue.colour),
            }
        )
    if scene.environment is not None:
        env = scene.environment
        rotation = np.eye(4)
        rotation[:3, :3] = env.world_from_map
        table["environment"] = {
            "map": env.file,
            "scale": env.scale,
            "transform": matrix(rotation),
            "visible": env.visible,
        }
    if scene.study_table:
        table["study"] = thaw_table(scene.study_table)
    return table
