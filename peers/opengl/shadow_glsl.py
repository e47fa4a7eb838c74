"""Shadow-map lookups in GLSL: ``localillum.shadows``' comparison rule, texel for texel.

The depth of every light view (``localillum.shadow_frames``) lives in one layer of a
``GL_R32F`` 2D array texture, rendered by GL (``shadow_pass``); GL rows are bottom-up, so texel
(column i, row j) of the NumPy map (row 0 at the top) is GL texel (i, H - 1 - j). The lookup is
``shadows._lookup`` written again in GLSL: the receiver's plane depth on the ray of each texel
looked at (closed form of ``LightView.plane_depth_coefficients``), minus the slope-scaled bias
texel * (c + s tan theta) (tan clamped at 10), compared with the stored depth; k x k taps one
texel apart, each a bilinear blend of 2 x 2 comparisons, summed as (1 - f, 1, ..., 1, f) lerps;
clamped texel indices at the map's border. Cube maps (point lights, wide spots, area samples)
pick the face of the dominant axis in the cube frame (ties to the lower axis), a skipped face
is lit, a spot's perspective map lights points behind its eye.

With ``aov`` the lookup also reports the *band*: whether the comparisons over the footprint
widened by one texel on each side ((k + 3) x (k + 3) texels) are not all equal, i.e. whether the
point lies within one texel of a shadow edge in the map, where the float32 GL and float64 NumPy
rasterizations of the light view may decide a texel differently (``validation``).
"""

from __future__ import annotations

import numpy as np

from localillum.shadow_frames import ShadowFrames, ViewFrame

__all__ = ["SHADOW_KINDS", "VEC4_PER_VIEW", "shadow_source", "shadow_uniforms", "view_list"]

#: vec4 uniforms per light view (see :func:`shadow_uniforms`).
VEC4_PER_VIEW = 8
SHADOW_KINDS = ("orthographic", "perspective", "cube")


def view_list(frames: tuple[ShadowFrames, ...]) -> list[ViewFrame | None]:
    """Every view of every light in order (six per cube, None for a skipped face)."""
    return [view for light in frames for view in light.views]


