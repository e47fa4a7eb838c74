"""Scene translation: a :class:`localillum.scene.Scene` as a Mitsuba 3 scene dictionary.

:func:`scene_dict` builds the dictionary for ``mi.load_dict(d, optimize=False)`` (``optimize=False``
keeps Mitsuba from merging meshes that share a BSDF, so primitive indices stay per shape) and a
:class:`Mapping` that says, item by item, whether the physical scene is an *exact* counterpart of
the empirical one, an *approximation* (and which), or whether something is *not represented*.

What maps to what (units: ``docs/CONVENTIONS.md``):

camera
    ``perspective`` sensor, ``to_world = look_at(origin, target, up)`` (Mitsuba's, as ours), ``fov``
    and ``fov_axis`` 1:1 (x, y, smaller, larger), ``near_clip``/``far_clip`` = near/far (distances
    along the view axis in both). ``hdrfilm`` of the same size with a **box** filter and RGBA
    pixels: the alpha channel is the fraction of the pixel's samples that hit a surface, used to
    composite the background (below). Exact; a Mitsuba pixel is the area average of jittered
    samples, a rasterizer pixel its centre value.
shapes
    Mitsuba's exact shapes with the shape's ``world_from_object``: ``sphere`` (center, radius),
    ``rectangle``, ``cube`` (box), ``disk``, ``cylinder`` (p0, p1, radius, open), ``flip_normals``
    passed on. Sphere and cylinder need a similarity transform (Mitsuba keeps only a centre and a
    radius); with a non-uniform scale or shear they become a mesh tessellated at
    :data:`FALLBACK_TESSELLATION` with analytic normals (recorded as approximated). A box under a
    mirroring transform becomes the exact 12-triangle mesh (Mitsuba's ``cube`` would keep its
    winding). Meshes are built from the very arrays the rasterizer uses
    (``localillum.database.build_world`` of that one shape: world positions, vertex normals per
    ``settings.normals``, winding), never re-read by Mitsuba's loaders.
materials
    k_s = 0: ``diffuse`` with reflectance k_d (exact). Otherwise ``localillum_phong`` (modified
    Phong) or ``localillum_blinn`` (normalised Blinn-Phong, (n+8)/(8 pi)) with k_d, k_s, exponent n:
    exact for ``normalization = "physical"``. The classic lobe k_s (r.v)^n (no cos(theta_i), no
    normalisation) has no reciprocal BRDF; it becomes the physical lobe of the same shape whose
    peak at normal incidence matches: k_s' = 2 k_s / (n + 2) (Phong) or 8 k_s / (n + 8) (Blinn),
    lowered where needed so that k_d + k_s' <= 1 (recorded as approximated: the classic lobe is
    1/cos(theta_i) times brighter away from normal incidence). Two-sided materials are wrapped in
    ``twosided``. A pure mirror (k_m set, k_d = k_s = 0): ``conductor`` with ``material = "none"``
    (Mitsuba's 100 % reflecting ideal mirror) and ``specular_reflectance`` = k_m (exact); k_m with
    a non-zero k_d or k_s is refused (SceneError naming the material): Mitsuba has no additive BSDF.
lights
    point: I = pi I_p [W/sr] / c3 when the attenuation is (0, 0, c3) without clamp (exact);
    otherwise physical 1/d^2 with I = pi I_p and the empirical attenuation recorded as not
    represented. Directional: E = pi I_p [W/m^2], ``direction`` as ours. Spot, linear falloff:
    Mitsuba's ``spot`` (``cutoff_angle``, ``beam_width`` half-angles in degrees), exact. Spot, Warn
    cos^n: the Python emitter ``localillum_warn_spot`` (``reference.emitters``) with
    I(theta) = pi I_p cos^n(theta) inside the cutoff, exact. Area: an ``area`` emitter of radiance
    L_e on a black ``rectangle`` with the light's ``world_from_object`` (front side only, as ours).
    Ambient: one ``constant`` emitter of radiance I_a = sum of the ambient lights (the environment's
    mean is the ``envmap``'s, not a second constant): exact for diffuse
    materials with k_a = k_d under the ``unshadowed`` integrator (any shape) and on convex
    unoccluded objects otherwise; approximated where k_a != k_d or k_s != 0.
environment
    ``[environment]`` (a lat-long map, ``localillum.latlong``): Mitsuba's ``envmap`` of the very
    float32 texels the rasterizer read (passed as a ``Bitmap``, so both sides see the same map),
    its ``scale``, ``to_world`` = the map's rotation. Units: texel x scale = radiance
    [W m^-2 sr^-1] on both sides; the direction convention (u = atan2(x, -z) / 2 pi, v = acos(y)
    / pi, bilinear between texels) is Mitsuba's, which ``localillum.latlong`` follows. Exact as a
    light: it lights the scene, mirrors see it, and (``visible``) the camera sees it through the
    emission pass (:func:`emission_scene`). What the rasterizer does with it is recorded as
    ``environment (raster)``: mirrors and the visible background see the map itself (through the
    cube map), the ambient term k_a I_a only its solid-angle mean, with its size for a white
    convex diffuse object (``localillum.latlong.ambient_error``).
background
    Camera rays that miss must show ``scene.background`` without it lighting the scene. The
    integrators run with ``hide_emitters = True`` (misses and directly seen emitters give 0) and the
    renderer composites L + (1 - alpha) * background per sample batch (``reference.render``):
    exactly the box-filtered average of samples that see the background on a miss. Exact.
depth cueing, empirical attenuation and its clamp
    No physical counterpart: recorded as not represented (the reference renders without them).
"""

