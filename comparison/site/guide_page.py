"""The "how to read this report" page (``guide.html``; issue 12, scope 4)."""

from __future__ import annotations

from pathlib import Path

from ..measures.baseline import VARIANCE_FLOOR
from ..results.files import write_text
from .cause_notes import NOISE_FACTOR
from .markup import page

__all__ = ["GUIDE_PAGE", "write_guide"]

GUIDE_PAGE = "guide.html"

_SECTIONS = (
    (
        "The question of every page",
        "Each scene page opens with its lecture topic and the lecture's <b>questions</b> that the scene "
        "settles; predict, then click for the <b>measured answer</b>: the number, its noise, the A/B pair "
        "that shows it, what you should see, and the verdict: <i>as the lecture predicts</i> (on the "
        "predicted side of the rule's bound by more than 2 noise; 3 for speed-ups), <i>contrary to the "
        "lecture</i> (on the other side by as much) or <i>within noise</i> (the measurement cannot tell). "
        "The topic pages (topics/) collect every measurement of each claim; the index groups the scenes "
        "by the lecture's topics in the lecture's order.",
    ),
    (
        "Metrics",
        "<ul><li><b>relMSE</b> (the primary error): mean((t &minus; r)&sup2; / (r&sup2; + 0.01)) over pixels "
        "and channels, r the converged GI reference. 0.01 keeps dark pixels from dominating. 0.02 is the "
        "default error budget.</li><li><b>MSE</b>, <b>PSNR</b> (peak 1, linear values).</li><li><b>SSIM</b>, "
        "<b>CIEDE2000</b> (&Delta;E00, perceptual colour difference, ~1 just noticeable) and <b>LDR-FLIP</b> "
        "on the display images; <b>HDR-FLIP</b> on linear values (0 identical, 1 maximally different).</li>"
        "<li>Pixels where the camera sees an area light are left out of every measure "
        "(stated per page).</li></ul>",
    ),
    (
        "The gap and its causes",
        "The chain I0 (the judged empirical image) &rarr; I1 (Phong, fine mesh) &rarr; I2 (physical BRDF) "
        "&rarr; I3 (unshadowed Mitsuba) &rarr; I4 (direct light, shadows) &rarr; I5 (global illumination) "
        "removes one cause per step. The differences e_k = I_k &minus; I_(k+1) add up to the total error "
        "e = I0 &minus; I5 per pixel, and the shares c_k = mean(w e_k e) add up to the total relMSE.",
    ),
    (
        "Why a share can exceed 100 % or be negative",
        "c_k is the part of the total error <i>along</i> e_k. When a cause's error points against the "
        "total (shadows darken what missing indirect light already left too dark), its share is negative "
        "and the others then exceed 100 %. The split also depends on the order of the chain, because each "
        "e_k is measured with the causes before it removed. The page therefore also shows <b>each cause "
        "alone</b>: its stand-alone relMSE mean(w e_k&sup2;), as a share of their sum, "
        "always in 0&ndash;100 %. "
        "(For fixed e_k, c_k is the Shapley value of the game "
        "v(S) = mean(w (&Sigma;_S e_j)&sup2;): the cross "
        "terms are split evenly.)",
    ),
    (
        "Noise",
        "The references are Monte Carlo estimates. Their noise level is mean(w Var[mean]), the relMSE "
        "their noise adds to anything measured against them. The GI reference is rendered with more "
        "samples (4&times; at a time) until its noise is at most 0.1 of the smallest error the page "
        "reports; a page that misses this is flagged <b>reference not converged</b>. A cause whose "
        f"stand-alone relMSE is within {NOISE_FACTOR:g}&times; of its expected noise is shown as "
        "<i>noise</i>, not as a cause.",
    ),
    (
        "Speed vs accuracy, budget pick, crossover",
        "Every configuration is timed the same way (warm-up, then the median of up to 3 repeats; the range "
        "of the repeats is shown). The budget pick is the simplest model within the budget whose repeats "
        "overlap those of the fastest one (timings sub-millisecond apart are noise). Where Mitsuba renders "
        "another model (an empirical attenuation it cannot represent) the page says that its rungs are not "
        "comparable. The crossover is the error level where the two speed curves cross; &ldquo;none&rdquo; "
        "means the rasterizer is faster at every level it can reach at all.",
    ),
    (
        "Regression mode and the z-test",
        "<code>localillum report --baseline DIR</code> compares every image of each page with the image of "
        "the same name in a previous report: per pixel-channel z = |a &minus; b| / sqrt(Var_a + Var_b) "
        "(variances of the mean of both sides, 0 for the deterministic rasterizer, "
        f"floor {VARIANCE_FLOOR:.2g}), "
        "two-sided p-value, &Scaron;id&aacute;k-corrected family alpha 0.01; the image passes when at least "
        "99.75 % of its pixel-channels accept. A scene fails when any image fails or is missing; the index "
        "lists failures first and highlights the headline numbers that changed; the command exits with 1.",
    ),
    (
        "The image viewer",
        "On each scene page: choose images A and B, move the split slider or press <i>flicker</i>; zoom "
        "with the buttons or the wheel, drag to pan (all images together, pixels nearest-neighbour); one "
        "exposure for all. The table gives the linear RGB radiance under the cursor, read from the same "
        "float32 values as the EXR files linked beside it (image, error against GI, variance).",
    ),
)


def write_guide(out: Path) -> Path:
    """Write ``out``/guide.html."""
    body = '<p><a href="index.html">&larr; all scenes</a></p><h1>How to read this report</h1>' + "".join(
        f"<h2>{title}</h2><p>{text}</p>" if not text.startswith("<ul>") else f"<h2>{title}</h2>{text}"
        for title, text in _SECTIONS
    )
    return write_text(Path(out) / GUIDE_PAGE, page("localillum report: how to read it", body, "style.css"))
