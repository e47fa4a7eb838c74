"""What the imported scene puts in place of an XML item, in Mitsuba's terms, and the renders that
measure it.

Every approximation and every drop of the import has a *stand-in*: the item as the local scene
represents it, written back as a Mitsuba object (a constant environment for an environment map,
the fitted local BSDF for a plastic, a box filter for a Gaussian one, nothing for a dropped
light). :func:`build_scene` assembles a Mitsuba scene from the loaded XML scene's own objects
with some stand-ins put in; :func:`measure_standins` renders the XML scene as it is and once per
stand-in (Mitsuba path tracing, every bounce, emitters and environment visible as in the XML) and
states each stand-in's size as the relMSE of the image it changes:

    size = mean(w (O - S)^2) - mean(w (Var[O] + Var[S])),   w = 1 / (O^2 + 0.01)

(O the original, S with the stand-in, means over pixels and channels, the relMSE of
``comparison.measures.metrics``). Both are rendered as the same K batches (same seeds: the paths agree
until they meet what the stand-in changes, so their difference is far less noisy than either),
and the spread of the K batch differences gives the variance of the mean difference: the noise
part, subtracted and stated (:func:`paired_size`).
Renders are at :data:`MEASURE_PIXELS` pixels (the film's aspect kept) and :data:`MEASURE_SPP`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from reference.plugins import register_plugins
from reference.xmlimport.loader import class_name, matrix_of, param, vector_of

__all__ = [
    "MEASURE_BATCHES",
    "MEASURE_PIXELS",
    "MEASURE_SPP",
    "Measured",
    "StandIn",
    "build_scene",
    "measure_size",
    "measure_standins",
    "paired_size",
    "render_batches",
]

#: Pixels of a measurement render (about 96 x 96; the film's aspect is kept).
MEASURE_PIXELS = 96 * 96
#: Samples per pixel of a measurement render, in :data:`MEASURE_BATCHES` batches.
MEASURE_SPP = 256
MEASURE_BATCHES = 8
#: Seed stride between batches (as ``reference.render``).
_SEED_STRIDE = 1024
_EPSILON = 1e-2


@dataclass(frozen=True)
class StandIn:
    """The local scene's version of one XML item (the mapping ``item`` it measures).

    target: "emitter" (``index`` into the non-area emitters, in scene order), "bsdf" (the shapes
    ``shapes`` get ``replacement`` as their BSDF), "shape" (shape ``index`` becomes
    ``replacement``, a shape dict without BSDF, or is removed when None), "area" (shape
    ``index`` loses its area emitter) or "filter" (the film's filter becomes a box).
    replacement: a Mitsuba dict, or None for a removal.
    raster_only: the imported scene's reference renders the item itself (it is translated
    exactly); the stand-in is what only the rasterizer puts in its place (an environment map's
    ambient constant), measured all the same but not part of the translated scene."""

    item: str
    target: str
    index: int = -1
    replacement: Mapping[str, Any] | None = None
    shapes: tuple[int, ...] = ()
    raster_only: bool = False


@dataclass(frozen=True)
class Measured:
    """A measured size: relMSE of the image with the stand-in against the XML's, ``noise`` the
    subtracted noise part, at ``width`` x ``height`` and ``spp``."""

    relmse: float
    noise: float
    width: int
    height: int
    spp: int

    def text(self) -> str:
        return (
            f"measured size: relMSE {self.relmse:.3g} of the image (the XML with this stand-in vs "
            f"the XML, Mitsuba path tracing, {self.width}x{self.height}, {self.spp} spp; noise part "
            f"{self.noise:.2g} subtracted)"
        )

    def to_json(self) -> dict[str, Any]:
        return dict(self.__dict__)


def measure_size(width: int, height: int, pixels: int = MEASURE_PIXELS) -> tuple[int, int]:
    """(width, height) of about ``pixels`` pixels with the aspect of ``width`` x ``height``
    (never larger than the film)."""
    scale = min(1.0, math.sqrt(pixels / float(width * height)))
    return max(1, round(width * scale)), max(1, round(height * scale))


def _transform(mi: Any, matrix: np.ndarray) -> Any:
    return mi.ScalarTransform4f(np.asarray(matrix, dtype=np.float64).tolist())


def sensor_dict(mi: Any, loaded: Any, width: int, height: int, box: bool) -> dict[str, Any]:
    """The XML's first sensor at ``width`` x ``height`` (its own filter, or a box)."""
    sensor = loaded.sensors()[0]
    params = mi.traverse(sensor)
    film = sensor.film()
    return {
        "type": "perspective",
        "to_world": _transform(mi, matrix_of(params["to_world"])),
        "fov": float(np.array(params["x_fov"]).reshape(-1)[0]),
        "fov_axis": "x",
        "near_clip": float(np.array(params["near_clip"]).reshape(-1)[0]),
        "far_clip": float(np.array(params["far_clip"]).reshape(-1)[0]),
        "film": {
            "type": "hdrfilm",
            "width": int(width),
            "height": int(height),
            "rfilter": {"type": "box"} if box else film.rfilter(),
            "pixel_format": "rgb",
        },
    }