from __future__ import annotations

import json

import numpy as np

from localillum.latlong import ambient_error
from localillum.radiometry import classic_to_physical_factor, irradiance, physical_k_s, radiant_intensity
from localillum.scene import Light, Material, Scene, SceneError
from localillum.settings import RenderSettings
from reference.emitters import WARN_SPOT
from reference.mapping import Mapping, MappingRecorder
from reference.plugins import register_plugins
from reference.shapes import (
    FALLBACK_TESSELLATION,
    area_light_key,
    float_list,
    mitsuba_transform,
    shape_entry,
    shape_index_from_key,
    shape_key,
)
from reference.variant import import_mitsuba

__all__ = [
    "FALLBACK_TESSELLATION",
    "INTEGRATORS",
    "area_light_key",
    "emission_scene",
    "mitsuba_scene",
    "scene_dict",
    "shape_index_from_key",
    "shape_key",
    "translation_settings",
]

#: Integrator dictionaries by reference rung. ``hide_emitters`` everywhere: misses are composited
#: with the scene background (see the module docstring); directly seen area emitters are added by
#: a separate emission pass (:func:`emission_scene`).
INTEGRATORS = {
    "gi": {"type": "path", "max_depth": -1, "hide_emitters": True},
    "direct": {"type": "path", "max_depth": 2, "hide_emitters": True},
    "unshadowed": {"type": "unshadowed", "hide_emitters": True},
}


# ------------------------------------------------------------------------------ small helpers


def _rgb(value) -> dict:
    return {"type": "rgb", "value": [float(c) for c in np.asarray(value, dtype=np.float64)]}


def _fmt(value) -> str:
    array = np.asarray(value, dtype=np.float64)
    if array.ndim == 0 or np.all(array == array.flat[0]):
        return f"{float(array.flat[0]):.6g}"
    return "(" + ", ".join(f"{float(c):.6g}" for c in array) + ")"


