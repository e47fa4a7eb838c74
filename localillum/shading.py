"""Shading (stage 6.3): flat, Gouraud and Phong shading over the rasterizer's fragments.

* flat: one colour per triangle, lit once with the face's geometric normal at its centroid
  (``flat_at = "centroid"``), or with the vertex normal at its first/last vertex (OpenGL's
  provoking vertex is the last one).
* gouraud: the illumination model is evaluated at the vertices (vertex normals), the colours are
  interpolated with the fragment barycentrics (perspective-correct like OpenGL, or screen-linear
  like a scan-line shader).
* phong: the vertex normals are interpolated and renormalised, the model is evaluated per pixel.

Faces of two-sided materials seen from behind are lit with the flipped normal (OpenGL's two-sided
lighting); one-sided faces seen from behind (only visible with culling off) keep their normal.

The lecture's lighting optimisations that act here (``docs/optimisations.md``): per-material
``lighting`` (1: "unlit" draws k_d, "ambient" k_a I_a, "baked" interpolates colours computed once
at the vertices, all without the light loop); ``one_sided_lighting`` (6: back-facing points get
k_a I_a only, and Gouraud skips its second pass for flipped corners); precomputed static lighting
(8: ``context.static``: ambient + diffuse interpolated from the vertices, only the specular term
evaluated per frame).
Each shader works in chunks of fragments and hands every chunk's radiance and normals to the
:class:`~localillum.framebuffer.FrameBuffer` at once (output fused into shading); empty pixels
keep the background the frame buffer was allocated with.

Precision: float64 throughout. The illumination model (``localillum.illumination``) is float64;
per-pixel positions, normals and view vectors feed it, and its specular power n amplifies
their relative rounding error n-fold (n up to hundreds): float32 inputs would put the golden
images' rtol 1e-5 at risk for little gain, since the model's own float64 passes dominate.
The stored results are float32 (see ``framebuffer``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .database import WorldGeometry, face_normals
from .framebuffer import FrameBuffer
from .frozen import lock_arrays
from .illumination import illuminate
from .parallel import for_chunks, take_rows
from .rasterizer import Fragments
from .scanline import QuadWeights
from .scene import Light
from .settings import RenderSettings
from .shadows import Shadowing
from .static_lighting import StaticLighting

__all__ = ["SHADING", "ShadingContext", "shade"]


@dataclass(frozen=True, eq=False)
class ShadingContext:
    """What every shader needs besides the fragments.

    world: the world geometry that was rasterized. lights: expanded lights (no ambient, no area).
    ambient: (3,) float64 I_a. eye_world: (3,) float64 camera position. to_camera: (3,) float64
    unit vector from the scene towards the camera (the non-local viewer's constant v).
    front_facing: (F,) bool per world face. settings: the render settings.
    world_from_raster: (3, 3) float64 map of a raster position (x, y, 1) [pixels] to the world
        direction of its camera ray, scaled so that its component along the view axis is 1: the
        surface point of a pixel is eye + depth * direction (exact for perspective-correct
        interpolation, cheaper than interpolating positions).
    width: image width in pixels (to turn flat pixel indices into raster positions).
    shadowing: per-light visibility (``settings.shadows``), or None: no shadows.
    static: precomputed ambient + diffuse at the vertices (optimisation 8), or None.
    bake: the vertex colours of "baked" materials (a :class:`StaticLighting`), or None.
    quads: scan-line weights of the fragments inside quads (``interpolation = "scanline"``,
        :mod:`localillum.scanline`), or None: every fragment uses its triangle's weights.
    """

    world: WorldGeometry
    lights: tuple[Light, ...]
    ambient: np.ndarray
    eye_world: np.ndarray
    to_camera: np.ndarray
    front_facing: np.ndarray
    settings: RenderSettings
    world_from_raster: np.ndarray
    width: int
    shadowing: Shadowing | None = None
    static: StaticLighting | None = None
    bake: StaticLighting | None = None
    quads: QuadWeights | None = None

    def __post_init__(self) -> None:
        lock_arrays(self)  # value semantics: the arrays are read-only (localillum.frozen)


def _normalize(vectors: np.ndarray) -> np.ndarray:
    """Rows of (N, 3) ``vectors`` scaled to unit length, in place; zero rows stay zero."""
    return _normalized(vectors)[0]


def _normalized(vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_normalize` and the (N,) bool mask of the rows left non-zero: the rows of finite
    length > 1e-300 (a scaled row has a component of at least 1/sqrt(3)); where a length
    overflowed (rows beyond 1e154), the rows are tested one by one."""
    length = np.sqrt(np.einsum("ij,ij->i", vectors, vectors))
    ok = length > 1e-300
    np.divide(vectors, np.where(ok, length, 1.0)[:, None], out=vectors)
    if not ok.all():
        vectors[~ok] = 0.0
    if np.isinf(length).any():
        ok = np.any(vectors, axis=1)
    return vectors, ok


def _view_vectors(
    p_world: np.ndarray, context: ShadingContext
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """v for each point (local viewer) or the one constant v (non-local viewer)."""
    if context.settings.local_viewer:
        return _normalize(context.eye_world - p_world), None
    return None, context.to_camera


def _flip(faces: np.ndarray, context: ShadingContext) -> np.ndarray:
    if not context.world.materials.two_sided.any():
        return np.zeros(faces.shape, dtype=bool)
    mats = context.world.face_material[faces]
    flip: np.ndarray = context.world.materials.two_sided[mats] & ~context.front_facing[faces]
    return flip


# Lighting mode codes (index into scene.LIGHTING_MODES).
_FULL, _UNLIT, _BAKED, _AMBIENT = range(4)


def _static_colour(
    source: StaticLighting | None, corners: np.ndarray, bary: np.ndarray, flip: np.ndarray
) -> np.ndarray | None:
    """Stored ambient + diffuse interpolated at points with corner vertices (N, 3) and weights
    (N, 3); the back-side colours where ``flip``."""
    if source is None:
        return None
    colour = _interpolate(source.front, corners, bary)
    if source.back is not None and flip.any():
        colour[flip] = _interpolate(source.back, corners[flip], bary[flip])
    return colour


def _light(
    p: np.ndarray,
    n: np.ndarray,
    face: np.ndarray,
    context: ShadingContext,
    flip: np.ndarray,
    stored: np.ndarray | None = None,
    baked: np.ndarray | None = None,
    ambient_only: np.ndarray | None = None,
    visibility: np.ndarray | None = None,
) -> np.ndarray:
    """(N, 3) radiance at N points on world faces ``face``.

    stored: (N, 3) ambient + diffuse from ``context.static`` (then only specular is evaluated);
    baked: (N, 3) colours of "baked" materials; ambient_only: (N,) bool points lit by k_a I_a
    only (one-sided lighting of back faces); visibility: (N, L) shadows to use instead of
    ``context.shadowing`` (precomputed). None: not used.
    """
    world = context.world
    mats = world.face_material[face]
    codes = world.materials.lighting_codes()[mats]
    full = codes == _FULL
    if ambient_only is not None:
        full &= ~ambient_only
    if full.all():
        return _illuminate_full(p, n, face, mats, context, flip, stored, visibility)
    out = np.empty(p.shape)
    table = world.materials
    rest = ~full
    out[rest] = table.k_a[mats[rest]] * context.ambient
    unlit = codes == _UNLIT
    out[unlit] = table.k_d[mats[unlit]]
    is_baked = codes == _BAKED
    if is_baked.any():
        assert baked is not None
        out[is_baked] = baked[is_baked]
    if full.any():
        pick = np.flatnonzero(full)
        out[pick] = _illuminate_full(
            p[pick],
            n[pick],
            face[pick],
            mats[pick],
            context,
            flip[pick],
            None if stored is None else stored[pick],
            None if visibility is None else visibility[pick],
        )
    return out


def _illuminate_full(
    p: np.ndarray,
    n: np.ndarray,
    face: np.ndarray,
    mats: np.ndarray,
    context: ShadingContext,
    flip: np.ndarray,
    stored: np.ndarray | None,
    visibility: np.ndarray | None,
) -> np.ndarray:
    settings = context.settings
    v, v_constant = _view_vectors(p, context)
    if visibility is None and context.shadowing is not None:
        visibility = context.shadowing.visibility(p, face)
    L = illuminate(
        p,
        n,
        v,
        mats,
        context.world.materials,
        context.lights,
        context.ambient,
        two_sided_flip=flip,
        v_constant=v_constant,
        check_finite=False,
        visibility=visibility,
        light_constants=settings.light_constants,
        skip_zero_specular=settings.skip_zero_specular,
        terms="all" if stored is None else "specular",
    )
    if stored is not None:
        L += stored
    return L


def _interpolate(values: np.ndarray, corners: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """Sum_k bary[:, k] * values[corners[:, k]] for (P, 3) corners and (P, 3) bary."""
    interpolated: np.ndarray = np.einsum("pk,pkc->pc", bary, take_rows(values, corners))
    return interpolated


def _unique(ids: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """np.unique(ids, return_inverse=True) for ids in range(size), in O(len(ids) + size), no sort."""
    used = np.zeros(size, dtype=bool)
    used[ids] = True
    unique = np.flatnonzero(used)
    remap = np.empty(size, dtype=np.int64)
    remap[unique] = np.arange(unique.size)
    return unique, remap[ids]


def _surface_points(pixel: np.ndarray, depth: np.ndarray, context: ShadingContext) -> np.ndarray:
    """(P, 3) world points seen at pixel centres ``pixel`` (flat indices) at view depth ``depth``:
    eye + depth * M (x, y, 1). Elementwise per component: a (P, 3) x (3, 3) matmul would go to
    BLAS, whose own threads ignore ``settings.threads``."""
    x = (pixel % context.width) + 0.5
    y = (pixel // context.width) + 0.5
    m = context.world_from_raster
    p = np.empty((pixel.size, 3))
    column = np.empty(pixel.size)
    for c in range(3):
        np.multiply(x, m[c, 0], out=column)
        column += m[c, 1] * y
        column += m[c, 2]
        column *= depth
        np.add(column, context.eye_world[c], out=p[:, c])
    return p


def _blend(table: np.ndarray, rows: np.ndarray, bary: np.ndarray) -> np.ndarray:
    """(P, 3) sum_k bary[:, k] * table[k, :, rows]: the corner values of a component-major
    (3 corners, 3 components, M) ``table`` at its columns ``rows`` (P,), blended with the weights
    bary (P, 3). The same operations in the same order as ``_interpolate``'s einsum (its sum
    runs k = 0, 1, 2 from the left), on (P,) columns: 9 gathers of 8 bytes and 9 passes instead
    of a (P, 3, 3) gather and einsum's strided loop, about twice as fast."""
    out = np.empty((rows.size, 3))
    weights = (bary[:, 0], bary[:, 1], bary[:, 2])
    column, term = np.empty(rows.size), np.empty(rows.size)
    for c in range(3):
        np.take(table[0, c], rows, out=column)
        column *= weights[0]
        for k in (1, 2):
            np.take(table[k, c], rows, out=term)
            term *= weights[k]
            column += term
        out[:, c] = column
    return out


def _pixel_normals(
    corners: np.ndarray, bary: np.ndarray, face: np.ndarray, context: ShadingContext
) -> np.ndarray:
    """Interpolated, renormalised vertex normals; the face normal where they cancel."""
    return _renormalised(_interpolate(context.world.n_world, corners, bary), face, context)


def _renormalised(interpolated: np.ndarray, face: np.ndarray, context: ShadingContext) -> np.ndarray:
    """Interpolated vertex normals (P, 3) of points on world faces ``face`` (P,), renormalised
    (in place); the face normal where they cancel."""
    world = context.world
    n, ok = _normalized(interpolated)
    degenerate = ~ok
    if np.any(degenerate):
        n_face, _ = face_normals(world.p_world, world.faces[face[degenerate]])
        n[degenerate] = n_face
    return n


def _signed(n: np.ndarray, flip: np.ndarray) -> np.ndarray:
    """n with the rows of back-facing two-sided faces negated (in place)."""
    if flip.any():
        n[flip] *= -1.0
    return n


def shade_flat(fragments: Fragments, context: ShadingContext, target: FrameBuffer) -> None:
    face = fragments.face
    world = context.world
    unique_faces, inverse = _unique(face, world.faces.shape[0])
    corners = world.faces[unique_faces]
    where = context.settings.flat_at
    if where == "centroid":
        p = world.p_world[corners].mean(axis=1)
        n, _ = face_normals(world.p_world, corners)
    else:
        vertex = corners[:, 0 if where == "first" else 2]
        p, n = world.p_world[vertex], world.n_world[vertex]
    flip = _flip(unique_faces, context)
    third = np.full(corners.shape, 1.0 / 3.0)
    stored = _static_colour(context.static, corners, third, flip)
    baked = _static_colour(context.bake, corners, third, flip)
    ambient_only = ~context.front_facing[unique_faces] if context.settings.one_sided_lighting else None
    colour = _light(
        p,
        n,
        unique_faces,
        context,
        flip,
        stored,
        baked,
        ambient_only,
        _stored_visibility(context, corners, third),
    )
    n_face = np.where(flip[:, None], -n, n) if context.settings.aovs else None

    def work(part: slice) -> None:
        rows = inverse[part]
        target.write(part, take_rows(colour, rows), None if n_face is None else take_rows(n_face, rows))

    for_chunks(face.size, work, context.settings.threads)


def _stored_visibility(context: ShadingContext, corners: np.ndarray, bary: np.ndarray) -> np.ndarray | None:
    """Vertex shadows stored with the static lighting, interpolated (N, L); None if there are none."""
    static = context.static
    if static is None or static.visibility is None:
        return None
    stored: np.ndarray = np.einsum("pk,pkl->pl", bary, static.visibility[corners])
    return stored


def _vertex_light(vertices: np.ndarray, faces: np.ndarray, context: ShadingContext, flip: bool) -> np.ndarray:
    """(K, 3) radiance at world vertices (K,) owned by world faces (K,), flipped normals if ``flip``."""
    world = context.world
    flips = np.full(vertices.shape[0], flip)
    stored = baked = visibility = None
    if context.static is not None:
        source = context.static.back if flip and context.static.back is not None else context.static.front
        stored = source[vertices]
        if context.static.visibility is not None:
            visibility = context.static.visibility[vertices]
    if context.bake is not None:
        bake = context.bake.back if flip and context.bake.back is not None else context.bake.front
        baked = bake[vertices]
    return _light(
        world.p_world[vertices],
        world.n_world[vertices],
        faces,
        context,
        flips,
        stored,
        baked,
        None,
        visibility,
    )


def shade_gouraud(fragments: Fragments, context: ShadingContext, target: FrameBuffer) -> None:
    face, bary = fragments.face, fragments.bary
    world = context.world
    unique_faces, inverse = _unique(face, world.faces.shape[0])
    corners = world.faces[unique_faces]  # (Fu, 3)
    # Light each vertex once; corners of back-facing two-sided faces again with flipped normals.
    one_sided = context.settings.one_sided_lighting
    back_faces = ~context.front_facing[unique_faces] if one_sided else np.zeros(unique_faces.shape, bool)
    # One-sided lighting lights only the vertices of front faces; back faces get k_a I_a.
    lit_corners = corners[~back_faces] if one_sided else corners
    vertices, vertex_inverse = _unique(lit_corners.reshape(-1), world.p_world.shape[0])
    owner = np.zeros(vertices.shape[0], dtype=np.int64)
    owner[vertex_inverse] = np.repeat(unique_faces[~back_faces] if one_sided else unique_faces, 3)
    vertex_colour = _vertex_light(vertices, owner, context, False)
    corner_colour = np.empty((*corners.shape, 3))
    corner_colour[~back_faces] = vertex_colour[vertex_inverse.reshape(-1, 3)]
    if back_faces.any():
        mats = world.face_material[unique_faces[back_faces]]
        corner_colour[back_faces] = (world.materials.k_a[mats] * context.ambient)[:, None, :]
    flip = _flip(unique_faces, context) & ~back_faces
    if np.any(flip):
        flipped_corners = corners[flip].reshape(-1)
        flipped_faces = np.repeat(unique_faces[flip], 3)
        corner_colour[flip] = _vertex_light(flipped_corners, flipped_faces, context, True).reshape(-1, 3, 3)
    aovs = context.settings.aovs
    quad_row, quad_colour = _quad_colours(fragments, context, flip[inverse])
    # Component-major (corner, component, face) tables of the faces seen, blended per pixel.
    colour_table = np.ascontiguousarray(corner_colour.transpose(1, 2, 0))
    normal_table = np.ascontiguousarray(world.n_world[corners].transpose(1, 2, 0)) if aovs else None

    def work(part: slice) -> None:
        b, rows = bary[part], inverse[part]
        L = _blend(colour_table, rows, b)
        n = None
        if normal_table is not None:
            n = _signed(_renormalised(_blend(normal_table, rows, b), face[part], context), flip[rows])
        if quad_row is not None:
            q = quad_row[part]
            inside = q >= 0
            if np.any(inside):
                L[inside] = quad_colour[q[inside]]
        target.write(part, L, n)

    for_chunks(face.size, work, context.settings.threads)


def _quad_rows(
    fragments: Fragments, context: ShadingContext, flipped: np.ndarray
) -> tuple[np.ndarray | None, QuadWeights | None]:
    """(fragment -> row of ``context.quads`` or -1 (P,) int64, the quads) for the scan-line mode;
    fragments of flipped (back side of two-sided) faces keep their triangle weights."""
    quads = context.quads
    if quads is None or quads.rows.size == 0:
        return None, None
    keep = ~flipped[quads.rows]
    quad_row = np.full(fragments.face.size, -1, dtype=np.int64)
    quad_row[quads.rows[keep]] = np.flatnonzero(keep)
    return quad_row, quads


def _quad_colours(
    fragments: Fragments, context: ShadingContext, flipped: np.ndarray
) -> tuple[np.ndarray | None, np.ndarray]:
    """Gouraud in the scan-line mode: each quad corner lit once (as a vertex of the quad's face),
    the colours combined with the edge-then-span weights. Returns (fragment -> row or -1, (M, 3)
    radiance per quad row)."""
    quad_row, quads = _quad_rows(fragments, context, flipped)
    if quad_row is None or quads is None:
        return None, np.zeros((0, 3))
    world = context.world
    vertices, inverse = _unique(quads.corners.reshape(-1), world.p_world.shape[0])
    owner = np.zeros(vertices.shape[0], dtype=np.int64)
    owner[inverse] = np.repeat(fragments.face[quads.rows], 4)
    colour = _light(
        world.p_world[vertices],
        world.n_world[vertices],
        owner,
        context,
        np.zeros(vertices.shape[0], dtype=bool),
    )
    return quad_row, np.einsum("mk,mkc->mc", quads.weights, colour[inverse.reshape(-1, 4)])


def shade_phong(fragments: Fragments, context: ShadingContext, target: FrameBuffer) -> None:
    face, bary = fragments.face, fragments.bary
    world = context.world
    perspective = context.settings.interpolation == "perspective"
    quad_row, quads = _quad_rows(fragments, context, _flip(face, context))

    def work(part: slice) -> None:
        f, b = face[part], bary[part]
        corners = take_rows(world.faces, f)
        if perspective:
            p = _surface_points(fragments.pixel[part], fragments.depth[part], context)
        else:  # the scan-line artefact interpolates positions screen-linearly too
            p = _interpolate(world.p_world, corners, b)
        n = _pixel_normals(corners, b, f, context)
        if quad_row is not None and quads is not None:
            q = quad_row[part]
            inside = q >= 0
            if np.any(inside):
                # quads kept whole: normals and positions edge-then-span over the four corners
                rows = np.flatnonzero(inside)
                c, w = quads.corners[q[inside]], quads.weights[q[inside]]
                p[rows] = _interpolate(world.p_world, c, w)
                n_quad = _normalize(_interpolate(world.n_world, c, w))
                good = np.any(n_quad, axis=1)  # where the corner normals cancel: the triangle's
                n[rows[good]] = n_quad[good]
        flip = _flip(f, context)
        ambient_only = ~context.front_facing[f] if context.settings.one_sided_lighting else None
        L = _light(
            p,
            n,
            f,
            context,
            flip,
            _static_colour(context.static, corners, b, flip),
            _static_colour(context.bake, corners, b, flip),
            ambient_only,
            _stored_visibility(context, corners, b),
        )
        target.write(part, L, _signed(n, flip))

    for_chunks(face.size, work, context.settings.threads)


SHADING = {"flat": shade_flat, "gouraud": shade_gouraud, "phong": shade_phong}


def shade(fragments: Fragments, context: ShadingContext, target: FrameBuffer) -> None:
    """Shade every fragment into ``target`` (dispatch on ``context.settings.shading``)."""
    SHADING[context.settings.shading](fragments, context, target)