def _area(radiance: np.ndarray) -> dict[str, Any]:
    return {"type": "area", "radiance": {"type": "rgb", "value": [float(c) for c in radiance]}}


def _mesh(mi: Any, shape: Any, bsdf: Any, radiance: np.ndarray | None) -> Any:
    """A copy of a loaded mesh (world-space buffers, normals and uv as loaded) with ``bsdf`` and,
    when ``radiance`` is given, an area emitter of that radiance."""
    props = mi.Properties()
    props["bsdf"] = bsdf if not isinstance(bsdf, dict) else mi.load_dict(bsdf)
    if radiance is not None:
        props["emitter"] = mi.load_dict(_area(radiance))
    positions = np.array(shape.vertex_positions_buffer(), dtype=np.float32)
    faces = np.array(shape.faces_buffer(), dtype=np.uint32)
    normals = shape.has_vertex_normals()
    texcoords = shape.has_vertex_texcoords()
    mesh = mi.Mesh(
        f"{shape.id() or 'mesh'}_standin",
        positions.size // 3,
        faces.size // 3,
        props,
        has_vertex_normals=normals,
        has_vertex_texcoords=texcoords,
    )
    values = mi.traverse(mesh)
    values["vertex_positions"] = mi.Float(positions)
    values["faces"] = mi.UInt32(faces)
    if normals:
        values["vertex_normals"] = mi.Float(np.array(shape.vertex_normals_buffer(), dtype=np.float32))
    if texcoords:
        values["vertex_texcoords"] = mi.Float(np.array(shape.vertex_texcoords_buffer(), dtype=np.float32))
    values.update()
    return mesh


_ANALYTIC = {"Sphere": "sphere", "Rectangle": "rectangle", "Disk": "disk", "Cylinder": "cylinder"}


def _rebuilt(mi: Any, shape: Any, bsdf: Any, emitter: bool) -> Any:
    """Loaded shape ``shape`` again, with ``bsdf`` and (``emitter``) its area emitter's radiance."""
    plugin = class_name(shape)
    radiance = None
    if emitter and shape.emitter() is not None:
        value = param(mi, shape.emitter(), "radiance.value")
        if value is None:
            raise ValueError(f"a stand-in cannot keep the textured area emitter of {plugin}")
        radiance = vector_of(value)
    if shape.is_mesh():
        return _mesh(mi, shape, bsdf, radiance)
    if plugin not in _ANALYTIC:
        raise ValueError(f"no stand-in for shape plugin {plugin!r}")
    entry: dict[str, Any] = {
        "type": _ANALYTIC[plugin],
        "to_world": _transform(mi, matrix_of(param(mi, shape, "to_world"))),
        "bsdf": bsdf,
    }
    if radiance is not None:
        entry["emitter"] = _area(radiance)
    return entry


