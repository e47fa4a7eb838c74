"""Gouraud shading as it was before the per-pixel blend went component-major (issue 20), kept
verbatim as the oracle of ``tests/localillum/test_shading_speed.py``: the rewrite claims the same
bits. It calls the unchanged helpers of ``localillum.shading``."""

from __future__ import annotations

import numpy as np

from localillum.framebuffer import FrameBuffer
from localillum.parallel import for_chunks, take_rows
from localillum.rasterizer import Fragments
from localillum.shading import (
    ShadingContext,
    _flip,
    _pixel_normals,
    _quad_colours,
    _signed,
    _unique,
    _vertex_light,
)


def shade_gouraud_v1(fragments: Fragments, context: ShadingContext, target: FrameBuffer) -> None:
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

    def work(part: slice) -> None:
        b, rows = bary[part], inverse[part]
        L = np.einsum("pk,pkc->pc", b, take_rows(corner_colour, rows))
        n = None
        if aovs:
            n = _signed(
                _pixel_normals(take_rows(world.faces, face[part]), b, face[part], context), flip[rows]
            )
        if quad_row is not None:
            q = quad_row[part]
            inside = q >= 0
            if np.any(inside):
                L[inside] = quad_colour[q[inside]]
        target.write(part, L, n)

    for_chunks(face.size, work, context.settings.threads)
