"""The camera pass's GLSL programs: flat, Gouraud and Phong shading with every raster feature.

One program per :class:`ProgramSpec` (what is compiled in; values are uniforms). Geometry comes
as world-frame vertices (``gl_Vertex``, ``gl_Normal``) with the view matrix as modelview and the
reversed-Z clip matrix as projection (``render``). Data the NumPy side precomputed per vertex or
per face is read with ``texelFetch`` from buffer textures (``tables``):

* ``u_vertex_table`` per world vertex (index ``gl_VertexID``, or attribute ``a_vertex`` in a
  triangle soup): vertex visibility per light, static ambient + diffuse (front, back), stored
  radiosity, the normal of Gouraud's owner face;
* ``u_face_table`` per drawn face (index ``u_first + gl_PrimitiveID``): unit world face normal
  and environment-map layer, the three corner vertex ids;
* ``u_lightmap``: the light-map texels of each drawn face.

Shading follows ``localillum.shading``: Phong interpolates normals, positions and vertex data
and lights per fragment; Gouraud lights the vertices (with their visibility) and interpolates the
colours, vertex data that the frame buffer adds per fragment (radiosity) interpolated beside
them; flat lights each face once at ``flat_at`` (a soup whose corners carry the lit point).
Then, as ``framebuffer.FrameBuffer.write``: stored radiosity and emission on front faces, depth
cueing, and the mirror term k_m L_env(r) scaled by the cue's s0 (``environment_glsl``).
Screen-linear interpolation multiplies every smooth varying by w and divides per fragment.
"""

from __future__ import annotations

from dataclasses import dataclass

from .environment_glsl import environment_source
from .fragment_glsl import CUE, lightmap_lookup, precise_point_source
from .illumination_glsl import illuminate_source
from .shadow_glsl import shadow_source

__all__ = ["ProgramSpec", "program_sources"]


@dataclass(frozen=True)
class ProgramSpec:
    """Everything compiled into one camera-pass program.

    lights: the expanded lights (their kinds and flags are compiled in; ``light_key``).
    shading: "flat" / "gouraud" / "phong"; screen: screen-linear interpolation; soup: the
    vertices are a triangle soup with corner attributes (flat shading, light maps).
    specular: None / "phong" / "blinn"; physical: physical normalisation; lighting: "full",
    "unlit" or "ambient"; terms: "all" or "specular" (static lighting).
    visibility: "none", "map" (shadow-map lookups), "vertex" (``u_vertex_table``);
    flat_visibility: "mean" or "first"/"last" (the vertex a flat face's visibility is read at).
    shadow_kinds: per light its map kind (map mode); views: number of light views; kernel: PCF k.
    static: stored ambient + diffuse; static_back: a back-side table exists.
    indirect: "none" / "vertex" / "lightmap"; lightmap_resolution: R.
    mirror: the material adds k_m L_env(r); cue: "none" / "linear" / "power".
    two_sided: material lit on its back; vertex_stride, offsets: ``tables`` layout; aov: also
    write (drawn face, view depth, band flags) to output 1. precise: Phong of a high exponent
    (``view_setup.PRECISE_SHININESS``): the fragment's barycentrics, point and normal recomputed
    in double precision from the unsnapped vertices (as the NumPy rasterizer's attribute planes)
    and the lobe in double (``illumination_glsl``); GL's own float32 interpolation is off by
    ~1e-6 in the barycentrics, which an exponent of 1000 turns into 1e-4 of the radiance.
    """

    lights: tuple
    local_viewer: bool
    shading: str
    screen: bool
    soup: bool
    specular: str | None
    physical: bool
    lighting: str
    terms: str
    visibility: str
    flat_visibility: str
    shadow_kinds: tuple[str, ...]
    views: int
    kernel: int
    static: bool
    static_back: bool
    indirect: str
    lightmap_resolution: int
    mirror: bool
    cue: str
    two_sided: bool
    vertex_stride: int
    offsets: tuple[tuple[str, int], ...]
    aov: bool
    precise: bool = False


_HEADER = "#version 330 compatibility\n"


def _header(spec: ProgramSpec) -> str:
    return _HEADER + ("#extension GL_ARB_gpu_shader_fp64 : require\n" if spec.precise else "")


def _offset(spec: ProgramSpec, name: str) -> int:
    return dict(spec.offsets)[name]


def _light_count(spec: ProgramSpec) -> int:
    return max(len(spec.lights), 1)


