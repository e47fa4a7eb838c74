"""Regenerate the golden EXRs (tests/goldens/*.exr): ``python tests/regenerate_goldens.py``.

Rasterizer goldens:
For every case of tests/support/golden_cases.py the scene is rendered by localillum and by OpenGL (Mesa,
peers/opengl/, from the same arrays). The golden is written only if every pixel whose centre
both renderers assign to the same triangle (or both to the background) agrees within 1e-4: within
one triangle the colour is a smooth function of the pixel centre, so only pixels where the two
fill rules pick different triangles may differ. The header records the maximum difference and
the number of pixels assigned differently. Otherwise nothing is written and the script exits
non-zero.

Reference goldens (``golden_cases.REFERENCE_CASES``): Mitsuba at REFERENCE_GOLDEN_SPP with its
variance of the mean, written only if the z-test against the box-filtered closed form accepts at
least 99.75 % of the pixel-channels.
"""

import sys

import numpy as np
from support.golden_cases import (
    CASES,
    GOLDEN_DIR,
    REFERENCE_CASES,
    REFERENCE_GOLDEN_SPP,
    case_scene,
    lambert_sphere_closed_form,
    reference_case_scene,
)

from comparison.measures.regression import write_golden
from localillum import render
from peers.opengl import gl_info, render_opengl

TOLERANCE = 1e-4


def main() -> int:
    GOLDEN_DIR.mkdir(exist_ok=True)
    failed = []
    for name, (scene_name, settings) in CASES.items():
        scene = case_scene(scene_name)
        ours = render(scene, settings)
        gl = render_opengl(scene, settings)
        same = ours.face == gl.face
        diff = np.abs(ours.radiance - gl.radiance).max(axis=-1)
        worst = float(diff[same].max())
        line = (
            f"{name}: max |ours - GL| = {worst:.2e} over the {int(same.sum())} px with the same "
            f"triangle id; {int((~same).sum())} px assigned to another triangle"
        )
        print(line)
        if worst > TOLERANCE or (~same).sum() > 0.01 * same.size:
            failed.append(name)
            continue
        provenance = (
            f"localillum rasterizer output checked against OpenGL ({gl.pipeline} pipeline, "
            f"{gl_info().get('renderer', 'Mesa')}): {line}"
        )
        write_golden(
            GOLDEN_DIR / f"{name}.exr",
            ours.radiance,
            provenance,
            metadata={"scene": scene_name, "settings": settings.to_dict()},
        )
    failed += regenerate_reference_goldens()
    if failed:
        print(f"not written (check failed): {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


def regenerate_reference_goldens() -> list[str]:
    from comparison.measures.metrics import mitsuba_variance_floor, z_test
    from reference.render import render_reference

    failed = []
    for name, (scene_name, integrator) in REFERENCE_CASES.items():
        scene = reference_case_scene(scene_name)
        ref = render_reference(
            scene, integrator, spp=REFERENCE_GOLDEN_SPP, seed=2024, cache_dir=None, progress=False
        )
        exact = lambert_sphere_closed_form(scene)
        result = z_test(
            image_true=ref.radiance,
            image_test=exact,
            variance_true=ref.variance_of_mean,
            min_variance_of_mean=mitsuba_variance_floor(ref.spp),
        )
        line = (
            f"{name}: Mitsuba {integrator} {ref.spp} spp ({ref.variant}) vs the 8 x 8 box-filtered "
            f"closed form k_d I_p cos/d^2: z-test accepts {100 * result.accepted_fraction:.2f} % "
            f"of pixel-channels, max |ref - exact| = {abs(ref.radiance - exact).max():.2e}"
        )
        print(line)
        if not result.passed:
            failed.append(name)
            continue
        write_golden(
            GOLDEN_DIR / f"{name}.exr",
            ref.radiance,
            line,
            variance_of_mean=ref.variance_of_mean,
            spp=ref.spp,
            metadata={"scene": scene_name, "integrator": integrator},
        )
    return failed


if __name__ == "__main__":
    sys.exit(main())
