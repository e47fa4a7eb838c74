"""GLSL pipeline: our illumination model (``localillum.illumination``) as GLSL 3.30, in eye space.

The program implements R.V and N.H, classic and physical normalisation, clamped attenuation, both
spot falloffs, cosine lobes, any number of lights (a uniform array, up to the uniform budget:
~680 lights on llvmpipe), depth cueing with any s_front / s_back, two-sided lighting and
screen-linear interpolation. Phong shading lights per fragment; Gouraud lights per vertex; flat
lights once per face at ``flat_at`` (per-corner attributes of a triangle soup, see
``buffers.vertex_data``). The source is generated per light structure and material model (values
stay uniforms): llvmpipe executes both sides of a branch, so a generic shader was 2.4x slower at
1080p.

This shader is a second, independent implementation of the model on purpose (like the Mitsuba
BSDFs and the closed forms in the tests): it shares no code with ``localillum.illumination``, so
that agreement between the two is evidence rather than tautology.
"""

from __future__ import annotations

import math

import numpy as np

from localillum.database import MaterialTable
from localillum.scene import Light, Scene
from localillum.settings import RenderSettings

from .context import GL, Context

__all__ = [
    "AUX_FRAGMENT",
    "AUX_VERTEX",
    "VEC4_PER_LIGHT",
    "illuminate_source",
    "light_uniforms",
    "prepare_programs",
    "program",
    "set_material",
    "shader_sources",
    "uniform_location",
]

#: vec4 uniforms per light in the GLSL program (see :func:`light_uniforms`).
VEC4_PER_LIGHT = 6


def illuminate_source(
    lights: tuple[Light, ...], local_viewer: bool, specular: str | None, physical: bool
) -> str:
    """GLSL ``vec3 illuminate(vec3 p, vec3 n)``: our model, eye space, specialised at compile time.

    The light kinds, flags and the material's specular model are compiled in (llvmpipe runs
    both sides of every branch on a SIMD vector of pixels, so a generic shader pays for every
    feature of every light); all values stay uniforms (``u_lights``, see :func:`light_uniforms`).
    specular: None (k_s = 0), "phong" (R.V) or "blinn" (N.H).
    """
    lines = [
        f"uniform vec4 u_lights[{VEC4_PER_LIGHT * max(len(lights), 1)}];",
        "uniform vec3 u_ambient, u_k_a, u_k_d, u_k_s;",
        "uniform float u_shininess;",
        "// L = k_a I_a + sum f_att spot lobe I_p [k_d (n.l)^+ + specular]",
        "vec3 illuminate(vec3 p, vec3 n) {",
        "    vec3 v = " + ("normalize(-p);" if local_viewer else "vec3(0.0, 0.0, 1.0);"),
        "    vec3 L = u_k_a * u_ambient;",
        "    vec3 l; float w; float nl;",
    ]
    # Lobe factors written again on purpose (not localillum.radiometry): GL is an independent check.
    if specular == "phong":
        lobe_base = "max(2.0 * nl * dot(n, v) - dot(l, v), 0.0)"
        factor = "(u_shininess + 2.0) / 2.0 * nl"
    else:
        lobe_base = "(length(l + v) < 1e-12 ? 0.0 : max(dot(n, l + v) / length(l + v), 0.0))"
        factor = "(u_shininess + 8.0) / 8.0 * nl"
    reflected = "u_k_d * nl"
    if specular is not None:
        lobe = f"(u_shininess == 0.0 ? 1.0 : pow({lobe_base}, u_shininess))"
        reflected += f" + u_k_s * ({lobe}{' * ' + factor if physical else ''})"
    for i, light in enumerate(lights):
        k = VEC4_PER_LIGHT * i
        lines.append(f"    // light {i}: {light.kind}")
        if light.kind == "directional":
            lines += [f"    l = u_lights[{k}].xyz;", "    w = 1.0;"]
        else:
            lines += [
                f"    {{ vec3 to_light = u_lights[{k}].xyz - p;",
                "      float d = length(to_light);",
                "      l = d < 1e-12 ? vec3(0.0) : to_light / d;",
                f"      w = 1.0 / max(dot(u_lights[{k + 2}].xyz, vec3(1.0, d, d * d)), 1e-30);",
            ]
            if light.clamp:
                lines.append("      w = min(w, 1.0);")
            if light.kind == "spot" and light.cutoff < 180.0:
                lines.append(f"      float cos_theta = dot(-l, u_lights[{k + 3}].xyz);")
                if light.falloff == "warn":
                    power = (
                        f" * pow(max(cos_theta, 0.0), u_lights[{k + 3}].w)" if light.exponent != 0.0 else ""
                    )
                    lines.append(f"      w = cos_theta < u_lights[{k + 4}].x ? 0.0 : w{power};")
                else:
                    lines += [
                        f"      vec4 cone = u_lights[{k + 4}];",
                        "      w *= cos_theta <= cone.x ? 0.0 : cos_theta >= cone.w ? 1.0 :",
                        (
                            "           clamp((cone.y - acos(clamp(cos_theta, -1.0, 1.0)))"
                            " / (cone.y - cone.z), 0.0, 1.0);"
                        ),
                    ]
            if light.normal is not None:
                lines.append(f"      w *= max(dot(u_lights[{k + 5}].xyz, -l), 0.0);")
            lines.append("    }")
        lines += [
            "    nl = dot(n, l);",
            f"    if (nl > 0.0) L += u_lights[{k + 1}].rgb * (w * ({reflected}));",
        ]
    lines += ["    return L;", "}", ""]
    return "\n".join(lines)


