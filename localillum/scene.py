"""The scene model shared by both renderers: camera, materials, shapes, lights, depth cue.

A scene (read from ``scenes/*.toml`` by :mod:`localillum.scenefile`) describes the camera, the
materials, the shapes and the lights in the units of the empirical model (see
``docs/CONVENTIONS.md``). Analytic shapes stay analytic here: the rasterizer tessellates them
(``localillum.tessellation``) and the physical side uses Mitsuba's exact shapes.

Value semantics: every class is a frozen dataclass whose arrays are read-only copies (made in
``__post_init__``), and ``==`` compares values (arrays element-wise), so a scene cannot change
under a cache key computed from it (:meth:`Scene.content_hash`).

Light units (empirical side; the physical mapping is in ``docs/CONVENTIONS.md``):

* ``ambient``: ``intensity`` = I_a, a radiance [W m^-2 sr^-1]; the ambient term is k_a * I_a.
* ``directional``: ``intensity`` = I_p with E = pi * I_p [W m^-2] at normal incidence;
  ``direction`` is the way the light travels (Mitsuba's convention).
* ``point`` / ``spot``: ``intensity`` = I_p with I = pi * I_p [W sr^-1]; the reflected radiance of a
  Lambert surface is k_d * I_p * (n . l) * f_att, f_att = 1/(c1 + c2 d + c3 d^2) (optionally clamped
  to 1 as in the lecture; OpenGL does not clamp), physical default (c1, c2, c3) = (0, 0, 1).
* ``area``: a one-sided emitting rectangle of radiance ``radiance`` [W m^-2 sr^-1]; the rasterizer
  approximates it by N x N point lights (render setting ``area_light_samples``).

The scene's environment (``[environment]``, :class:`Environment`, optional) is a light at infinity
given by a lat-long map of radiance [W m^-2 sr^-1] (``localillum.latlong``: Mitsuba's ``envmap``).
The rasterizer uses it three ways: its solid-angle mean joins the ambient I_a (:attr:`Scene.ambient`),
mirror rays that leave the scene see it (the cube maps of ``localillum.environment``), and, when
``visible``, camera rays that leave the scene see it instead of ``background``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np

from .errors import InputError
from .frozen import read_only
from .hashing import HASH_OMIT_DEFAULT, stable_hash
from .latlong import solid_angle_mean

__all__ = [
    "LIGHTING_MODES",
    "Camera",
    "DepthCue",
    "Environment",
    "Light",
    "Material",
    "Scene",
    "SceneError",
    "Shape",
    "freeze_table",
    "thaw_table",
]

#: Per-material lighting (the lecture's optimisation 1, "is lighting needed?"): "full" (the local
#: model), "unlit" (the material's colour k_d drawn as radiance, no lighting at all), "baked"
#: (ambient + diffuse computed once at the vertices and interpolated: colours at the vertices),
#: "ambient" (k_a I_a only).
LIGHTING_MODES = ("full", "unlit", "baked", "ambient")

# A field added after the scene hashes were first written: hashed only when not at its default.
_NEW_FIELD = {HASH_OMIT_DEFAULT: True}


class SceneError(InputError):
    """A scene file (or dictionary) is invalid.

    The message names the file, the key path (``shapes[2].radius``) and what was expected.
    """

    def __init__(self, source: str, key: str, message: str):
        self.source = source
        self.key = key
        super().__init__(f"{source}: {key}: {message}")


def freeze_table(value: Any) -> Any:
    """A deep read-only copy of a parsed TOML value: tables become read-only mappings, arrays tuples."""
    if isinstance(value, Mapping):
        return MappingProxyType({str(key): freeze_table(item) for key, item in value.items()})
    if isinstance(value, (list, tuple)):
        return tuple(freeze_table(item) for item in value)
    return value


def thaw_table(value: Any) -> Any:
    """The inverse of :func:`freeze_table`: plain (writable) dicts and lists."""
    if isinstance(value, Mapping):
        return {key: thaw_table(item) for key, item in value.items()}
    if isinstance(value, tuple):
        return [thaw_table(item) for item in value]
    return value


def _freeze_arrays(obj: Any, *names: str) -> None:
    """Replace the named fields of a frozen dataclass by read-only float64 copies (None stays)."""
    for name in names:
        value = getattr(obj, name)
        if value is not None:
            object.__setattr__(obj, name, read_only(value))


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return (
            isinstance(a, np.ndarray)
            and isinstance(b, np.ndarray)
            and a.shape == b.shape
            and bool(np.array_equal(a, b))
        )
    if isinstance(a, Mapping) and isinstance(b, Mapping):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


class _Value:
    """Value equality for the frozen dataclasses below (``eq=False`` there): same type and every
    compared field equal, arrays element-wise. The hash uses the ``_hash_fields`` (scalars), so that
    equal objects hash alike."""

    _hash_fields: ClassVar[tuple[str, ...]] = ()

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return all(
            _equal(getattr(self, f.name), getattr(other, f.name))
            for f in dataclasses.fields(self)  # type: ignore[arg-type]
            if f.compare
        )

    def __hash__(self) -> int:
        return hash((type(self).__name__, *(getattr(self, name) for name in self._hash_fields)))


@dataclass(frozen=True, eq=False)
class Camera(_Value):
    """Pinhole camera with Mitsuba's conventions (``docs/CONVENTIONS.md``).

    origin, target, up: (3,) float64 read-only, world frame, scene units.
    fov: full field of view in degrees along ``fov_axis`` ("x" = image width, Mitsuba's default).
    width, height: image size in pixels. near, far: clip distances along the view axis, scene units.
    Invariant (checked by the scene reader): target != origin, up not parallel to the view axis.
    """

    origin: np.ndarray
    target: np.ndarray
    up: np.ndarray
    fov: float
    fov_axis: str
    width: int
    height: int
    near: float
    far: float

    _hash_fields = ("fov", "width", "height")

    def __post_init__(self) -> None:
        _freeze_arrays(self, "origin", "target", "up")

    @property
    def forward(self) -> np.ndarray:
        """(3,) float64 unit vector, world frame: the viewing direction (origin toward target)."""
        forward = self.target - self.origin
        unit: np.ndarray = forward / np.linalg.norm(forward)
        return unit

    @property
    def resolved_fov_axis(self) -> str:
        """``"x"`` or ``"y"``: resolves Mitsuba's ``smaller``/``larger``."""
        if self.fov_axis in ("x", "y"):
            return self.fov_axis
        wider_is_x = self.width >= self.height
        if self.fov_axis == "smaller":
            return "y" if wider_is_x else "x"
        return "x" if wider_is_x else "y"

    @property
    def fov_x(self) -> float:
        """Full horizontal field of view in degrees."""
        tx, _ = self.tan_half_fov
        return math.degrees(2.0 * math.atan(tx))

    @property
    def tan_half_fov(self) -> tuple[float, float]:
        """(tan(fov_x / 2), tan(fov_y / 2)): half extents of the image plane at unit distance."""
        t = math.tan(math.radians(self.fov) / 2.0)
        aspect = self.width / self.height
        if self.resolved_fov_axis == "x":
            return t, t / aspect
        return t * aspect, t


@dataclass(frozen=True, eq=False)
class Material(_Value):
    """Empirical material; k_* are (3,) float64 linear RGB reflection coefficients in [0, 1].

    specular: "phong" (R.V)^n or "blinn" (N.H)^n. normalization: "classic" = the lecture's / OpenGL's
    k_s (.)^n with no cos(theta_i); "physical" = the energy-normalised BRDF times cos(theta_i)
    (modified Phong of Lafortune & Willems: k_s (n+2)/2 (R.V)^n (N.L); Blinn-Phong: k_s (n+8)/8
    (N.H)^n (N.L)), which is what the Mitsuba side renders exactly.
    lighting: one of :data:`LIGHTING_MODES` (how the rasterizer lights it; the reference ignores it).
    k_m: (3,) float64 linear RGB perfect-specular (mirror) reflectance in [0, 1], or None (no mirror).
        The rasterizer adds k_m L_env(r) from a cube environment map (``localillum.environment``);
        the reference renders a pure mirror (k_d = k_s = 0) as Mitsuba's ``conductor`` with
        ``material = "none"`` and refuses k_m mixed with k_d or k_s (no additive BSDF there).
    """

    name: str
    k_a: np.ndarray
    k_d: np.ndarray
    k_s: np.ndarray
    shininess: float
    specular: str = "phong"
    normalization: str = "classic"
    two_sided: bool = False
    lighting: str = field(default="full", metadata=_NEW_FIELD)
    k_m: np.ndarray | None = field(default=None, metadata=_NEW_FIELD)

    _hash_fields = ("name", "shininess")

    def __post_init__(self) -> None:
        _freeze_arrays(self, "k_a", "k_d", "k_s", "k_m")


@dataclass(frozen=True, eq=False)
class Light(_Value):
    """One light source (units in the module docstring).

    intensity: (3,) float64 RGB (every array read-only); I_a for ambient, I_p otherwise, radiance L_e for area lights.
    position: (3,) world (point, spot, area centre) or None. direction: (3,) unit, world; the way
    the light travels (directional) or the spot axis; None otherwise.
    attenuation: (c1, c2, c3) of f_att = 1/(c1 + c2 d + c3 d^2); clamp: apply min(f_att, 1).
    cutoff: spot half-angle in degrees. falloff: "warn" (cos^exponent of the angle to the axis,
    inside the cutoff) or "linear" (Mitsuba's: 1 inside beam_width, linear in angle to 0 at cutoff).
    world_from_object: (4, 4) float64 placement of an area light's canonical rectangle [-1, 1]^2, normal +z.
    normal: (3,) unit world normal of an area light, or of one point sample of it (then the
    point emits I_p * max(0, normal . (-l)): a cosine lobe, front side only); None otherwise.
    attenuation_power: (a, n, b) of the lecture's general falloff f_att = 1/(a d^n + b), replacing
    ``attenuation`` (point and spot lights); None: the polynomial ``attenuation``.
    """

    kind: str
    intensity: np.ndarray
    position: np.ndarray | None = None
    direction: np.ndarray | None = None
    attenuation: tuple[float, float, float] = (0.0, 0.0, 1.0)
    clamp: bool = False
    cutoff: float = 180.0
    falloff: str = "warn"
    exponent: float = 0.0
    beam_width: float = 0.0
    world_from_object: np.ndarray | None = None
    normal: np.ndarray | None = None
    attenuation_power: tuple[float, float, float] | None = field(default=None, metadata=_NEW_FIELD)

    _hash_fields = ("kind",)

    def __post_init__(self) -> None:
        _freeze_arrays(self, "intensity", "position", "direction", "world_from_object", "normal")
        object.__setattr__(self, "attenuation", tuple(float(c) for c in self.attenuation))
        if self.attenuation_power is not None:
            power = tuple(float(c) for c in self.attenuation_power)
            object.__setattr__(self, "attenuation_power", power)

    @property
    def is_grey(self) -> bool:
        return bool(np.all(self.intensity == self.intensity[0]))


@dataclass(frozen=True, eq=False)
class Shape(_Value):
    """One shape in its canonical object frame, placed by ``world_from_object`` (4, 4) float64.

    center, p0, p1: (3,) float64 object frame (read-only), or None for the other kinds.

    Canonical forms follow Mitsuba: sphere (center, radius); rectangle [-1, 1]^2 at z = 0, normal
    +z; box [-1, 1]^3; disk of radius 1 at z = 0, normal +z; cylinder from p0 to p1 with radius,
    open ended; mesh from ``file`` (OBJ or PLY, absolute path after loading) or inline (``file``
    None): ``vertices`` (V, 3) float64 object frame, ``faces`` (F, 3) int64 triangles (the fan
    triangulation of the scene file's validated planar convex polygons, counter-clockwise seen from
    the front), ``normals`` (V, 3) float64 unit vertex normals or None; all read-only.
    """

    kind: str
    material: str
    world_from_object: np.ndarray
    center: np.ndarray | None = None
    radius: float = 1.0
    p0: np.ndarray | None = None
    p1: np.ndarray | None = None
    file: str | None = None
    flip_normals: bool = False
    name: str = ""
    vertices: np.ndarray | None = field(default=None, metadata=_NEW_FIELD)
    faces: np.ndarray | None = field(default=None, metadata=_NEW_FIELD)
    normals: np.ndarray | None = field(default=None, metadata=_NEW_FIELD)

    _hash_fields = ("kind", "material", "name")

    def __post_init__(self) -> None:
        _freeze_arrays(self, "world_from_object", "center", "p0", "p1", "vertices", "normals")
        if self.faces is not None:
            object.__setattr__(self, "faces", read_only(self.faces, np.int64))


@dataclass(frozen=True, eq=False)
class DepthCue(_Value):
    """The lecture's depth cueing I' = s0 I + (1 - s0) I_b.

    s0 goes linearly from ``s_front`` at view depth ``front`` to ``s_back`` at ``back`` (scene
    units along the view axis) and is held constant outside; ``colour`` is I_b (3,) linear RGB.
    power: (a, n, b) of the lecture's "fog = I/(a d^n + b)": then s0 = min(1, 1/(a d^n + b)) at view
    depth d instead of the linear ramp (front, back, s_front, s_back are not used); None: linear.
    """

    front: float
    back: float
    s_front: float = 1.0
    s_back: float = 0.0
    colour: np.ndarray = field(default_factory=lambda: np.zeros(3))
    power: tuple[float, float, float] | None = field(default=None, metadata=_NEW_FIELD)

    _hash_fields = ("front", "back")

    def __post_init__(self) -> None:
        _freeze_arrays(self, "colour")


@dataclass(frozen=True, eq=False)
class Environment(_Value):
    """The scene's light at infinity: a lat-long map (``localillum.latlong`` gives the direction
    convention, the lookup and the mean; docs/CONVENTIONS.md the units).

    file: the map's absolute path (an OpenEXR file; read once, never copied).
    digest: SHA-256 hex of the file's bytes as read (what the content hash uses, not the path).
    texels: (H, W, 3) float32 read-only linear RGB radiance [W m^-2 sr^-1] before ``scale``, row 0
        the top row of the file (toward the map's +y); not compared (``digest`` stands for it).
    scale: factor on every texel (Mitsuba's ``scale``), >= 0.
    world_from_map: (3, 3) float64 read-only rotation (orthogonal) from the map frame to the world
        (Mitsuba's ``to_world``; an environment at infinity has no position).
    visible: whether camera rays that leave the scene see the map (else they see ``background``;
        mirror rays see it either way).
    ambient: (3,) float64 read-only, derived: scale x the map's solid-angle mean, the part of the
        ambient I_a it contributes (what it stands for: ``localillum.latlong``).
    """

    file: str
    digest: str
    texels: np.ndarray = field(compare=False, repr=False)
    scale: float = 1.0
    world_from_map: np.ndarray = field(default_factory=lambda: np.eye(3))
    visible: bool = True
    ambient: np.ndarray = field(init=False, compare=False, repr=False)

    _hash_fields = ("digest", "scale", "visible")

    def __post_init__(self) -> None:
        texels = self.texels
        if not (isinstance(texels, np.ndarray) and texels.dtype == np.float32 and not texels.flags.writeable):
            texels = read_only(texels, np.float32)  # the map can be large: copied only when writable
        object.__setattr__(self, "texels", texels)
        object.__setattr__(self, "scale", float(self.scale))
        _freeze_arrays(self, "world_from_map")
        object.__setattr__(self, "ambient", read_only(self.scale * solid_angle_mean(texels)))

    def content(self) -> dict[str, Any]:
        """What the environment renders: the map by its bytes' digest, scale, rotation, visibility."""
        return {
            "map": {"sha256": self.digest, "suffix": Path(self.file).suffix.lower()},
            "scale": self.scale,
            "world_from_map": self.world_from_map,
            "visible": self.visible,
        }


@dataclass(frozen=True, eq=False)
class Scene(_Value):
    """A validated scene. ``source`` is the file it came from (or a label); not compared.

    materials: name -> material, read-only, in file order (the material ids of the renderer).
    background: (3,) float64 read-only linear RGB radiance behind everything.
    study_table: the file's ``[study]`` table (how the report studies the scene; the renderer
    ignores it), deep read-only; ``comparison.study.table.study_of`` validates it.
    environment: the light at infinity (:class:`Environment`) or None.
    """

    name: str
    description: str
    camera: Camera
    materials: Mapping[str, Material]
    shapes: tuple[Shape, ...]
    lights: tuple[Light, ...]
    depth_cue: DepthCue | None
    background: np.ndarray
    study_table: Mapping[str, Any] = field(default_factory=dict)
    source: str = field(default="<dict>", compare=False)
    environment: Environment | None = field(default=None, metadata=_NEW_FIELD)

    _hash_fields = ("name",)

    def __post_init__(self) -> None:
        _freeze_arrays(self, "background")
        object.__setattr__(self, "materials", MappingProxyType(dict(self.materials)))
        object.__setattr__(self, "shapes", tuple(self.shapes))
        object.__setattr__(self, "lights", tuple(self.lights))
        object.__setattr__(self, "study_table", freeze_table(self.study_table))

    @property
    def ambient_lights(self) -> np.ndarray:
        """(3,) sum of the ambient lights' I_a (the environment's part left out)."""
        total = np.zeros(3)
        for light in self.lights:
            if light.kind == "ambient":
                total = total + light.intensity
        return total

    @property
    def ambient(self) -> np.ndarray:
        """(3,) total ambient intensity I_a: the ambient lights plus the environment's solid-angle
        mean radiance (:attr:`Environment.ambient`)."""
        total = self.ambient_lights
        if self.environment is not None:
            total = total + self.environment.ambient
        return total

    def content(self) -> dict[str, Any]:
        """What the scene renders and studies, as plain values: every field of the camera, the
        materials, shapes, lights and depth cue, the background, the study table, the environment
        (its map by the SHA-256 of its bytes), and each mesh
        file by the SHA-256 of its bytes and its suffix (not its path, so that the hash does not
        depend on where the checkout is). Name, description and source are labels, left out."""
        shapes = []
        for shape in self.shapes:
            # Fields added later are left out at their default (localillum.hashing.HASH_OMIT_DEFAULT),
            # so the hashes of scenes that do not use them, and the caches keyed by them, stay valid.
            entry = {
                f.name: getattr(shape, f.name)
                for f in dataclasses.fields(shape)
                if not (f.metadata.get(HASH_OMIT_DEFAULT) and getattr(shape, f.name) is None)
            }
            if shape.file is not None:
                entry["file"] = {
                    "suffix": Path(shape.file).suffix.lower(),
                    "bytes": Path(shape.file).read_bytes(),
                }
            shapes.append(entry)
        content = {
            "camera": self.camera,
            "materials": dict(self.materials),
            "shapes": shapes,
            "lights": list(self.lights),
            "depth_cue": self.depth_cue,
            "background": self.background,
            "study": self.study_table,
        }
        if self.environment is not None:  # absent otherwise: older hashes stay valid
            content["environment"] = self.environment.content()
        return content

    def content_hash(self) -> str:
        """:func:`~localillum.hashing.stable_hash` of :meth:`content` (64 hex characters)."""
        return stable_hash(self.content())

    def with_camera(self, **changes: Any) -> Scene:
        """A copy with some camera fields replaced (e.g. ``width=64, height=64``)."""
        return dataclasses.replace(self, camera=dataclasses.replace(self.camera, **changes))
