"""Pieces of the camera pass's fragment shader (``shading_glsl``): depth cueing, the light-map
lookup (``radiosity.storage.lightmap_lookup``'s bilinear rule) and the precise point of
high-exponent Phong highlights (double-precision barycentrics from the unsnapped vertices)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .shading_glsl import ProgramSpec

__all__ = ["CUE", "lightmap_lookup", "precise_point_source"]


def _offset(spec: ProgramSpec, name: str) -> int:
    return dict(spec.offsets)[name]


#: depth_cue(L, depth) and cue_s0(depth) per cue mode ("none", "linear", "power").
CUE = {
    "none": "vec3 depth_cue(vec3 L, float depth) { return L; }\nfloat cue_s0(float depth) { return 1.0; }\n",
    "linear": """
uniform vec4 u_cue_planes;   // front, back, s_front, s_back
uniform vec3 u_cue_colour;
float cue_s0(float depth) {
    float t = clamp((depth - u_cue_planes.x) / (u_cue_planes.y - u_cue_planes.x), 0.0, 1.0);
    return u_cue_planes.z + (u_cue_planes.w - u_cue_planes.z) * t;
}
vec3 depth_cue(vec3 L, float depth) { float s0 = cue_s0(depth); return s0 * L + (1.0 - s0) * u_cue_colour; }
""",
    "power": """
uniform vec4 u_cue_planes;   // a, n, b of s0 = min(1, 1 / (a d^n + b))
uniform vec3 u_cue_colour;
float cue_s0(float depth) {
    float d = max(depth, 0.0);
    float dn = d > 0.0 ? pow(d, u_cue_planes.y) : (u_cue_planes.y == 0.0 ? 1.0 : 0.0);
    return min(1.0, 1.0 / max(u_cue_planes.x * dn + u_cue_planes.z, 1e-30));
}

vec3 depth_cue(vec3 L, float depth) { float s0 = cue_s0(depth); return s0 * L + (1.0 - s0) * u_cue_colour; }
""",
}


def precise_point_source(spec: ProgramSpec) -> str:
    """GLSL ``bool precise_point(int drawn, inout dvec3 pd, inout dvec3 nd)``: the eye-space point
    and unit normal of the pixel centre on drawn face ``drawn``, in double precision: homogeneous
    barycentrics of ``gl_FragCoord`` from the corners' clip coordinates (perspective-correct, or
    screen-linear), the corners' positions and normals stored as float32 hi + lo pairs."""
    stride = spec.vertex_stride

    def fetch(name: str, index: str) -> str:
        hi, lo = _offset(spec, f"{name}_hi"), _offset(spec, f"{name}_lo")
        return (
            f"dvec3(texelFetch(u_vertex_table, {index} * {stride} + {hi}).xyz)"
            f" + dvec3(texelFetch(u_vertex_table, {index} * {stride} + {lo}).xyz)"
        )

    weights = "dvec3 b = (q * w) / dot(q, w);" if spec.screen else "dvec3 b = q / (q.x + q.y + q.z);"
    return (
        "uniform dmat4 u_clip_d;   // clip_from_world of this sample frame\n"
        "uniform dmat4 u_view_d;   // view_from_world\n"
        "uniform vec2 u_viewport;  // frame size in pixels\n"
        "bool precise_point(int drawn, inout dvec3 pd, inout dvec3 nd) {\n"
        "    vec4 c = texelFetch(u_face_table, drawn * 2 + 1);\n"
        "    int v0 = int(c.x), v1 = int(c.y), v2 = int(c.z);\n"
        f"    dvec3 P0 = {fetch('pos', 'v0')};\n"
        f"    dvec3 P1 = {fetch('pos', 'v1')};\n"
        f"    dvec3 P2 = {fetch('pos', 'v2')};\n"
        "    dvec4 h0 = u_clip_d * dvec4(P0, 1.0lf), h1 = u_clip_d * dvec4(P1, 1.0lf);\n"
        "    dvec4 h2 = u_clip_d * dvec4(P2, 1.0lf);\n"
        "    dvec2 ndc = dvec2(gl_FragCoord.xy) / dvec2(u_viewport) * 2.0lf - 1.0lf;\n"
        "    dvec3 r0 = dvec3(h0.x, h1.x, h2.x), r1 = dvec3(h0.y, h1.y, h2.y), w = dvec3(h0.w, h1.w, h2.w);\n"
        "    dvec3 c0 = cross(r1, w), c1 = cross(w, r0), c2 = cross(r0, r1);\n"
        "    double det = dot(r0, c0);\n"
        "    if (abs(det) < 1e-300lf) return false;\n"
        "    dvec3 q = (c0 * ndc.x + c1 * ndc.y + c2) / det;\n"
        f"    {weights}\n"
        "    dvec3 pw = b.x * P0 + b.y * P1 + b.z * P2;\n"
        f"    dvec3 nw = b.x * ({fetch('nrm', 'v0')}) + b.y * ({fetch('nrm', 'v1')})\n"
        f"        + b.z * ({fetch('nrm', 'v2')});\n"
        "    double len = length(nw);\n"
        "    if (!(len > 1e-300lf)) return false;\n"
        "    pd = (u_view_d * dvec4(pw, 1.0lf)).xyz;\n"
        "    nd = dmat3(u_view_d) * (nw / len);\n"
        "    return true;\n"
        "}\n"
    )


def lightmap_lookup(spec: ProgramSpec) -> list[str]:
    r = spec.lightmap_resolution
    scale = " / v_w" if spec.screen else ""
    return [
        f"    vec3 b = v_bary{scale};",
        f"    float x = clamp(b.y * {r:.1f} - 0.5, 0.0, {r - 1:.1f});",
        f"    float y = clamp(b.z * {r:.1f} - 0.5, 0.0, {r - 1:.1f});",
        f"    int ia = min(int(floor(x)), {max(r - 2, 0)});",
        f"    int ib = min(int(floor(y)), {max(r - 2, 0)});",
        "    float fa = x - float(ia), fb = y - float(ib);",
        f"    int ia1 = min(ia + 1, {r - 1}), ib1 = min(ib + 1, {r - 1});",
        f"    int tex = drawn * {r * r};",
        f"    vec3 t00 = texelFetch(u_lightmap, tex + ia * {r} + ib).rgb;",
        f"    vec3 t10 = texelFetch(u_lightmap, tex + ia1 * {r} + ib).rgb;",
        f"    vec3 t01 = texelFetch(u_lightmap, tex + ia * {r} + ib1).rgb;",
        f"    vec3 t11 = texelFetch(u_lightmap, tex + ia1 * {r} + ib1).rgb;",
        "    vec3 lm = (1.0 - fa) * (1.0 - fb) * t00 + fa * (1.0 - fb) * t10 + (1.0 - fa) * fb * t01 + fa * fb * t11;",
        "    if (front_side) L += lm;",
    ]