def build_scene(
    mi: Any, loaded: Any, standins: Sequence[StandIn], width: int, height: int, integrator: Mapping[str, Any]
) -> Any:
    """The loaded XML scene with ``standins`` put in, at ``width`` x ``height``, with
    ``integrator`` (a Mitsuba dict)."""
    scene: dict[str, Any] = {
        "type": "scene",
        "integrator": dict(integrator),
        "sensor": sensor_dict(mi, loaded, width, height, any(s.target == "filter" for s in standins)),
    }
    bsdfs = {i: s.replacement for s in standins if s.target == "bsdf" for i in s.shapes}
    removed_emission = {s.index for s in standins if s.target == "area"}
    replaced = {s.index: s.replacement for s in standins if s.target == "shape"}
    for index, shape in enumerate(loaded.shapes()):
        key = f"shape_{index:04d}"
        if index in replaced:
            replacement = replaced[index]
            if replacement is not None:
                entry = dict(replacement)
                entry.setdefault("bsdf", bsdfs.get(index, shape.bsdf()))
                scene[key] = entry
            continue
        if index in bsdfs or index in removed_emission:
            bsdf = bsdfs.get(index, shape.bsdf())
            scene[key] = _rebuilt(mi, shape, bsdf, emitter=index not in removed_emission)
        else:
            scene[key] = shape
    emitters = {s.index: s.replacement for s in standins if s.target == "emitter"}
    others = [e for e in loaded.emitters() if class_name(e) != "AreaLight"]
    for index, emitter in enumerate(others):
        if index in emitters:
            new = emitters[index]
            if new is not None:
                scene[f"emitter_{index:04d}"] = dict(new)
        else:
            scene[f"emitter_{index:04d}"] = emitter
    return mi.load_dict(scene, optimize=False)


def render_batches(mi: Any, scene: Any, spp: int, batches: int, seed: int) -> np.ndarray:
    """(batches, H, W, 3) float64: ``batches`` renders of ``spp / batches`` samples each (seeds
    ``seed * stride + k``)."""
    per = max(1, spp // batches)
    return np.stack(
        [
            np.asarray(mi.render(scene, seed=seed * _SEED_STRIDE + k, spp=per), dtype=np.float64)[..., :3]
            for k in range(batches)
        ]
    )


def paired_size(original: np.ndarray, other: np.ndarray) -> tuple[float, float]:
    """(size, noise part) of ``other`` against ``original``, both (K, H, W, 3) batch images
    rendered with the same K seeds: with D_k = O_k - S_k, size = mean(w (mean_k D)^2) -
    mean(w Var[mean_k D]), Var from the spread of the D_k (so the correlation of the paired
    seeds, which makes the difference far less noisy than either image, is accounted for),
    w = 1 / (mean_k O^2 + 0.01)."""
    difference = original - other
    mean = difference.mean(axis=0)
    variance = difference.var(axis=0, ddof=1) / difference.shape[0]
    o = original.mean(axis=0)
    w = 1.0 / (o * o + _EPSILON)
    noise = float(np.mean(w * variance))
    return float(np.mean(w * mean * mean)) - noise, noise


PATH = {"type": "path", "max_depth": -1, "hide_emitters": False}


def measure_standins(
    mi: Any,
    loaded: Any,
    standins: Sequence[StandIn],
    *,
    pixels: int = MEASURE_PIXELS,
    spp: int = MEASURE_SPP,
    batches: int = MEASURE_BATCHES,
    seed: int = 0,
) -> dict[str, Measured]:
    """item -> its measured size (module docstring, :func:`paired_size`), for every stand-in;
    the XML scene and each stand-in are rendered with the same ``batches`` seeds."""
    register_plugins(mi)  # the local BSDFs of the stand-ins
    film = loaded.sensors()[0].film()
    film_width, film_height = (int(c) for c in np.array(film.size()).reshape(-1)[:2])
    width, height = measure_size(film_width, film_height, pixels)
    original = render_batches(mi, build_scene(mi, loaded, (), width, height, PATH), spp, batches, seed)
    out: dict[str, Measured] = {}
    for standin in standins:
        other = render_batches(
            mi, build_scene(mi, loaded, (standin,), width, height, PATH), spp, batches, seed
        )
        relmse, noise = paired_size(original, other)
        out[standin.item] = Measured(relmse, noise, width, height, batches * max(1, spp // batches))
    return out