_DEPTH_CUE = """
uniform bool u_cue;
uniform vec4 u_cue_planes;   // front, back, s_front, s_back
uniform vec3 u_cue_colour;
vec3 depth_cue(vec3 L, float depth) {
    if (!u_cue) return L;
    float t = clamp((depth - u_cue_planes.x) / (u_cue_planes.y - u_cue_planes.x), 0.0, 1.0);
    float s0 = u_cue_planes.z + (u_cue_planes.w - u_cue_planes.z) * t;
    return s0 * L + (1.0 - s0) * u_cue_colour;
}
"""

_HEADER = "#version 330 compatibility\n"

# Screen-linear interpolation (settings.interpolation = "screen"): GL interpolates a * w and w
# perspective-correctly; their ratio is linear in window space, also across clipped edges (GL's
# 'noperspective' semantics). The 'noperspective' qualifier itself yields NaN on triangles that
# Mesa's draw module clips (seen with llvmpipe 22.3.6), hence the ratio.
_SCREEN = """
#define SCREEN_LINEAR @SCREEN@
"""

_PHONG_VERTEX = (
    _HEADER
    + _SCREEN
    + """
out vec3 v_p;
out vec3 v_n;
out float v_w;
out float v_depth;
void main() {
    vec4 p_eye = gl_ModelViewMatrix * gl_Vertex;
    gl_Position = ftransform();
    float k = SCREEN_LINEAR == 1 ? gl_Position.w : 1.0;
    v_p = k * p_eye.xyz;
    v_n = k * (gl_NormalMatrix * gl_Normal);
    v_w = k;
    v_depth = -p_eye.z;
}
"""
)

_PHONG_FRAGMENT = (
    _HEADER
    + _SCREEN
    + "@ILLUMINATE@"
    + _DEPTH_CUE
    + """
uniform bool u_two_sided;
in vec3 v_p;
in vec3 v_n;
in float v_w;
in float v_depth;
void main() {
    vec3 p = v_p, n = v_n;
#if SCREEN_LINEAR == 1
    p /= v_w;
    n /= v_w;
#endif
    float length_n = length(n);
    n = length_n > 0.0 ? n / length_n : vec3(0.0);
    if (u_two_sided && !gl_FrontFacing) n = -n;
    gl_FragColor = vec4(depth_cue(illuminate(p, n), v_depth), 1.0);
}
"""
)

# Gouraud: lit per vertex (both sides for two-sided materials), colours interpolated.
# Flat: the same, with the lit point and normal of the face as per-corner attributes and 'flat'.
_VERTEX_LIT_VERTEX = (
    _HEADER
    + _SCREEN
    + "@ILLUMINATE@"
    + """
uniform bool u_two_sided;
uniform bool u_lit_at_attribute;
in vec3 a_lit_p;
@INTERP@ out vec3 v_front;
@INTERP@ out vec3 v_back;
out float v_w;
out float v_depth;
void main() {
    vec4 p_eye = gl_ModelViewMatrix * gl_Vertex;
    vec3 p_lit = u_lit_at_attribute ? (gl_ModelViewMatrix * vec4(a_lit_p, 1.0)).xyz : p_eye.xyz;
    vec3 n = gl_NormalMatrix * gl_Normal;
    gl_Position = ftransform();
    float k = SCREEN_LINEAR == 1 ? gl_Position.w : 1.0;
    v_front = k * illuminate(p_lit, n);
    v_back = u_two_sided ? k * illuminate(p_lit, -n) : v_front;
    v_w = k;
    v_depth = -p_eye.z;
}
"""
)