def shadow_uniforms(frames: tuple[ShadowFrames, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(views (8 V, 4), lights (4 L, 4)) float32 uniform tables; rendered views get consecutive
    array layers in :func:`view_list` order."""
    views = view_list(frames)
    table = np.zeros((VEC4_PER_VIEW * max(len(views), 1), 4))
    layer = 0
    for index, view in enumerate(views):
        row = table[VEC4_PER_VIEW * index : VEC4_PER_VIEW * (index + 1)]
        if view is None:
            row[7, 0] = -1.0
            continue
        row[0:3] = view.view_from_world[:3]
        row[3:6] = view.raster_from_world
        sx, sy = view.clip_from_view[0, 0], view.clip_from_view[1, 1]
        row[6] = (2.0 / (view.width * sx), -2.0 / (view.height * sy), view.width, view.height)
        row[7, :2] = (layer, 1.0 if view.projection == "perspective" else 0.0)
        layer += 1
    lights = np.zeros((4 * max(len(frames), 1), 4))
    first = 0
    for index, light in enumerate(frames):
        row = lights[4 * index : 4 * (index + 1)]
        if light.position is not None:
            row[0, :3] = light.position
        row[0, 3] = first
        row[1:4, :3] = light.cube_from_world
        row[1, 3] = SHADOW_KINDS.index(light.kind)
        first += len(light.views)
    return table.astype(np.float32), lights.astype(np.float32)


def shadow_source(kinds: tuple[str, ...], view_count: int, kernel: int, aov: bool) -> str:
    """GLSL ``void shadow_visibility(vec3 p, vec3 n, out float vis[L], inout float band)``.

    kinds: per light its map kind (SHADOW_KINDS); p: world point, n: unit world face normal.
    """
    radius = kernel // 2
    lo, hi = (-radius - 1, radius + 2) if aov else (-radius, radius + 1)
    lines = [
        f"uniform vec4 u_views[{VEC4_PER_VIEW * max(view_count, 1)}];",
        f"uniform vec4 u_shadow[{4 * max(len(kinds), 1)}];",
        "uniform sampler2DArray u_shadow_maps;",
        "uniform vec2 u_bias;",
        "uniform int u_shadow_count;",
        "float shadow_view(int v, vec3 p, vec3 n, float cos_theta, inout float band) {",
        f"    int o = {VEC4_PER_VIEW} * v;",
        "    vec4 info = u_views[o + 7];",
        "    if (info.x < 0.0) return 1.0;",
        "    vec4 r0 = u_views[o], r1 = u_views[o + 1], r2 = u_views[o + 2];",
        "    vec3 p_view = vec3(dot(r0.xyz, p) + r0.w, dot(r1.xyz, p) + r1.w, dot(r2.xyz, p) + r2.w);",
        "    vec3 n_view = vec3(dot(r0.xyz, n), dot(r1.xyz, n), dot(r2.xyz, n));",
        "    float d = -p_view.z;",
        "    vec4 m0 = u_views[o + 3], m1 = u_views[o + 4], m2 = u_views[o + 5];",
        "    vec3 h = vec3(dot(m0.xyz, p) + m0.w, dot(m1.xyz, p) + m1.w, dot(m2.xyz, p) + m2.w);",
        "    vec2 xy = h.xy / (h.z > 0.0 ? h.z : 1.0);",
        "    vec4 g_info = u_views[o + 6];",
        "    bool perspective = info.y > 0.5;",
        "    vec2 g = vec2(n_view.x * g_info.x, n_view.y * g_info.y);",
        "    float base = 0.0;",
        "    if (perspective) base = dot(n_view, p_view) / (d > 0.0 ? d : 1.0);",
        "    else g *= abs(n_view.z) > 1e-12 ? 1.0 / n_view.z : 0.0;",
        "    float texel = g_info.x * (perspective ? abs(d) : 1.0);",
        "    float c = clamp(abs(cos_theta), 1e-6, 1.0);",
        "    float tan_theta = min(sqrt(1.0 - c * c) / c, 10.0);",
        "    float bias = texel * (u_bias.x + u_bias.y * tan_theta);",
        f"    float cap = texel * {radius + 2.0:.1f} * 10.0;",
        "    vec2 t = xy - 0.5;",
        "    vec2 f0 = floor(t);",
        "    vec2 f = t - f0;",
        "    int layer = int(info.x);",
        "    float first_row = 0.0, last_row = 0.0, middle = 0.0;",
        "    float any_lit = 0.0, any_dark = 0.0;",
        f"    for (int b = {lo}; b <= {hi}; b++) {{",
        "        float row = clamp(f0.y + float(b), 0.0, g_info.w - 1.0);",
        "        float dy = row + 0.5 - xy.y;",
        "        float first = 0.0, last = 0.0, inner = 0.0;",
        f"        for (int a = {lo}; a <= {hi}; a++) {{",
        "            float col = clamp(f0.x + float(a), 0.0, g_info.z - 1.0);",
        "            float dx = col + 0.5 - xy.x;",
        "            float slope = g.y * dy + g.x * dx;",
        "            float delta = slope;",
        "            if (perspective) {",
        "                float den = slope + base;",
        "                delta = abs(den) > 1e-12 ? -d * slope / den : 0.0;",
        "            }",
        "            delta = clamp(delta, -cap, cap) - bias;",
        "            float stored = texelFetch(u_shadow_maps,"
        " ivec3(int(col), int(g_info.w - 1.0 - row), layer), 0).r - d;",
        "            float lit = stored >= delta ? 1.0 : 0.0;",
        "            any_lit = max(any_lit, lit);",
        "            any_dark = max(any_dark, 1.0 - lit);",
        f"            if (a == {-radius}) first = lit;",
        f"            else if (a == {radius + 1}) last = lit;",
        f"            else if (a > {-radius} && a < {radius + 1}) inner += lit;",
        "        }",
        "        float across = first + f.x * (last - first) + inner;",
        f"        if (b == {-radius}) first_row = across;",
        f"        else if (b == {radius + 1}) last_row = across;",
        f"        else if (b > {-radius} && b < {radius + 1}) middle += across;",
        "    }",
        "    band = max(band, any_lit * any_dark);",
        f"    return (first_row + f.y * (last_row - first_row) + middle) / {float(kernel * kernel):.1f};",
        "}",
        "",
        f"void shadow_visibility(vec3 p, vec3 n, out float vis[{max(len(kinds), 1)}], inout float band) {{",
        f"    for (int i = 0; i < {max(len(kinds), 1)}; i++) vis[i] = 1.0;",
        # One loop over the lights with the map kind as data (not unrolled per light: llvmpipe
        # compiles an unrolled lookup per light, minutes for 16 area samples).
        "    for (int i = 0; i < u_shadow_count; i++) {",
        "        vec4 s0 = u_shadow[4 * i];",
        "        int first = int(s0.w);",
        "        int kind = int(u_shadow[4 * i + 1].w);",
        "        vec3 to_light = s0.xyz - p;",
        "        float dist = length(to_light);",
        "        float cos_theta = dot(n, to_light) / (dist > 0.0 ? dist : 1.0);",
        f"        vec4 r2 = u_views[{VEC4_PER_VIEW} * first + 2];",
        "        bool inside = true;",
        "        int v = first;",
        "        if (kind == 0) cos_theta = dot(n, r2.xyz);",
        "        else if (kind == 1) inside = -(dot(r2.xyz, p) + r2.w) > 0.0;",
        "        else {",
        "            vec3 q = -to_light;",
        "            vec3 local = vec3(dot(u_shadow[4 * i + 1].xyz, q), dot(u_shadow[4 * i + 2].xyz, q),"
        " dot(u_shadow[4 * i + 3].xyz, q));",
        "            vec3 a = abs(local);",
        "            int axis = (a.x >= a.y && a.x >= a.z) ? 0 : (a.y >= a.z ? 1 : 2);",
        "            float component = axis == 0 ? local.x : (axis == 1 ? local.y : local.z);",
        "            v = first + 2 * axis + (component < 0.0 ? 1 : 0);",
        "        }",
        "        vis[i] = inside ? shadow_view(v, p, n, cos_theta, band) : 1.0;",
        "    }",
        "}",
        "",
    ]
    return "\n".join(lines)
