"""Mirror term in GLSL: ``localillum.environment``'s lookup of a cube environment map.

The six faces of each mirror shape's map are six layers of an ``RGBA32F`` 2D array texture,
rendered by GL from the shape's centre with the face cameras of ``environment.face_camera``
(``environment_pass``); face k looks along ``lightview.CUBE_FACES[k]``. The lookup is
``environment.environment_lookup`` written again: the face of the direction's largest absolute
component (ties to the lower axis), the direction projected by that face camera's own rotation
and tan(fov / 2), the four nearest texel centres blended bilinearly with clamping at the face
border, fetched with ``texelFetch`` (GL's own cube-map sampling uses its face table and its own
filter weights; ``texelFetch`` reads the texels the NumPy lookup reads). GL rows are bottom-up:
NumPy row j is GL row N - 1 - j. The normal and the point are interpolated from the vertices
(whatever the shading mode), v is the unit vector to the eye (or the constant direction to the
camera for a non-local viewer), r = 2 (n.v) n - v, and the term is k_m L_env(r).

With ``aov`` a lookup that reads a texel flagged in ``u_env_band`` (a texel next to a face-id
change or a shadow-edge band in the map's own render) sets the band flag.
"""

from __future__ import annotations

import numpy as np

from localillum.camera import view_from_world
from localillum.environment import face_camera

__all__ = ["environment_source", "environment_uniforms"]


def environment_uniforms(resolution: int) -> tuple[np.ndarray, tuple[float, float]]:
    """((18, 4) float32 view rotation rows of the six face cameras, (tan_x, tan_y)), as
    ``environment._face_rotations`` and ``environment_lookup`` compute them."""
    rows = np.zeros((18, 4))
    for k in range(6):
        rows[3 * k : 3 * k + 3, :3] = view_from_world(face_camera(np.zeros(3), k, 1))[:3, :3]
    tan_x, tan_y = face_camera(np.zeros(3), 0, resolution).tan_half_fov
    return rows.astype(np.float32), (float(tan_x), float(tan_y))


def environment_source(local_viewer: bool, aov: bool) -> str:
    """GLSL ``vec3 mirror_term(vec3 n, vec3 p, bool flip, float layer, inout float band)``: world
    frame n (interpolated, unnormalised) and p; layer: the shape's first array layer (< 0: none)."""
    view = (
        "    vec3 to_eye = u_eye_world - p;\n"
        "    float dist = length(to_eye);\n"
        "    if (!(dist > 0.0)) return vec3(0.0);\n"
        "    vec3 v = to_eye / dist;\n"
        if local_viewer
        else "    vec3 v = u_to_camera;\n"
    )
    band = ""
    if aov:
        band = (
            "    float flagged = max(max(texelFetch(u_env_band, ivec3(int(x0), int(n - 1.0 - y0), layer), 0).r,\n"
            "        texelFetch(u_env_band, ivec3(int(x1), int(n - 1.0 - y0), layer), 0).r),\n"
            "        max(texelFetch(u_env_band, ivec3(int(x0), int(n - 1.0 - y1), layer), 0).r,\n"
            "        texelFetch(u_env_band, ivec3(int(x1), int(n - 1.0 - y1), layer), 0).r));\n"
            "    band = max(band, flagged > 0.0 ? 1.0 : 0.0);\n"
        )
    return (
        "uniform sampler2DArray u_env;\n"
        + ("uniform sampler2DArray u_env_band;\n" if aov else "")
        + "uniform vec4 u_env_rot[18];\n"
        "uniform vec3 u_env_info;   // tan_x, tan_y, N\n"
        "uniform vec3 u_k_m;\n"
        "uniform vec3 u_eye_world;\n"
        "uniform vec3 u_to_camera;\n"
        "vec3 env_texel(float row, float col, int layer, float n) {\n"
        "    return texelFetch(u_env, ivec3(int(col), int(n - 1.0 - row), layer), 0).rgb;\n"
        "}\n"
        "vec3 env_lookup(float base, vec3 d, inout float band) {\n"
        "    vec3 a = abs(d);\n"
        "    int axis = (a.x >= a.y && a.x >= a.z) ? 0 : (a.y >= a.z ? 1 : 2);\n"
        "    float component = axis == 0 ? d.x : (axis == 1 ? d.y : d.z);\n"
        "    int face = 2 * axis + (component < 0.0 ? 1 : 0);\n"
        "    vec3 v = vec3(dot(u_env_rot[3 * face].xyz, d), dot(u_env_rot[3 * face + 1].xyz, d),\n"
        "                  dot(u_env_rot[3 * face + 2].xyz, d));\n"
        "    float depth = -v.z;\n"
        "    if (!(depth > 0.0)) return vec3(0.0);\n"
        "    float n = u_env_info.z;\n"
        "    float x = (v.x / depth / u_env_info.x + 1.0) * (n / 2.0) - 0.5;\n"
        "    float y = (1.0 - v.y / depth / u_env_info.y) * (n / 2.0) - 0.5;\n"
        "    x = clamp(x, 0.0, n - 1.0);\n"
        "    y = clamp(y, 0.0, n - 1.0);\n"
        "    float x0 = min(floor(x), n - 1.0), y0 = min(floor(y), n - 1.0);\n"
        "    float x1 = min(x0 + 1.0, n - 1.0), y1 = min(y0 + 1.0, n - 1.0);\n"
        "    float fx = x - x0, fy = y - y0;\n"
        "    int layer = int(base) + face;\n"
        + band
        + "    vec3 top = env_texel(y0, x0, layer, n) * (1.0 - fx) + env_texel(y0, x1, layer, n) * fx;\n"
        "    vec3 bottom = env_texel(y1, x0, layer, n) * (1.0 - fx) + env_texel(y1, x1, layer, n) * fx;\n"
        "    return top * (1.0 - fy) + bottom * fy;\n"
        "}\n"
        "vec3 mirror_term(vec3 n, vec3 p, bool flip, float layer, inout float band) {\n"
        "    if (layer < 0.0) return vec3(0.0);\n"
        "    if (flip) n = -n;\n"
        "    float len = length(n);\n"
        "    if (!(len > 1e-12)) return vec3(0.0);\n"
        "    n /= len;\n" + view + "    vec3 r = 2.0 * dot(n, v) * n - v;\n"
        "    return u_k_m * env_lookup(layer, r, band);\n"
        "}\n"
    )