def _orthonormal_up(axis: np.ndarray) -> list[float]:
    """Some unit vector not parallel to ``axis`` (the up of a spot's look_at frame)."""
    helper = np.array([0.0, 1.0, 0.0]) if abs(axis[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    return float_list(helper)


def translation_settings(scene: Scene, settings: RenderSettings | None) -> dict:
    """The render settings that change the translated scene (part of the reference cache key).

    Only meshes read settings (``normals`` chooses their vertex normals; inline polygon meshes are
    also refined with ``tessellation``, in their own planes); analytic shapes stay exact and
    fallbacks use the fixed :data:`FALLBACK_TESSELLATION`.
    """
    settings = settings or RenderSettings()
    if any(shape.kind == "mesh" and shape.file is None for shape in scene.shapes):
        # Inline polygon meshes are refined with the tessellation level (the same plane).
        return {"normals": settings.normals, "tessellation": settings.tessellation}
    if any(shape.kind == "mesh" for shape in scene.shapes):
        return {"normals": settings.normals}
    return {}


# ---------------------------------------------------------------------------------- materials


def _material_bsdf(material: Material, record: MappingRecorder, source: str = "<scene>") -> dict:
    item = f"materials.{material.name}"
    k_d = np.asarray(material.k_d, dtype=np.float64)
    k_s = np.asarray(material.k_s, dtype=np.float64)
    n = float(material.shininess)
    notes: list[str] = []
    status = "exact"
    k_m = None if material.k_m is None else np.asarray(material.k_m, dtype=np.float64)
    if k_m is not None and np.any(k_m > 0):
        if np.any(k_d > 0) or np.any(k_s > 0):
            raise SceneError(
                source,
                f"{item}.k_m",
                f"material {material.name!r} mixes a mirror k_m = {_fmt(k_m)} with k_d = {_fmt(k_d)}, "
                f"k_s = {_fmt(k_s)}: the reference has no additive BSDF; expected k_d = k_s = 0 "
                "for a mirror (or no k_m)",
            )
        bsdf: dict[str, object] = {
            "type": "conductor",
            "material": "none",
            "specular_reflectance": _rgb(k_m),
        }
        note = (
            f"perfect mirror: conductor with material 'none' (100 % reflecting), "
            f"specular_reflectance = k_m = {_fmt(k_m)}"
        )
    elif not np.any(k_s > 0):
        bsdf = {"type": "diffuse", "reflectance": _rgb(k_d)}
        note = f"diffuse, rho = k_d = {_fmt(k_d)}"
    else:
        phong = material.specular == "phong"
        model = (
            "modified Phong (localillum_phong), f_s = k_s (n+2)/(2 pi) cos^n(alpha)"
            if phong
            else "normalised Blinn-Phong (localillum_blinn), f_s = k_s (n+8)/(8 pi) cos^n(theta_h)"
        )
        if material.normalization == "physical":
            k_s_phys = k_s
            note = f"{model}, k_d = {_fmt(k_d)}, k_s = {_fmt(k_s)}, n = {n:g}"
        else:
            status = "approximated"
            k_s_phys, lowered = physical_k_s(k_s, k_d, material.specular, n)
            factor = "2/(n+2)" if phong else "8/(n+8)"
            scaled = k_s * classic_to_physical_factor(material.specular, n)
            note = (
                f"classic k_s (.)^n (no cos(theta_i), no reciprocal BRDF) -> {model} with "
                f"k_s' = {factor} k_s = {_fmt(scaled)}: same lobe shape, same peak at normal "
                "incidence; away from it the classic lobe is 1/cos(theta_i) times brighter"
            )
            if lowered:
                note += f"; k_s' lowered to {_fmt(k_s_phys)} so that k_d + k_s' <= 1"
            note += f"; k_d = {_fmt(k_d)}, n = {n:g}"
        if n == 0.0:
            status = "approximated"
            notes.append(
                "n = 0: the rasterizer's 0^0 = 1 lights the whole lit side, the BSDF "
                "only where the lobe's cosine is > 0"
            )
        bsdf = {
            "type": "localillum_phong" if phong else "localillum_blinn",
            "k_d": float_list(k_d),
            "k_s": float_list(k_s_phys),
            "exponent": n,
        }
        if not phong:
            bsdf["normalization"] = "approximate"
    if material.two_sided:
        bsdf = {"type": "twosided", "material": bsdf}
        note += "; two-sided (twosided)"
    if notes:
        note += "; " + "; ".join(notes)
    record.add(item, status, note)
    return bsdf


# ------------------------------------------------------------------------------------- lights


def _point_intensity(light: Light) -> tuple[np.ndarray, str, str]:
    """(I = pi I_p (/ c3 where that is exact) [W/sr], status, note) of a point or spot light."""
    c1, c2, c3 = (float(c) for c in light.attenuation)
    intensity = radiant_intensity(light.intensity)
    base = f"I = pi I_p = {_fmt(intensity)} W/sr"
    if light.attenuation_power is not None:
        # The lecture's I/(a d^n + b): physical (inverse square, I / a) only for n = 2, b = 0.
        a, n, b = light.attenuation_power
        exact = n == 2.0 and b == 0.0 and not light.clamp
        intensity = intensity / a if a > 0 else intensity
        note = (
            f"1/(a d^n + b) with a = {a:g}, n = {n:g}, b = {b:g}"
            + (
                ""
                if exact
                else (" and the clamp" if light.clamp else "") + ": approximated by physical 1/d^2"
            )
            + f" with I = pi I_p / a = {_fmt(intensity)} W/sr"
        )
        return intensity, "exact" if exact else "approximated", note
    if c1 == 0.0 and c2 == 0.0 and not light.clamp:
        if c3 != 1.0:
            intensity = intensity / c3
            base = f"1/(c3 d^2) with c3 = {c3:g}: I = pi I_p / c3 = {_fmt(intensity)} W/sr"
        return intensity, "exact", base
    parts = []
    if c1 != 0.0 or c2 != 0.0 or c3 != 1.0:
        parts.append(f"empirical attenuation 1/({c1:g} + {c2:g} d + {c3:g} d^2)")
    if light.clamp:
        parts.append("the clamp min(f_att, 1)")
    note = (
        f"{' and '.join(parts)} not represented: the reference uses physical 1/d^2 with "
        f"I = pi I_p = {_fmt(intensity)} W/sr"
    )
    return intensity, "not represented", note


def _spot_to_world(mi, light: Light):
    position = np.asarray(light.position, dtype=np.float64)
    axis = np.asarray(light.direction, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    return mi.ScalarTransform4f().look_at(
        origin=float_list(position), target=float_list(position + axis), up=_orthonormal_up(axis)
    )


def _light_entries(mi, index: int, area_index: int, light: Light, record: MappingRecorder) -> dict:
    """The dictionary entries of ``scene.lights[index]``; ``area_index``: its index among the
    scene's area lights (its rectangle's id, :func:`area_light_key`), -1 if it is not one."""
    item = f"lights[{index}] ({light.kind})"
    key = f"light_{index:04d}"
    if light.kind == "point":
        intensity, status, note = _point_intensity(light)
        record.add(item, status, note)
        return {key: {"type": "point", "position": float_list(light.position), "intensity": _rgb(intensity)}}
    if light.kind == "directional":
        e = irradiance(light.intensity)
        record.add(
            item,
            "exact",
            f"directional: E = pi I_p = {_fmt(e)} W/m^2, direction "
            f"{_fmt(light.direction)} (the way light travels)",
        )
        return {key: {"type": "directional", "direction": float_list(light.direction), "irradiance": _rgb(e)}}
    if light.kind == "spot":
        intensity, status, note = _point_intensity(light)
        to_world = _spot_to_world(mi, light)
        if light.falloff == "linear":
            entry = {
                "type": "spot",
                "to_world": to_world,
                "intensity": _rgb(intensity),
                "cutoff_angle": float(light.cutoff),
                "beam_width": float(light.beam_width),
            }
            falloff = (
                f"Mitsuba spot, linear falloff, cutoff_angle {light.cutoff:g} deg, "
                f"beam_width {light.beam_width:g} deg (half-angles)"
            )
        else:
            entry = {
                "type": WARN_SPOT,
                "to_world": to_world,
                "intensity": float_list(intensity),
                "cutoff_angle": float(light.cutoff),
                "exponent": float(light.exponent),
            }
            falloff = (
                f"Warn spot cos^{light.exponent:g}(theta) inside {light.cutoff:g} deg: "
                f"Python emitter {WARN_SPOT}"
            )
        record.add(item, status, f"{falloff}; {note}")
        return {key: entry}
    if light.kind == "area":
        matrix = np.asarray(light.world_from_object, dtype=np.float64)
        # Mitsuba's rectangle normal is M^-T z = cross(M x, M y) / det(M): flip it back for a
        # mirroring transform so that the emitting side is ours (cross(M x, M y)).
        flip = bool(np.linalg.det(matrix[:3, :3]) < 0)
        record.add(
            item,
            "exact",
            f"area emitter of radiance {_fmt(light.intensity)} on a black "
            "rectangle (front side only), seen directly by the camera as the rasterizer "
            "draws it (an emission pass: path max_depth 1 without the environment); the "
            "rasterizer lights the scene with N x N point samples of it, the reference "
            "integrates it",
        )
        return {
            area_light_key(area_index): {
                "type": "rectangle",
                "to_world": mitsuba_transform(mi, matrix),
                "flip_normals": flip,
                "bsdf": {"type": "diffuse", "reflectance": _rgb([0.0, 0.0, 0.0])},
                "emitter": {"type": "area", "radiance": _rgb(light.intensity)},
                "id": area_light_key(area_index),
            }
        }
    raise ValueError(f"scene_dict: {item}: unknown light kind {light.kind!r}")  # pragma: no cover


def _environment_entry(mi, scene: Scene, record: MappingRecorder) -> dict:
    """The ``envmap`` of ``scene.environment`` (module docstring), or {} without one."""
    env = scene.environment
    if env is None:
        return {}
    height, width = env.texels.shape[:2]
    rotation = np.eye(4)
    rotation[:3, :3] = env.world_from_map
    seen = (
        "seen by the camera where it sees no surface (emission pass)"
        if env.visible
        else "hidden from the camera"
    )
    record.add(
        "environment",
        "exact",
        f"envmap of {env.file} ({width}x{height} texels, the rasterizer's float32 texels as a Bitmap), "
        f"scale {env.scale:g}, to_world = the map's rotation; radiance = scale x texel "
        f"[W m^-2 sr^-1] on both sides, Mitsuba's lat-long convention on both; {seen}",
    )
    error = ambient_error(env.texels, env.scale)
    record.add(
        "environment (raster)",
        "exact" if error == 0.0 else "approximated",
        "mirrors and the visible background see the map itself (baked into each mirror's cube map, "
        "bilinear twice); the ambient term k_a I_a uses only its solid-angle mean "
        f"{_fmt(env.ambient)} W/m^2/sr (the uniform environment of the same normal-averaged "
        "irradiance), missing the map's directional variation: on a white convex unoccluded diffuse "
        f"object, relMSE {error:.3g} against the exact rho E(n)/pi over all normals",
    )
    return {
        "environment": {
            "type": "envmap",
            "bitmap": mi.Bitmap(
                np.array(env.texels, dtype=np.float32, order="C")
            ),  # a writable copy: nanobind refuses read-only arrays
            "scale": float(env.scale),
            "to_world": mitsuba_transform(mi, rotation),
        }
    }


def _ambient_entry(scene: Scene, integrator: str, record: MappingRecorder) -> dict:
    ambient = np.asarray(scene.ambient_lights, dtype=np.float64)
    if not np.any(ambient > 0):
        return {}
    used = {shape.material for shape in scene.shapes}
    problems = []
    for name in sorted(used):
        material = scene.materials[name]
        if np.any(material.k_s > 0):
            problems.append(
                f"{name}: k_s != 0, the environment is also reflected by the "
                "specular lobe (up to k_s I_a more)"
            )
        if not np.array_equal(material.k_a, material.k_d):
            problems.append(
                f"{name}: k_a = {_fmt(material.k_a)} != k_d = {_fmt(material.k_d)}: "
                "the reference reflects k_d I_a"
            )
    if integrator != "unshadowed":
        problems.append(
            f"the {integrator!r} integrator occludes the environment"
            + (" and interreflects it" if integrator == "gi" else "")
            + " (exact only on convex unoccluded points)"
        )
    note = f"constant environment of radiance I_a = {_fmt(ambient)} W/m^2/sr"
    if problems:
        record.add("ambient", "approximated", note + "; " + "; ".join(problems))
    else:
        record.add("ambient", "exact", note + " (diffuse, k_a = k_d, no visibility)")
    return {"ambient": {"type": "constant", "radiance": _rgb(ambient)}}


# ---------------------------------------------------------------------------------- the scene


def _integrator_dict(integrator) -> tuple[str, dict]:
    if isinstance(integrator, str):
        if integrator not in INTEGRATORS:
            raise ValueError(
                f"scene_dict: integrator must be one of {', '.join(INTEGRATORS)} or a "
                f"Mitsuba integrator dict, got {integrator!r}"
            )
        return integrator, json.loads(json.dumps(INTEGRATORS[integrator]))
    if isinstance(integrator, dict) and "type" in integrator:
        return str(integrator["type"]), dict(integrator)
    raise ValueError(f"scene_dict: integrator must be a name or a dict with a 'type', got {integrator!r}")


def scene_dict(
    scene: Scene, *, integrator, settings: RenderSettings | None = None, variant: str
) -> tuple[dict, Mapping]:
    """The Mitsuba scene dictionary of ``scene`` and the :class:`Mapping` of the translation.

    integrator: ``"gi"``, ``"direct"``, ``"unshadowed"`` (:data:`INTEGRATORS`) or a Mitsuba
    integrator dict (e.g. ``{"type": "aov", ...}``). settings: only ``normals`` is read (for mesh
    shapes; see :func:`translation_settings`). variant: the Mitsuba variant; it is set (imported
    through ``reference.variant``) and the project's plugins are registered for it, since the
    dictionary holds instantiated meshes and BSDFs of that variant.

    Load with ``mi.load_dict(d, optimize=False)``. Shapes have the ids ``shape_0000``... in scene
    order (:func:`shape_key`), area-light rectangles ``arealight_0000``... (:func:`area_light_key`:
    numbered among the area lights, so :func:`shape_index_from_key` gives the rasterizer's ids).
    """
    mi = import_mitsuba(variant)
    register_plugins(mi)
    settings = settings or RenderSettings()
    name, integrator_dict = _integrator_dict(integrator)
    record = MappingRecorder()
    camera = scene.camera
    result: dict = {
        "type": "scene",
        "integrator": integrator_dict,
        "sensor": {
            "type": "perspective",
            "fov": float(camera.fov),
            "fov_axis": camera.fov_axis,
            "near_clip": float(camera.near),
            "far_clip": float(camera.far),
            "to_world": mi.ScalarTransform4f().look_at(
                origin=float_list(camera.origin), target=float_list(camera.target), up=float_list(camera.up)
            ),
            "sampler": {"type": "independent", "sample_count": 1},
            "film": {
                "type": "hdrfilm",
                "width": int(camera.width),
                "height": int(camera.height),
                "rfilter": {"type": "box"},
                "pixel_format": "rgba",
                "component_format": "float32",
            },
        },
    }
    record.add(
        "camera",
        "exact",
        f"perspective, look_at, fov {camera.fov:g} deg along "
        f"{camera.fov_axis}, {camera.width}x{camera.height}, near {camera.near:g}, far "
        f"{camera.far:g}; box filter (a pixel is the area average of jittered samples, the "
        "rasterizer's is its centre value)",
    )
    bsdfs = {}
    for material_name in dict.fromkeys(shape.material for shape in scene.shapes):
        bsdf = _material_bsdf(scene.materials[material_name], record, scene.source)
        bsdfs[material_name] = mi.load_dict(bsdf)
    for index, shape in enumerate(scene.shapes):
        result[shape_key(index)] = shape_entry(
            mi, scene, index, shape, bsdfs[shape.material], settings, record
        )
    area_lights = 0
    for index, light in enumerate(scene.lights):
        if light.kind != "ambient":
            area_index = area_lights if light.kind == "area" else -1
            area_lights += light.kind == "area"
            result.update(_light_entries(mi, index, area_index, light, record))
    result.update(_ambient_entry(scene, name, record))
    result.update(_environment_entry(mi, scene, record))
    background = np.asarray(scene.background, dtype=np.float64)
    record.add(
        "background",
        "exact",
        f"background {_fmt(background)} composited where camera "
        "samples miss (L + (1 - alpha) background); it lights nothing",
    )
    if scene.depth_cue is not None:
        cue = scene.depth_cue
        record.add(
            "depth_cue",
            "not represented",
            f"depth cueing (front {cue.front:g}, back "
            f"{cue.back:g}, s {cue.s_front:g}..{cue.s_back:g}, colour {_fmt(cue.colour)}) has "
            "no physical counterpart (it would be a participating medium): rendered without",
        )
    return result, record.mapping()


def emission_scene(scene: Scene, *, settings: RenderSettings | None = None, variant: str):
    """The scene's directly visible area emitters and visible environment map alone (``path``
    with max_depth 1, no constant environment), or None without either. Integrators run with
    ``hide_emitters``, so this pass adds what the camera sees of the lights, as the rasterizer
    draws them."""
    visible = scene.environment is not None and scene.environment.visible
    if not visible and not any(light.kind == "area" for light in scene.lights):
        return None
    d, _ = scene_dict(
        scene,
        integrator={"type": "path", "max_depth": 1, "hide_emitters": False},
        settings=settings,
        variant=variant,
    )
    d.pop("ambient", None)
    if not visible:
        d.pop("environment", None)
    return import_mitsuba(variant).load_dict(d, optimize=False)


def mitsuba_scene(scene: Scene, *, integrator, settings: RenderSettings | None = None, variant: str):
    """``(mi.Scene, Mapping)``: :func:`scene_dict` loaded with ``optimize=False``."""
    d, mapping = scene_dict(scene, integrator=integrator, settings=settings, variant=variant)
    return import_mitsuba(variant).load_dict(d, optimize=False), mapping