_VERTEX_LIT_FRAGMENT = (
    _HEADER
    + _SCREEN
    + _DEPTH_CUE
    + """
@INTERP@ in vec3 v_front;
@INTERP@ in vec3 v_back;
in float v_w;
in float v_depth;
void main() {
    vec3 L = gl_FrontFacing ? v_front : v_back;
#if SCREEN_LINEAR == 1
    L /= v_w;
#endif
    gl_FragColor = vec4(depth_cue(L, v_depth), 1.0);
}
"""
)

# Geometry buffers: triangle id (gl_PrimitiveID restarts at 0 per draw call) and eye depth.
AUX_VERTEX = (
    _HEADER
    + """
out float v_depth;
void main() {
    v_depth = -(gl_ModelViewMatrix * gl_Vertex).z;
    gl_Position = ftransform();
}
"""
)

AUX_FRAGMENT = (
    _HEADER
    + """
uniform int u_first;
in float v_depth;
void main() {
    gl_FragColor = vec4(float(gl_PrimitiveID + u_first), v_depth, 0.0, 1.0);
}
"""
)


def shader_sources(
    settings: RenderSettings, lights: tuple[Light, ...], specular: str | None, physical: bool
) -> tuple[str, str]:
    """(vertex, fragment) GLSL sources for one material model (see :func:`illuminate_source`)."""
    flat = settings.shading == "flat"
    values = {
        "interp": "flat" if flat else "smooth",
        "screen": int(settings.interpolation == "screen" and not flat),
        "illuminate": illuminate_source(lights, settings.local_viewer, specular, physical),
    }

    def fill(template: str) -> str:
        for key, value in values.items():
            template = template.replace(f"@{key.upper()}@", str(value))
        return template

    if settings.shading == "phong":
        return fill(_PHONG_VERTEX), fill(_PHONG_FRAGMENT)
    return fill(_VERTEX_LIT_VERTEX), fill(_VERTEX_LIT_FRAGMENT)


def light_uniforms(lights: tuple[Light, ...], view: np.ndarray) -> np.ndarray:
    """(6 * max(1, N), 4) float32 packed eye-space light table of the GLSL program."""
    rotation = view[:3, :3]
    table = np.zeros((VEC4_PER_LIGHT * max(len(lights), 1), 4))
    for i, light in enumerate(lights):
        row = table[VEC4_PER_LIGHT * i : VEC4_PER_LIGHT * (i + 1)]
        row[1, :3] = light.intensity
        if light.kind == "directional":
            direction = np.asarray(light.direction, dtype=np.float64)
            row[0, :3] = rotation @ (-direction / np.linalg.norm(direction))
            continue
        row[0, :3] = view[:3, :3] @ light.position + view[:3, 3]
        row[0, 3] = 1.0
        row[1, 3] = 1.0 if light.clamp else 0.0
        row[2, :3] = light.attenuation
        if light.kind == "spot" and light.cutoff < 180.0:
            axis = np.asarray(light.direction, dtype=np.float64)
            row[2, 3] = 1.0 if light.falloff == "warn" else 2.0
            row[3, :3] = rotation @ (axis / np.linalg.norm(axis))
            row[3, 3] = light.exponent
            row[4] = (
                math.cos(math.radians(light.cutoff)),
                math.radians(light.cutoff),
                math.radians(light.beam_width),
                math.cos(math.radians(light.beam_width)),
            )
        if light.normal is not None:
            normal = np.asarray(light.normal, dtype=np.float64)
            row[5, :3] = rotation @ normal
            row[5, 3] = 1.0
    return table.astype(np.float32)


def uniform_location(program_id: int, name: str) -> int:
    """Location of uniform ``name`` in the linked program ``program_id`` (-1 if unused)."""
    return GL.glGetUniformLocation(program_id, name)


