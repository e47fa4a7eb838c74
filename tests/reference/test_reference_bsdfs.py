"""Tests of reference.bsdfs against independent formulas and Mitsuba's chi^2 test.

Independent references: the closed forms and quadratures in
test_reference_analytic.py (no code under test), and Mitsuba's own
``mi.chi2.ChiSquareTest``, which compares the sampled directions against the
plugin's ``pdf``. The test-only subclasses with a wrong pdf / normalisation
show that these tests can fail.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from support.closed_forms import (
    blinn_eval,
    blinn_norm_approximate,
    blinn_norm_exact,
    blinn_pdf,
    grid_specular_albedo,
    phong_eval,
    phong_pdf,
    phong_specular_albedo,
    sidak_z,
)

from reference.bsdfs import BLINN, PHONG, bsdf_classes, register_bsdfs
from reference.variant import import_mitsuba

REPO_ROOT = Path(__file__).resolve().parents[2]
WRONG_PHONG_PDF = "test_wrong_phong_pdf"
WRONG_BLINN_JACOBIAN = "test_wrong_blinn_jacobian"
WRONG_PHONG_NORMALISATION = "test_wrong_phong_normalisation"


@pytest.fixture(scope="module")
def mi():
    mi = import_mitsuba()
    register_bsdfs(mi)
    _register_wrong_bsdfs(mi)
    return mi


@pytest.fixture(scope="module")
def jit(mi):
    if not mi.variant().startswith(("llvm", "cuda")):
        pytest.skip(
            f"vectorised BSDF tests need a JIT variant; {mi.variant()} is in use (see reference.variant)"
        )
    return mi


def _register_wrong_bsdfs(mi):
    """Test-only plugins with one deliberate error each."""
    classes = bsdf_classes(mi.variant())
    phong, blinn = classes[PHONG], classes[BLINN]

    class WrongPhongPdf(phong):
        # Uses the BRDF normalisation (n + 2)/(2 pi) as the sampling density.
        def _lobe_value_pdf(self, wi, wo):
            f, pdf = phong._lobe_value_pdf(self, wi, wo)
            return f, pdf * (self.exponent + 2.0) / (self.exponent + 1.0)

    class WrongBlinnJacobian(blinn):
        # Forgets d omega_h / d omega_o = 1 / (4 wo.h).
        def _lobe_value_pdf(self, wi, wo):
            f, pdf = blinn._lobe_value_pdf(self, wi, wo)
            return f, pdf * 4.0 * mi.Frame3f.cos_theta(mi.Vector3f(wi + wo) / 2.0)

    class WrongPhongNormalisation(phong):
        # BRDF normalised with (n + 1)/(2 pi): specular albedo (n + 1)/(n + 2).
        def _lobe_value_pdf(self, wi, wo):
            f, pdf = phong._lobe_value_pdf(self, wi, wo)
            return f * (self.exponent + 1.0) / (self.exponent + 2.0), pdf

    for name, cls in (
        (WRONG_PHONG_PDF, WrongPhongPdf),
        (WRONG_BLINN_JACOBIAN, WrongBlinnJacobian),
        (WRONG_PHONG_NORMALISATION, WrongPhongNormalisation),
    ):
        mi.register_bsdf(name, lambda props, cls=cls: cls(props))


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def random_sphere(rng, count):
    return unit(rng.normal(size=(count, 3)))


def vec3(mi, a):
    a = np.asarray(a, np.float32)
    return mi.Vector3f(a[:, 0], a[:, 1], a[:, 2])


def interaction(mi, wi):
    import drjit as dr

    si = dr.zeros(mi.SurfaceInteraction3f, len(wi))
    si.wi = vec3(mi, wi)
    return si


def evaluate(mi, bsdf, wi, wo, ctx=None):
    """(eval (N, 3), pdf (N,)) of a Mitsuba BSDF at float32-rounded directions."""
    ctx = ctx or mi.BSDFContext()
    si = interaction(mi, wi)
    value, pdf = bsdf.eval_pdf(ctx, si, vec3(mi, wo))
    return np.array(value).T.astype(np.float64), np.array(pdf).astype(np.float64)


def load(mi, name, **params):
    return mi.load_dict({"type": name, **params})


def f32(a):
    """Directions as the plugin sees them (float32), back in float64."""
    return np.asarray(a, np.float32).astype(np.float64)


MODELS = {
    # name: (plugin, extra params, eval formula, pdf formula)
    "phong": (PHONG, {}, phong_eval, phong_pdf),
    "blinn": (BLINN, {}, blinn_eval, blinn_pdf),
    "blinn_exact": (
        BLINN,
        {"normalization": "exact"},
        lambda wi, wo, kd, ks, n: blinn_eval(wi, wo, kd, ks, n, blinn_norm_exact),
        blinn_pdf,
    ),
}


# ------------------------------------------------------------------ pointwise


@pytest.mark.parametrize("model", sorted(MODELS))
@pytest.mark.parametrize("n", [0.0, 1.0, 10.0, 100.0, 1000.0])
def test_eval_and_pdf_match_the_closed_form(jit, model, n):
    mi = jit
    plugin, extra, eval_formula, pdf_formula = MODELS[model]
    k_d, k_s = [0.1, 0.4, 0.25], [0.6, 0.3, 0.5]
    bsdf = load(mi, plugin, k_d=k_d, k_s=k_s, exponent=n, **extra)
    rng = np.random.default_rng(int(n) + 7)
    wi, wo = f32(random_sphere(rng, 4096)), f32(random_sphere(rng, 4096))
    # Half the pairs near the specular peak, where cos^n is steep.
    near_mirror = unit(wi * np.array([-1, -1, 1]) + 0.02 * rng.normal(size=wi.shape))
    wo[:2048] = f32(np.where(wi[:2048, 2:3] > 0, near_mirror[:2048], wo[:2048]))
    value, pdf = evaluate(mi, bsdf, wi, wo)
    expected_value = eval_formula(wi, wo, k_d, k_s, n)
    expected_pdf = pdf_formula(wi, wo, k_d, k_s, n)
    # float32 arithmetic: cos^n amplifies the relative rounding of cos by n.
    rtol = 2e-6 * (n + 10.0)
    np.testing.assert_allclose(value, expected_value, rtol=rtol, atol=1e-6 * expected_value.max())
    np.testing.assert_allclose(pdf, expected_pdf, rtol=rtol, atol=1e-6 * expected_pdf.max())
    assert (value > 0).any() and (value[(wi[:, 2] <= 0) | (wo[:, 2] <= 0)] == 0).all()


@pytest.mark.parametrize("plugin", [PHONG, BLINN])
def test_reciprocity(jit, plugin):
    mi = jit
    bsdf = load(mi, plugin, k_d=0.3, k_s=0.6, exponent=25.0)
    rng = np.random.default_rng(3)
    wi, wo = random_sphere(rng, 2048), random_sphere(rng, 2048)
    wi[:, 2], wo[:, 2] = np.abs(wi[:, 2]), np.abs(wo[:, 2])
    wi, wo = f32(wi), f32(wo)
    forward = evaluate(mi, bsdf, wi, wo)[0] / wo[:, 2:3]
    backward = evaluate(mi, bsdf, wo, wi)[0] / wi[:, 2:3]
    np.testing.assert_allclose(forward, backward, rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize("plugin", [PHONG, BLINN])
def test_sample_is_consistent_with_eval_and_pdf(jit, plugin):
    mi = jit
    bsdf = load(mi, plugin, k_d=[0.2, 0.3, 0.1], k_s=[0.5, 0.4, 0.6], exponent=40.0)
    rng = np.random.default_rng(5)
    count = 8192
    wi = random_sphere(rng, count)
    wi[:, 2] = np.abs(wi[:, 2])
    wi[: count // 8, 2] *= -1.0  # some from below the horizon
    u = rng.random((3, count), dtype=np.float32)
    si = interaction(mi, wi)
    ctx = mi.BSDFContext()
    bs, weight = bsdf.sample(ctx, si, mi.Float(u[0]), mi.Point2f(u[1], u[2]))
    wo = np.array(bs.wo).T.astype(np.float64)
    weight = np.array(weight).T.astype(np.float64)
    assert np.isfinite(weight).all() and (weight >= 0).all()
    np.testing.assert_allclose(np.linalg.norm(wo, axis=1), 1.0, atol=1e-5)
    value, pdf = bsdf.eval_pdf(ctx, si, bs.wo)
    value, pdf = np.array(value).T.astype(np.float64), np.array(pdf).astype(np.float64)
    np.testing.assert_allclose(np.array(bs.pdf), pdf, rtol=1e-6)
    ok = pdf > 0
    assert ok.mean() > 0.6
    np.testing.assert_allclose(weight[ok], value[ok] / pdf[ok, None], rtol=1e-5)
    assert (weight[~ok] == 0).all() and (weight[wi[:, 2] <= 0] == 0).all()
    # The sampled lobe is reported: glossy when sample1 < P(specular) = 0.5/(0.2 + 0.5).
    glossy = np.array(bs.sampled_type) == int(mi.BSDFFlags.GlossyReflection)
    np.testing.assert_array_equal(glossy, u[0] < np.float32(0.5 / 0.7))


def test_degenerate_inputs_give_zero_not_nan(jit):
    mi = jit
    for plugin in (PHONG, BLINN):
        bsdf = load(mi, plugin, k_d=0.5, k_s=0.5, exponent=1e4)
        wi = np.array(
            [[0.0, 0.0, 1.0], [np.nan, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]]
        )
        wo = np.array(
            [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [np.nan, np.nan, np.nan], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        )
        value, pdf = evaluate(mi, bsdf, wi, wo)
        assert np.isfinite(value).all() and np.isfinite(pdf).all()
        # Row 1 (NaN in wi.x, wi.z = 1) only has to be finite; the others have
        # no valid wo or wi (NaN, grazing, zero vector) and give exactly 0.
        assert value[0, 0] > 0 and (value[2:] == 0).all() and (pdf[2:] == 0).all()
        # n = 10^4: sampling stays finite too.
        si = interaction(mi, np.tile([[0.0, 0.6, 0.8]], (4096, 1)))
        u = np.random.default_rng(0).random((3, 4096), dtype=np.float32)
        _, weight = bsdf.sample(mi.BSDFContext(), si, mi.Float(u[0]), mi.Point2f(u[1], u[2]))
        assert np.isfinite(np.array(weight)).all()


def test_component_selection_through_the_context(jit):
    mi = jit
    bsdf = load(mi, PHONG, k_d=0.4, k_s=0.6, exponent=5.0)
    wi = f32(np.array([[0.3, 0.0, math.sqrt(0.91)]] * 3))
    wo = f32(np.array([[-0.25, 0.1, math.sqrt(1 - 0.0725)]] * 3))
    diffuse_only, glossy_only = mi.BSDFContext(), mi.BSDFContext()
    diffuse_only.component = 0
    glossy_only.type_mask = mi.BSDFFlags.GlossyReflection
    full = phong_eval(wi, wo, [0.4] * 3, [0.6] * 3, 5.0)
    diffuse = phong_eval(wi, wo, [0.4] * 3, [0.0] * 3, 5.0)
    np.testing.assert_allclose(evaluate(mi, bsdf, wi, wo, diffuse_only)[0], diffuse, rtol=1e-5)
    np.testing.assert_allclose(evaluate(mi, bsdf, wi, wo, glossy_only)[0], full - diffuse, rtol=1e-5)
    # Only the enabled lobe is sampled, with its own pdf.
    np.testing.assert_allclose(evaluate(mi, bsdf, wi, wo, diffuse_only)[1], wo[:, 2] / math.pi, rtol=1e-5)


def test_twosided_wrapper_mirrors_the_lower_side(jit):
    mi = jit
    params = dict(k_d=[0.2, 0.4, 0.3], k_s=0.5, exponent=12.0)
    one = load(mi, PHONG, **params)
    two = mi.load_dict({"type": "twosided", "bsdf": {"type": PHONG, **params}})
    rng = np.random.default_rng(11)
    wi, wo = random_sphere(rng, 1024), random_sphere(rng, 1024)
    wi[:, 2], wo[:, 2] = np.abs(wi[:, 2]), np.abs(wo[:, 2])
    flip = np.array([1.0, 1.0, -1.0])
    wi, wo = f32(wi), f32(wo)
    np.testing.assert_allclose(
        evaluate(mi, two, wi * flip, wo * flip)[0], evaluate(mi, one, wi, wo)[0], rtol=1e-6
    )
    assert (evaluate(mi, one, wi * flip, wo * flip)[0] == 0).all()


def test_traverse_and_update_keep_sampling_consistent(jit):
    mi = jit
    bsdf = load(mi, BLINN, k_d=0.5, k_s=0.1, exponent=8.0)
    params = mi.traverse(bsdf)
    assert {"k_d", "k_s", "exponent"} <= set(params.keys())
    params["k_s"] = mi.Color3f(0.4, 0.4, 0.4)
    params["exponent"] = 30.0
    params.update()
    rng = np.random.default_rng(2)
    wi, wo = random_sphere(rng, 512), random_sphere(rng, 512)
    wi[:, 2], wo[:, 2] = np.abs(wi[:, 2]), np.abs(wo[:, 2])
    wi, wo = f32(wi), f32(wo)
    value, pdf = evaluate(mi, bsdf, wi, wo)
    np.testing.assert_allclose(value, blinn_eval(wi, wo, [0.5] * 3, [0.4] * 3, 30.0), rtol=1e-4)
    np.testing.assert_allclose(pdf, blinn_pdf(wi, wo, [0.5] * 3, [0.4] * 3, 30.0), rtol=1e-4)


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"k_d": -0.1}, "'k_d' must be finite and >= 0"),
        ({"k_s": [0.1, 0.2]}, "k_s"),  # refused by Mitsuba's parser itself, naming the key
        ({"exponent": float("nan")}, "'exponent' must be a finite float >= 0"),
        ({"exponent": -2.0}, "'exponent' must be a finite float >= 0"),
        ({"k_d": {"type": "checkerboard"}}, "'k_d' must be an RGB colour"),
    ],
)
@pytest.mark.parametrize("plugin", [PHONG, BLINN])
def test_bad_parameters_are_clear_errors(mi, plugin, params, message):
    with pytest.raises(Exception, match=message) as info:
        mi.load_dict({"type": plugin, **params})
    assert plugin in str(info.value) or "parser" in str(info.value)


def test_bad_blinn_normalisation_is_a_clear_error(mi):
    with pytest.raises(Exception, match="'normalization' must be one of"):
        mi.load_dict({"type": BLINN, "normalization": "phong"})


def test_scalar_variant_matches_the_closed_form():
    """The plugins also run in scalar_rgb (used when no LLVM works)."""
    code = textwrap.dedent("""
        import json
        from reference.variant import import_mitsuba
        from reference.bsdfs import register_bsdfs
        mi = import_mitsuba("scalar_rgb")
        register_bsdfs(mi)
        out = {}
        for name in ("localillum_phong", "localillum_blinn"):
            b = mi.load_dict({"type": name, "k_d": [0.2, 0.3, 0.4], "k_s": 0.5, "exponent": 20.0})
            si = mi.SurfaceInteraction3f()
            si.wi = mi.Vector3f(0.6, 0.0, 0.8)
            ctx = mi.BSDFContext()
            wo = mi.Vector3f(-0.48, 0.36, 0.8)
            bs, w = b.sample(ctx, si, 0.3, mi.Point2f(0.25, 0.75))
            out[name] = {"eval": list(b.eval(ctx, si, wo)), "pdf": b.pdf(ctx, si, wo),
                         "wo": list(bs.wo), "weight": list(w),
                         "eval_s": list(b.eval(ctx, si, bs.wo)), "pdf_s": b.pdf(ctx, si, bs.wo)}
        print("\\nRESULT", json.dumps(out))
    """)
    env = dict(os.environ, PYTHONPATH=str(REPO_ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("LOCALILLUM_MI_VARIANT", None)
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300, check=False
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    # Mitsuba may print a warning without a newline: take the marked line.
    out = json.loads(proc.stdout.rsplit("RESULT ", 1)[-1])
    wi, wo = np.array([[0.6, 0.0, 0.8]]), np.array([[-0.48, 0.36, 0.8]])
    k_d, k_s = [0.2, 0.3, 0.4], [0.5] * 3
    for name, eval_formula, pdf_formula in ((PHONG, phong_eval, phong_pdf), (BLINN, blinn_eval, blinn_pdf)):
        got = out[name]
        np.testing.assert_allclose(got["eval"], eval_formula(wi, wo, k_d, k_s, 20.0)[0], rtol=1e-4)
        np.testing.assert_allclose(got["pdf"], pdf_formula(wi, wo, k_d, k_s, 20.0)[0], rtol=1e-4)
        np.testing.assert_allclose(got["weight"], np.array(got["eval_s"]) / got["pdf_s"], rtol=1e-5)
        assert got["pdf_s"] > 0


# -------------------------------------------------------------------- chi square

CHI2_CASES = [
    (plugin, 0.3, 0.7, n, theta)
    for plugin in (PHONG, BLINN)
    for n in (1.0, 10.0, 100.0)
    for theta in (0.0, 30.0, 60.0, 85.0)
] + [
    (PHONG, 0.0, 1.0, 10.0, 45.0),
    (BLINN, 0.0, 1.0, 10.0, 45.0),
    (PHONG, [0.1, 0.4, 0.2], [0.6, 0.3, 0.5], 30.0, 70.0),
    (BLINN, [0.1, 0.4, 0.2], [0.6, 0.3, 0.5], 30.0, 70.0),
    (PHONG, 0.8, 0.0, 10.0, 20.0),
    (PHONG, 0.2, 0.8, 1000.0, 40.0),
    (BLINN, 0.2, 0.8, 1000.0, 40.0),
]


def chi2_test(mi, plugin, k_d, k_s, n, theta_deg, seed, **extra):
    """Mitsuba's chi^2 test of ``plugin``; give every case its own ``seed``:
    cases sharing a seed share their uniform variates, so their p-values are
    correlated (seen here: seed 1 gave p ~ 0.02-0.03 for all n >= 100 cases)."""
    theta = math.radians(theta_deg)
    wi = [math.sin(theta), 0.0, math.cos(theta)]
    params = {"type": plugin, "k_d": k_d, "k_s": k_s, "exponent": n, **extra}
    sample_func, pdf_func = mi.chi2.BSDFAdapter(plugin, params, wi=wi)
    # ires=16: with the default 4 the trapezoid rule over-integrates the
    # n = 100 lobe by 2.5 % (pdf sum 1.026), which the test reports as a
    # mismatch of the tabulation itself; 16 brings that below 0.2 %.
    return mi.chi2.ChiSquareTest(
        domain=mi.chi2.SphericalDomain(),
        sample_func=sample_func,
        pdf_func=pdf_func,
        sample_dim=3,
        sample_count=1_000_000,
        res=101,
        ires=16,
        seed=seed,
    )


@pytest.mark.parametrize(("plugin", "k_d", "k_s", "n", "theta"), CHI2_CASES)
def test_chi2_sampling_matches_pdf(jit, plugin, k_d, k_s, n, theta):
    seed = CHI2_CASES.index((plugin, k_d, k_s, n, theta)) + 10
    test = chi2_test(jit, plugin, k_d, k_s, n, theta, seed)
    passed = test.run(significance_level=0.01, test_count=len(CHI2_CASES), quiet=True)
    print(f"chi2 {plugin} k_d={k_d} k_s={k_s} n={n} theta={theta}: p={test.p_value:.4f}")
    assert passed, test.messages


@pytest.mark.parametrize(
    ("plugin", "n"), [(WRONG_PHONG_PDF, 1.0), (WRONG_PHONG_PDF, 10.0), (WRONG_BLINN_JACOBIAN, 10.0)]
)
def test_chi2_rejects_a_wrong_pdf(jit, plugin, n):
    test = chi2_test(jit, plugin, 0.3, 0.7, n, 30.0, seed=int(n))
    passed = test.run(significance_level=0.01, test_count=len(CHI2_CASES), quiet=True)
    print(f"chi2 {plugin} n={n}: p={test.p_value:.3g}")
    assert not passed and test.p_value < 1e-6


# -------------------------------------------------------------- white furnace

FURNACE_SAMPLES = 1 << 20


def mc_albedo(mi, bsdf, theta_deg, seed=0):
    """Monte Carlo albedo (integral of f cos over the hemisphere) from
    ``sample`` weights; returns (mean, standard error) of channel 0."""
    theta = math.radians(theta_deg)
    wi = np.tile([[math.sin(theta), 0.0, math.cos(theta)]], (FURNACE_SAMPLES, 1))
    u = np.random.default_rng(seed).random((3, FURNACE_SAMPLES), dtype=np.float32)
    _, weight = bsdf.sample(mi.BSDFContext(), interaction(mi, wi), mi.Float(u[0]), mi.Point2f(u[1], u[2]))
    w = np.array(weight)[0].astype(np.float64)
    return float(w.mean()), float(w.std(ddof=1) / math.sqrt(FURNACE_SAMPLES))


def specular_albedo(model, n, theta_deg):
    theta = math.radians(theta_deg)
    if model == "phong":
        return phong_specular_albedo(n, theta)
    norm = blinn_norm_exact if model == "blinn_exact" else blinn_norm_approximate
    return norm(n) * grid_specular_albedo("blinn", n, theta)


FURNACE_CASES = [
    (model, n, theta)
    for model in ("phong", "blinn_exact", "blinn")
    for n in (1.0, 10.0, 100.0)
    for theta in (0.0, 30.0, 60.0, 85.0)
]
FURNACE_Z = sidak_z(len(FURNACE_CASES))


@pytest.mark.parametrize(("model", "n", "theta"), FURNACE_CASES)
def test_white_furnace_albedo(jit, model, n, theta):
    """k_d + k_s = 1: albedo = k_d + k_s * A_s(theta) (quadrature), and <= 1
    for the modified Phong and the exactly normalised Blinn-Phong."""
    plugin, extra, _, _ = MODELS[model]
    k_d, k_s = 0.3, 0.7
    bsdf = load(jit, plugin, k_d=k_d, k_s=k_s, exponent=n, **extra)
    # Own seed per case, so that the cases are independent (Sidak).
    mean, se = mc_albedo(jit, bsdf, theta, seed=FURNACE_CASES.index((model, n, theta)) + 100)
    expected = k_d + k_s * specular_albedo(model, n, theta)
    print(f"furnace {model} n={n} theta={theta}: MC {mean:.5f} +- {se:.1e}, quadrature {expected:.5f}")
    assert abs(mean - expected) <= FURNACE_Z * se + 2e-6
    if model in ("phong", "blinn_exact"):
        assert mean <= 1.0 + FURNACE_Z * se
    if theta == 0.0 and model != "blinn":
        assert expected == pytest.approx(1.0, abs=2e-6)


def test_approximate_blinn_normalisation_exceeds_one_at_normal_incidence(jit):
    """(n + 8)/(8 pi) is not energy conserving: with k_s = 1, n = 10 the
    albedo at normal incidence is 18 (10 + 2^-5) / 168 = 1.0748."""
    bsdf = load(jit, BLINN, k_d=0.0, k_s=1.0, exponent=10.0)
    mean, se = mc_albedo(jit, bsdf, 0.0, seed=4)
    expected = 18.0 * (10.0 + 2.0**-5) / 168.0
    print(f"furnace blinn approximate k_s=1 n=10 theta=0: MC {mean:.5f} +- {se:.1e}")
    assert abs(mean - expected) <= 5 * se
    assert mean > 1.0 + 5 * se


@pytest.mark.parametrize("n", [1.0, 10.0, 100.0])
def test_pure_specular_phong_albedo_is_one_at_normal_incidence(jit, n):
    bsdf = load(jit, PHONG, k_d=0.0, k_s=1.0, exponent=n)
    mean, se = mc_albedo(jit, bsdf, 0.0, seed=2)
    print(f"furnace phong k_s=1 n={n} theta=0: MC {mean:.6f} +- {se:.1e}")
    assert abs(mean - 1.0) <= 5 * se


@pytest.mark.parametrize("n", [1.0, 10.0])
def test_furnace_rejects_a_wrong_normalisation(jit, n):
    bsdf = load(jit, WRONG_PHONG_NORMALISATION, k_d=0.0, k_s=1.0, exponent=n)
    mean, se = mc_albedo(jit, bsdf, 0.0, seed=2)
    assert mean == pytest.approx((n + 1.0) / (n + 2.0), abs=5 * se)
    assert abs(mean - 1.0) > 20 * se
