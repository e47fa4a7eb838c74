"""Our illumination model (``localillum.illumination``) as generated GLSL 3.30, in eye space.

The function implements R.V and N.H, classic and physical normalisation, polynomial and power-law
attenuation (clamped or not), both spot falloffs, cosine lobes, any number of lights (a uniform
array, up to the uniform budget), a per-light visibility (shadows) that scales the diffuse and the
specular term, and the view-independent / view-dependent split of static lighting. The source is
specialised per light structure and material model (values stay uniforms): llvmpipe executes both
sides of a branch, so a generic shader was 2.4x slower at 1080p.

This shader is a second, independent implementation of the model on purpose (like the Mitsuba
BSDFs and the closed forms in the tests): it shares no code with ``localillum.illumination``, so
that agreement between the two is evidence rather than tautology.
"""

from __future__ import annotations

import math

import numpy as np

from localillum.scene import Light

__all__ = ["VEC4_PER_LIGHT", "illuminate_source", "light_key", "light_uniforms"]

#: vec4 uniforms per light in the GLSL program (see :func:`light_uniforms`).
VEC4_PER_LIGHT = 6


def light_key(light: Light) -> tuple:
    """What of a light is compiled into the shader (the rest are uniforms)."""
    spot = light.kind == "spot" and light.cutoff < 180.0
    return (
        light.kind,
        bool(light.clamp),
        spot and light.falloff,
        spot and light.falloff == "warn" and light.exponent != 0.0,
        light.normal is not None,
        light.attenuation_power is not None,
    )