def _vertex_fetch(spec: ProgramSpec, vid: str, name: str) -> str:
    return f"texelFetch(u_vertex_table, {vid} * {spec.vertex_stride} + {_offset(spec, name)})"


def _visibility_from_table(spec: ProgramSpec, vid: str, target: str) -> list[str]:
    lines = []
    for i in range(len(spec.lights)):
        lines.append(
            f"    {target}[{i}] = texelFetch(u_vertex_table, {vid} * {spec.vertex_stride}"
            f" + {_offset(spec, 'vis') + i // 4})[{i % 4}];"
        )
    return lines


def _common_uniforms(spec: ProgramSpec) -> str:
    lines = [
        "uniform samplerBuffer u_vertex_table;",
        "uniform samplerBuffer u_face_table;",
        "uniform samplerBuffer u_lightmap;",
        "uniform int u_first;",
        "uniform bool u_two_sided;",
        "uniform vec3 u_emission;",
    ]
    return "\n".join(lines) + "\n"


def _vertex_shader(spec: ProgramSpec) -> str:
    n_lights = _light_count(spec)
    vertex_lit = spec.shading != "phong"
    interp = "flat" if spec.shading == "flat" else "smooth"
    parts = [_header(spec), _common_uniforms(spec)]
    if vertex_lit:
        parts.append(
            illuminate_source(spec.lights, spec.local_viewer, spec.specular, spec.physical, terms=spec.terms)
        )
        if spec.visibility == "map":
            parts.append(shadow_source(spec.shadow_kinds, spec.views, spec.kernel, spec.aov))
    parts.append(
        "in vec3 a_lit_p;\nin vec3 a_lit_n;\nin vec3 a_bary;\nin float a_vertex;\n"
        "out float v_w;\nout float v_depth;\n"
    )
    if vertex_lit:
        parts.append(f"{interp} out vec3 v_front;\n{interp} out vec3 v_back;\nout float v_band;\n")
    else:
        parts.append("out vec3 v_p;\nout vec3 v_n;\n")
        if spec.visibility == "vertex":
            parts.append(f"out vec4 v_vis[{(n_lights + 3) // 4}];\n")
        if spec.static:
            parts.append("out vec3 v_static_front;\nout vec3 v_static_back;\n")
    if spec.visibility == "map" or spec.mirror:
        parts.append("out vec3 v_pw;\n")
    if spec.mirror:
        parts.append("out vec3 v_nw;\n")
    if spec.indirect == "vertex":
        parts.append("out vec3 v_indirect;\n")
    if spec.indirect == "lightmap":
        parts.append("out vec3 v_bary;\n")
    vid = "int(a_vertex)" if spec.soup else "gl_VertexID"
    body = [
        "void main() {",
        "    vec4 p_eye = gl_ModelViewMatrix * gl_Vertex;",
        "    gl_Position = ftransform();",
        f"    float k = {'gl_Position.w' if spec.screen else '1.0'};",
        "    v_w = k;",
        "    v_depth = -p_eye.z;",
        f"    int vid = {vid};",
    ]
    if spec.visibility == "map" or spec.mirror:
        body.append("    v_pw = k * gl_Vertex.xyz;")
    if spec.mirror:
        body.append("    v_nw = k * gl_Normal;")
    if spec.indirect == "vertex":
        body.append(f"    v_indirect = k * {_vertex_fetch(spec, 'vid', 'radiosity')}.rgb;")
    if spec.indirect == "lightmap":
        body.append("    v_bary = k * a_bary;")
    if vertex_lit:
        body += _vertex_lighting(spec)
    else:
        body += ["    v_p = k * p_eye.xyz;", "    v_n = k * (gl_NormalMatrix * gl_Normal);"]
        if spec.visibility == "vertex":
            body.append(f"    float vis[{n_lights}];")
            body += _visibility_from_table(spec, "vid", "vis")
            for j in range((n_lights + 3) // 4):
                comps = [f"vis[{min(4 * j + c, n_lights - 1)}]" for c in range(4)]
                body.append(f"    v_vis[{j}] = k * vec4({', '.join(comps)});")
        if spec.static:
            body.append(f"    v_static_front = k * {_vertex_fetch(spec, 'vid', 'static_front')}.rgb;")
            back = "static_back" if spec.static_back else "static_front"
            body.append(f"    v_static_back = k * {_vertex_fetch(spec, 'vid', back)}.rgb;")
    body.append("}")
    return "".join(parts) + "\n".join(body) + "\n"


def _vertex_lighting(spec: ProgramSpec) -> list[str]:
    """Gouraud (each vertex) or flat (each soup corner, the face's lit point) lighting."""
    n_lights = _light_count(spec)
    flat = spec.shading == "flat"
    lines = [f"    float vis[{n_lights}];", "    float band = 0.0;"]
    for i in range(n_lights):
        lines.append(f"    vis[{i}] = 1.0;")
    if flat:
        lines += [
            "    vec3 p_world = a_lit_p;",
            "    vec3 p_lit = (gl_ModelViewMatrix * vec4(a_lit_p, 1.0)).xyz;",
            "    vec3 n = gl_NormalMatrix * a_lit_n;",
            "    int drawn = gl_VertexID / 3;",
            "    vec4 corners = texelFetch(u_face_table, drawn * 2 + 1);",
        ]
    else:
        lines += [
            "    vec3 p_world = gl_Vertex.xyz;",
            "    vec3 p_lit = p_eye.xyz;",
            "    vec3 n = gl_NormalMatrix * gl_Normal;",
        ]
    if spec.visibility == "map":
        normal = (
            "texelFetch(u_face_table, drawn * 2).xyz"
            if flat
            else f"{_vertex_fetch(spec, 'vid', 'owner')}.xyz"
        )
        lines.append(f"    shadow_visibility(p_world, {normal}, vis, band);")
    elif spec.visibility == "vertex":
        if flat and spec.flat_visibility == "mean":
            for i in range(len(spec.lights)):
                texel = _offset(spec, "vis") + i // 4
                fetch = [
                    f"texelFetch(u_vertex_table, int(corners.{c}) * {spec.vertex_stride} + {texel})[{i % 4}]"
                    for c in "xyz"
                ]
                lines.append(f"    vis[{i}] = ({fetch[0]} + {fetch[1]} + {fetch[2]}) / 3.0;")
        else:
            corner = {"first": "x", "last": "z"}.get(spec.flat_visibility, "x")
            source = f"int(corners.{corner})" if flat else "vid"
            lines += _visibility_from_table(spec, source, "vis")
    stored_front = stored_back = "vec3(0.0)"
    if spec.static:
        back = "static_back" if spec.static_back else "static_front"
        if flat:

            def mean(name: str) -> str:
                fetch = [
                    f"texelFetch(u_vertex_table, int(corners.{c}) * {spec.vertex_stride} + {_offset(spec, name)}).rgb"
                    for c in "xyz"
                ]
                return f"(({fetch[0]} + {fetch[1]} + {fetch[2]}) / 3.0)"

            stored_front, stored_back = mean("static_front"), mean(back)
        else:
            stored_front = f"{_vertex_fetch(spec, 'vid', 'static_front')}.rgb"
            stored_back = f"{_vertex_fetch(spec, 'vid', back)}.rgb"
    if spec.lighting == "unlit":
        front = back = "u_k_d"
    elif spec.lighting == "ambient":
        front = back = "u_k_a * u_ambient"
    else:
        front = f"illuminate(p_lit, n, vis) + {stored_front}"
        back = f"(u_two_sided ? illuminate(p_lit, -n, vis) + {stored_back} : vec3(0.0))"
    lines += [f"    v_front = k * ({front});", f"    v_back = k * ({back});", "    v_band = band;"]
    return lines


def _fragment_shader(spec: ProgramSpec) -> str:
    n_lights = _light_count(spec)
    vertex_lit = spec.shading != "phong"
    interp = "flat" if spec.shading == "flat" else "smooth"
    parts = [_header(spec), _common_uniforms(spec), CUE[spec.cue]]
    if not vertex_lit:
        parts.append(
            illuminate_source(
                spec.lights,
                spec.local_viewer,
                spec.specular,
                spec.physical,
                terms=spec.terms,
                precise=spec.precise,
            )
        )
        if spec.precise:
            parts.append(precise_point_source(spec))
        if spec.visibility == "map":
            parts.append(shadow_source(spec.shadow_kinds, spec.views, spec.kernel, spec.aov))
    if spec.mirror:
        parts.append(environment_source(spec.local_viewer, spec.aov))
    parts.append("in float v_w;\nin float v_depth;\n")
    if vertex_lit:
        parts.append(f"{interp} in vec3 v_front;\n{interp} in vec3 v_back;\nin float v_band;\n")
    else:
        parts.append("in vec3 v_p;\nin vec3 v_n;\n")
        if spec.visibility == "vertex":
            parts.append(f"in vec4 v_vis[{(n_lights + 3) // 4}];\n")
        if spec.static:
            parts.append("in vec3 v_static_front;\nin vec3 v_static_back;\n")
    if spec.visibility == "map" or spec.mirror:
        parts.append("in vec3 v_pw;\n")
    if spec.mirror:
        parts.append("in vec3 v_nw;\n")
    if spec.indirect == "vertex":
        parts.append("in vec3 v_indirect;\n")
    if spec.indirect == "lightmap":
        parts.append("in vec3 v_bary;\n")
    parts.append("layout(location = 0) out vec4 o_colour;\n")
    if spec.aov:
        parts.append("layout(location = 1) out vec4 o_aux;\n")
    body = [
        "void main() {",
        "    float band = 0.0;",
        "    int drawn = u_first + gl_PrimitiveID;",
        "    bool front_side = gl_FrontFacing;",
    ]
    if vertex_lit:
        body += ["    vec3 L = (front_side || !u_two_sided) ? v_front : v_back;"]
        if spec.screen:
            body.append("    L /= v_w;")
        body.append("    band = max(band, v_band > 0.0 ? 1.0 : 0.0);")
    else:
        body += _phong_body(spec)
    if spec.indirect == "vertex":
        body.append(f"    if (front_side) L += v_indirect{' / v_w' if spec.screen else ''};")
    elif spec.indirect == "lightmap":
        body += lightmap_lookup(spec)
    body += [
        "    if (front_side) L += u_emission;",
        "    L = depth_cue(L, v_depth);",
    ]
    if spec.mirror:
        scale = " / v_w" if spec.screen else ""
        body += [
            f"    vec3 env_term = mirror_term(v_nw{scale}, v_pw{scale}, !front_side && u_two_sided,"
            " texelFetch(u_face_table, drawn * 2).w, band);",
            "    L += cue_s0(v_depth) * env_term;",
        ]
    body.append("    o_colour = vec4(L, 1.0);")
    if spec.aov:
        body.append("    o_aux = vec4(float(drawn), v_depth, band, 0.0);")
    body.append("}")
    return "".join(parts) + "\n".join(body) + "\n"


def _phong_body(spec: ProgramSpec) -> list[str]:
    n_lights = _light_count(spec)
    scale = " / v_w" if spec.screen else ""
    lines = [
        f"    vec3 p = v_p{scale};",
        f"    vec3 n = v_n{scale};",
        "    float length_n = length(n);",
        "    n = length_n > 0.0 ? n / length_n : vec3(0.0);",
        "    bool flip = u_two_sided && !front_side;",
        "    if (flip) n = -n;",
    ]
    if spec.precise:
        lines += [
            "    dvec3 pd = dvec3(p), nd = dvec3(n);",
            "    if (precise_point(drawn, pd, nd)) {",
            "        if (flip) nd = -nd;",
            "        p = vec3(pd);",
            "        n = vec3(nd);",
            "    }",
        ]
    lines += [
        f"    float vis[{n_lights}];",
    ]
    for i in range(n_lights):
        lines.append(f"    vis[{i}] = 1.0;")
    if spec.visibility == "map":
        lines.append(
            f"    shadow_visibility(v_pw{scale}, texelFetch(u_face_table, drawn * 2).xyz, vis, band);"
        )
    elif spec.visibility == "vertex":
        for i in range(len(spec.lights)):
            lines.append(f"    vis[{i}] = v_vis[{i // 4}][{i % 4}]{scale};")
    if spec.lighting == "unlit":
        lines.append("    vec3 L = u_k_d;")
    elif spec.lighting == "ambient":
        lines.append("    vec3 L = u_k_a * u_ambient;")
    else:
        lines.append("    vec3 L = illuminate(p, n, vis" + (", pd, nd);" if spec.precise else ");"))
        if spec.static:
            lines.append(f"    L += (flip ? v_static_back : v_static_front){scale};")
    return lines


def program_sources(spec: ProgramSpec) -> tuple[str, str]:
    """(vertex, fragment) GLSL sources of ``spec``."""
    return _vertex_shader(spec), _fragment_shader(spec)