def _text(log: bytes | str) -> str:
    return log.decode(errors="replace") if isinstance(log, bytes) else str(log)


def _compile(kind: int, source: str) -> int:
    """A compiled shader object of ``kind``; RuntimeError with the driver's log on failure."""
    shader = GL.glCreateShader(kind)
    GL.glShaderSource(shader, source)
    GL.glCompileShader(shader)
    if not GL.glGetShaderiv(shader, GL.GL_COMPILE_STATUS):
        raise RuntimeError(f"GLSL compile error: {_text(GL.glGetShaderInfoLog(shader))}")
    return shader


def _link(vertex: str, fragment: str) -> int:
    """A linked program (attribute 6 = ``a_lit_p``); RuntimeError with the log on failure."""
    linked = GL.glCreateProgram()
    shaders = [_compile(GL.GL_VERTEX_SHADER, vertex), _compile(GL.GL_FRAGMENT_SHADER, fragment)]
    for shader in shaders:
        GL.glAttachShader(linked, shader)
    GL.glBindAttribLocation(linked, 6, "a_lit_p")
    GL.glLinkProgram(linked)
    if not GL.glGetProgramiv(linked, GL.GL_LINK_STATUS):
        raise RuntimeError(f"GLSL link error: {_text(GL.glGetProgramInfoLog(linked))}")
    for shader in shaders:
        GL.glDeleteShader(shader)
    return int(linked)


def program(context: Context, vertex: str, fragment: str) -> int:
    """The linked program of these sources, compiled once per context (llvmpipe compiles slowly)."""
    key = vertex + "\0" + fragment
    if key not in context.programs:
        context.programs[key] = _link(vertex, fragment)
    return context.programs[key]


def prepare_programs(
    context: Context,
    scene: Scene,
    settings: RenderSettings,
    lights: tuple[Light, ...],
    view: np.ndarray,
    materials: MaterialTable,
    drawn_materials: tuple[int, ...],
    soup: bool,
) -> dict[int, int]:
    """Link one program per material model and set its per-frame uniforms; {material: program}.

    view: (4, 4) float64 view_from_world. drawn_materials: indices into ``materials`` that are
    drawn. soup: the vertices carry the flat-shading lit point (``buffers.vertex_data``).
    """
    table = light_uniforms(lights, view)
    cue = scene.depth_cue
    programs: dict[int, int] = {}
    for m in drawn_materials:
        has_specular = bool(np.any(materials.k_s[m]))
        specular = ("blinn" if materials.blinn[m] else "phong") if has_specular else None
        linked = program(context, *shader_sources(settings, lights, specular, bool(materials.physical[m])))
        programs[m] = linked
        GL.glUseProgram(linked)
        GL.glUniform4fv(uniform_location(linked, "u_lights"), table.shape[0], table)  # type: ignore[arg-type]  # ndarray is a buffer; the stubs need Python 3.12 for that
        GL.glUniform3f(uniform_location(linked, "u_ambient"), *(float(a) for a in scene.ambient))
        GL.glUniform1i(uniform_location(linked, "u_lit_at_attribute"), int(soup))
        GL.glUniform1i(uniform_location(linked, "u_cue"), int(cue is not None))
        if cue is not None:
            GL.glUniform4f(
                uniform_location(linked, "u_cue_planes"), cue.front, cue.back, cue.s_front, cue.s_back
            )
            GL.glUniform3f(uniform_location(linked, "u_cue_colour"), *(float(c) for c in cue.colour))
    return programs


def set_material(program_id: int, materials: MaterialTable, m: int) -> None:
    """Use ``program_id`` with material ``m``'s values (materials of one model share a program)."""
    GL.glUseProgram(program_id)
    GL.glUniform3f(uniform_location(program_id, "u_k_a"), *materials.k_a[m].astype(float))
    GL.glUniform3f(uniform_location(program_id, "u_k_d"), *materials.k_d[m].astype(float))
    GL.glUniform3f(uniform_location(program_id, "u_k_s"), *materials.k_s[m].astype(float))
    GL.glUniform1f(uniform_location(program_id, "u_shininess"), float(materials.shininess[m]))
    GL.glUniform1i(uniform_location(program_id, "u_two_sided"), int(materials.two_sided[m]))