def illuminate_source(
    lights: tuple[Light, ...],
    local_viewer: bool,
    specular: str | None,
    physical: bool,
    *,
    terms: str = "all",
    precise: bool = False,
) -> str:
    """GLSL ``vec3 illuminate(vec3 p, vec3 n, float vis[N])``: our model, eye space.

    The light kinds, flags and the material's specular model are compiled in; all values stay
    uniforms (``u_lights``, see :func:`light_uniforms`). specular: None (k_s = 0), "phong" (R.V)
    or "blinn" (N.H). vis: per light the fraction that reaches p (1 without shadows).
    terms: "all", or "specular" (static lighting: only the view-dependent term).
    precise: the signature gains ``dvec3 pd, dvec3 nd`` (p and the unit n in double precision)
    and the specular lobe is evaluated from them in double: its base (r.v or n.h) with l and v in
    double, and base^n as exp(n ln(base)) with ln(1 - delta) from its series for delta < 0.05.
    A float32 base carries an absolute error of ~1e-7 and the exponent multiplies it n-fold
    (``gl_view.PRECISE_SHININESS``). The caller enables ``GL_ARB_gpu_shader_fp64``.
    """
    count = max(len(lights), 1)
    diffuse = terms == "all"
    lines = [
        f"uniform vec4 u_lights[{VEC4_PER_LIGHT * count}];",
        "uniform vec3 u_ambient, u_k_a, u_k_d, u_k_s;",
        "uniform float u_shininess;",
        "// L = k_a I_a + sum vis f_att spot lobe I_p [k_d (n.l)^+ + specular]",
        f"vec3 illuminate(vec3 p, vec3 n, float vis[{count}]"
        + (", dvec3 pd, dvec3 nd) {" if precise else ") {"),
        "    vec3 v = " + ("normalize(-p);" if local_viewer else "vec3(0.0, 0.0, 1.0);"),
        "    vec3 L = " + ("u_k_a * u_ambient;" if diffuse else "vec3(0.0);"),
        "    vec3 l; float w; float nl;",
    ]
    # Lobe factors written again on purpose (not localillum.radiometry): GL is an independent check.
    if specular == "phong":
        lobe_base = "max(2.0 * nl * dot(n, v) - dot(l, v), 0.0)"
        factor = "(u_shininess + 2.0) / 2.0 * nl"
    else:
        lobe_base = "(length(l + v) < 1e-12 ? 0.0 : max(dot(n, l + v) / length(l + v), 0.0))"
        factor = "(u_shininess + 8.0) / 8.0 * nl"
    lobe = ""
    if specular is not None:
        power = "precise_lobe(ld, vd, nd)" if precise else f"pow({lobe_base}, u_shininess)"
        lobe = f"(u_shininess == 0.0 ? 1.0 : {power})"
        lobe = f"u_k_s * ({lobe}{' * ' + factor if physical else ''})"
    if precise:
        lines[4:4] = _precise_lobe_source(specular)
        lines.append("    dvec3 vd = " + ("normalize(-pd);" if local_viewer else "dvec3(0.0, 0.0, 1.0);"))
        lines.append("    dvec3 ld;")
    for i, light in enumerate(lights):
        k = VEC4_PER_LIGHT * i
        lines.append(f"    // light {i}: {light.kind}")
        if light.kind == "directional":
            lines += [f"    l = u_lights[{k}].xyz;", f"    w = vis[{i}];"]
            if precise:
                lines.append(f"    ld = normalize(dvec3(u_lights[{k}].xyz));")
        else:
            lines += [
                f"    {{ vec3 to_light = u_lights[{k}].xyz - p;",
                "      float d = length(to_light);",
                "      l = d < 1e-12 ? vec3(0.0) : to_light / d;",
            ]
            if precise:
                lines.append(
                    f"      {{ dvec3 tl = dvec3(u_lights[{k}].xyz) - pd; double dl = length(tl);"
                    " ld = dl < 1e-12lf ? dvec3(0.0) : tl / dl; }"
                )
            if light.attenuation_power is not None:
                # The lecture's 1 / (a d^n + b); u_lights[k + 2] = (a, n, b).
                lines.append(
                    f"      vec3 law = u_lights[{k + 2}].xyz;"
                    " w = 1.0 / max(law.x * (d > 0.0 ? pow(d, law.y) : (law.y == 0.0 ? 1.0 : 0.0))"
                    " + law.z, 1e-30);"
                )
            else:
                lines.append(f"      w = 1.0 / max(dot(u_lights[{k + 2}].xyz, vec3(1.0, d, d * d)), 1e-30);")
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
                    # The angle as atan(|a x b|, a . b): float32 acos loses digits near the axis.
                    lines += [
                        f"      vec4 cone = u_lights[{k + 4}];",
                        f"      float theta = atan(length(cross(-l, u_lights[{k + 3}].xyz)), cos_theta);",
                        "      w *= cos_theta <= cone.x ? 0.0 : cos_theta >= cone.w ? 1.0 :",
                        "           clamp((cone.y - theta) / (cone.y - cone.z), 0.0, 1.0);",
                    ]
            if light.normal is not None:
                lines.append(f"      w *= max(dot(u_lights[{k + 5}].xyz, -l), 0.0);")
            lines += [f"      w *= vis[{i}];", "    }"]
        lines.append("    nl = dot(n, l);")
        if diffuse:
            lines.append(f"    if (nl > 0.0) L += u_lights[{k + 1}].rgb * (w * (u_k_d * nl));")
        if lobe:
            # Specular only where n.l > 1e-12, as localillum.illumination (a light in the
            # surface's plane gives n.l = +-1e-17 from rounding).
            lines.append(f"    if (nl > 1e-12) L += u_lights[{k + 1}].rgb * (w * ({lobe}));")
    lines += ["    return L;", "}", ""]
    return "\n".join(lines)


def _precise_lobe_source(specular: str | None) -> list[str]:
    """GLSL ``float precise_lobe(dvec3 l, dvec3 v, dvec3 n)`` (see ``illuminate_source``)."""
    if specular == "phong":
        base = "double b = 2.0lf * dot(n, l) * dot(n, v) - dot(l, v);"
    else:
        base = (
            "double s = sqrt(max(2.0lf + 2.0lf * dot(l, v), 0.0lf));"
            " double b = s < 1e-12lf ? 0.0lf : (dot(n, l) + dot(n, v)) / s;"
        )
    return [
        "float precise_lobe(dvec3 l, dvec3 v, dvec3 n) {",
        f"    {base}",
        "    b = max(b, 0.0lf);",
        "    double delta = 1.0lf - b;",
        "    if (delta >= 0.05lf) return pow(float(b), u_shininess);",
        "    double series = 1.0lf + delta * (1.0lf / 2.0lf + delta * (1.0lf / 3.0lf + delta * (1.0lf / 4.0lf"
        " + delta * (1.0lf / 5.0lf + delta * (1.0lf / 6.0lf + delta * (1.0lf / 7.0lf + delta / 8.0lf))))));",
        "    return exp(float(double(u_shininess) * (-delta * series)));",
        "}",
    ]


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
        row[2, :3] = light.attenuation if light.attenuation_power is None else light.attenuation_power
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
