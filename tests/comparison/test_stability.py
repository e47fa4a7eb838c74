"""Stability sweeps (comparison.stability): finite, bounded and smooth where methods fail.

Every bound asserted here is derived in the sweep's docstring/``method`` from the model's closed
form (Lipschitz bounds in the parameter, lattice-point bounds for coverage, the peak of each
lobe); expected images come from ray casts and lighting formulas written in the module, not from
the renderer. Reference-side tests run Mitsuba itself (LLVM variant when it works).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from comparison import stability as st

CONFIG = st.StabilityConfig()


# ------------------------------------------------------------------------ helpers and bounds


def test_log_step_bound_closed_form():
    bound = st.log_step_bound([1.0, math.e, math.e**3], 2.0)
    assert bound == pytest.approx([1 - math.exp(-2.0), 1 - math.exp(-4.0)])
    # A quantity that follows x^K exactly attains the bound: q = x^2 between 1 and e.
    assert 1 - 1 / math.e**2 == pytest.approx(bound[0])


def test_lattice_count_bounds_hold_for_random_convex_polygons():
    rng = np.random.default_rng(7)
    for _ in range(200):
        # Random convex polygon: the hull of random points, in pixel units.
        from scipy.spatial import ConvexHull

        points = rng.uniform(0, 12, size=(8, 2)) * rng.uniform(0.05, 1.0, size=2)
        hull = points[ConvexHull(points).vertices]
        area, perimeter = st._polygon_area_perimeter(hull)
        ii, jj = np.meshgrid(np.arange(-1, 15) + 0.5, np.arange(-1, 15) + 0.5)
        centres = np.stack([ii.ravel(), jj.ravel()], 1)
        inside = np.ones(len(centres), bool)
        for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True):
            cross = (b[0] - a[0]) * (centres[:, 1] - a[1]) - (b[1] - a[1]) * (centres[:, 0] - a[0])
            inside &= cross >= 0  # ConvexHull vertices are counter-clockwise
        low, high = st.lattice_count_bounds(area, perimeter)
        assert low <= inside.sum() <= high


def test_loglog_slope_of_a_power_law_and_degenerate_input():
    x = np.logspace(0, 3, 7)
    assert st.loglog_slope(x, 5 * x**-2.0) == pytest.approx(-2.0)
    assert math.isnan(st.loglog_slope([1.0], [1.0]))


def test_checks_fail_on_nan_and_on_a_jump_larger_than_the_bound():
    stack = np.ones((4, 3, 3))
    stack[2, 1, 1] = np.nan
    assert not st._finite_check(stack, "x").passed
    # A NaN is the worst jump: the ratio check against any finite bound fails.
    assert not st._ratio_check("jump", st._step_jumps(stack), np.full(3, 0.5), "r").passed
    smooth = np.exp(np.linspace(0, 1, 5))[:, None] * np.ones((5, 4))
    bound = st.log_step_bound(np.exp(np.linspace(0, 1, 5)), 1.0)
    assert st._ratio_check("jump", st._step_jumps(smooth), bound, "r", slack=1e-9).passed
    assert not st._ratio_check("jump", st._step_jumps(smooth), 0.9 * bound, "r").passed


def test_pinhole_matches_the_camera_convention_of_the_package():
    from localillum.camera import project_points

    # Checked against the package's projection, itself tested against Mitsuba's pinhole formula.
    scene = st.noise_scenes(st.StabilityConfig(reference_resolution=33))["glossy_near_point"][0]
    points = np.array([[0.3, 0.0, -0.2], [-0.5, 0.1, 0.4], [0.0, 0.0, 0.0]])
    xy, _ = project_points(scene.camera, points)
    assert np.allclose(st._Pinhole.of(scene).project(points), xy, atol=1e-9)


def test_config_rejects_bad_values():
    with pytest.raises(ValueError, match="resolution"):
        st.StabilityConfig(resolution=48)
    with pytest.raises(ValueError, match="spp_ladder"):
        st.StabilityConfig(spp_ladder=(16, 4))


# ------------------------------------------------------------------------- empirical sweeps


@pytest.fixture(scope="module")
def shininess():
    return st.shininess_sweep(CONFIG)


@pytest.fixture(scope="module")
def distance():
    return st.distance_sweep(CONFIG)


@pytest.fixture(scope="module")
def grazing_light():
    return st.grazing_light_sweep(CONFIG)


def test_shininess_sweep_is_finite_bounded_and_smooth(shininess):
    assert len(shininess.values) == 30 and shininess.values[0] == 1 and shininess.values[-1] == 1e4
    assert shininess.passed, shininess.summary()
    # The bound is attained at the mirror pixel: the physical peak grows exactly like (n+2)/2.
    peak = np.asarray(shininess.series["physical peak"])
    assert peak[-1] / peak[0] == pytest.approx((0.3 + 0.6 * 10002 / 2) / (0.3 + 0.6 * 1.5), rel=1e-5)
    assert np.allclose(shininess.series["classic peak"], 0.9, rtol=1e-6)
    # The classic per-pixel Lipschitz bound k_s I_p dln(n) / e is tight (not vacuous).
    tight = shininess.check("classic per-pixel step <= k_s I_p dln(n)/e")
    assert 0.9 <= tight.measured <= 1.0 + 1e-4


def test_shininess_classic_mean_falls_toward_the_diffuse_part(shininess):
    mean = np.asarray(shininess.series["classic mean"])
    assert np.all(np.diff(mean) <= 1e-7)  # every pixel's (r.v)^n decreases with n
    # The per-pixel bound |dL| <= k_s I_p dln(n) / e holds for the mean, so its relative step is
    # at most that over max(M_i, M_i+1).
    step = 0.6 * np.abs(np.diff(np.log(shininess.values))) / math.e
    relative = np.abs(np.diff(mean)) / np.maximum(mean[:-1], mean[1:])
    assert np.all(relative <= step / np.maximum(mean[:-1], mean[1:]) * (1 + 1e-4))
    assert shininess.headline["classic max relative jump of the mean"] == pytest.approx(
        relative.max(), rel=1e-9
    )


def test_distance_sweep_bounds_and_inverse_square_growth(distance):
    assert distance.passed, distance.summary()
    assert distance.headline["1/d^2 peak growth peak(1e-3)/peak(1)"] == pytest.approx(1e6, rel=1e-4)
    assert distance.headline["1/d^2 fitted slope of the peak (far)"] == pytest.approx(-2.0, abs=1e-4)
    # Empirical attenuation: bounded by k_d I_p / c1 = 3.2 and the clamp by k_d I_p = 0.8.
    assert max(distance.series["empirical peak"]) <= 0.8 / 0.25 * (1 + 1e-6)
    assert max(distance.series["clamped peak"]) <= 0.8 * (1 + 1e-6)
    assert distance.series["physical peak"][0] == pytest.approx(0.8 / 1e-6, rel=1e-5)


def test_grazing_light_lambert_and_physical_are_continuous_and_vanish(grazing_light):
    for label in ("lambert", "physical phong"):
        for check in grazing_light.checks:
            if check.name.startswith(label):
                assert check.passed, check
    assert grazing_light.check("lambert per-pixel step <= 0.8 |d theta|").measured >= 0.99  # tight at 90 deg


def test_grazing_light_classic_lobe_jumps_at_the_horizon_by_its_closed_form(grazing_light):
    check = grazing_light.check("classic phong horizon jump = k_s I_p (r.v)^n (model discontinuity)")
    assert check.passed, check
    jump = next(v for k, v in grazing_light.headline.items() if k.startswith("classic phong jump"))
    assert jump > 0.05  # a real discontinuity of the classic model, not a rendering error
    assert grazing_light.check("classic phong = closed form per pixel").passed
    assert grazing_light.check("classic phong = 0 with the light below the plane").passed
    assert grazing_light.check("finite (classic phong)").passed


def test_grazing_light_classic_cut_is_coherent_at_exactly_90_degrees(grazing_light):
    # Found by this sweep: with the light exactly in the plane, n.l = +-1e-17 from rounding made
    # the classic lobe's n.l > 0 test light a random ~7 % of the pixels (fixed in illumination).
    assert grazing_light.check("classic phong coherent cut at n.l = 0 (exactly grazing light)").passed


def test_grazing_view_is_view_independent_for_lambert_and_degenerates_cleanly():
    sweep = st.grazing_view_sweep(CONFIG)
    assert sweep.passed, sweep.summary()
    covered = np.asarray(sweep.series["covered pixels"])
    assert covered[0] > 500 and covered[-1] <= CONFIG.resolution  # at 0 deg at most one row (a line)
    mean = np.asarray(sweep.series["lambert mean over covered"])
    assert np.allclose(mean[covered > 0], 0.8 * math.cos(math.radians(30)), rtol=1e-5)


def test_tessellation_sweep_converges_and_stays_finite():
    sweep = st.tessellation_sweep(CONFIG)
    assert sweep.passed, sweep.summary()
    rmse = np.asarray(sweep.series["rmse vs exact"])
    assert rmse[-1] < 1e-3 * rmse[0]
    assert sweep.headline["fitted order of the interior error"] == pytest.approx(-2.0, abs=0.3)
    assert len(sweep.extra["seconds"]) == len(sweep.values)
    # The fine render is close to the exact image: both references see the same coarse error.
    assert sweep.series["rmse vs n=1024"][0] == pytest.approx(rmse[0], rel=0.05)


def test_robustness_cases_render_finite_and_match_ray_casts():
    sweep = st.robustness_cases(CONFIG)
    assert sweep.passed, sweep.summary()
    names = " ".join(sweep.labels)
    for what in ("near plane", "behind the camera", "inside a sphere", "inside a box", "zero-area"):
        assert what in names
    coverage = dict(zip(sweep.labels, sweep.series["covered fraction"], strict=True))
    assert coverage["camera inside a sphere"] == 1.0 and coverage["camera inside a box"] == 1.0


def test_sliver_sweep_is_watertight_down_to_zero_area():
    sweep = st.sliver_sweep(CONFIG)
    assert sweep.passed, sweep.summary()
    assert sweep.values[-1] == 0.0 and sweep.headline["aspect ratio 2/eps at the smallest eps > 0"] >= 1e6
    assert sweep.series["covered pixels"] == sweep.series["expected pixels"]


def test_far_vertex_sweep_up_to_1e8():
    sweep = st.far_vertex_sweep(CONFIG)
    assert sweep.passed, sweep.summary()
    assert sweep.values[-1] == 1e8
    assert sweep.series["facing covered fraction"][-1] == 1.0


def test_sweeps_are_json_ready_and_plot(shininess, grazing_light):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    for sweep in (shininess, grazing_light):
        data = json.loads(json.dumps(sweep.to_dict(), allow_nan=False))
        assert data["values"] == list(sweep.values)
        assert data["passed"] == sweep.passed
        assert {c["name"] for c in data["checks"]} == {c.name for c in sweep.checks}
        figure = Figure(figsize=(4, 3))
        FigureCanvasAgg(figure)
        ax = sweep.plot(figure.add_subplot())
        assert len(ax.lines) == len(sweep.series) + len(sweep.bounds)
        figure.canvas.draw()
    for sweep in (shininess, grazing_light):
        title = sweep.plot(Figure().add_subplot()).get_title()
        assert ("all checks pass" in title) == sweep.passed and ("FAILED" in title) != sweep.passed


# --------------------------------------------------------------------------- reference side


@pytest.fixture(scope="module")
def cases():
    from reference.variant import select_variant

    variant = select_variant(CONFIG.variant)
    if variant.startswith("scalar"):
        # Still a correct renderer, but the Python Phong BSDF is 20-45x slower in scalar mode:
        # these ladders (up to 16384 spp) would take many minutes.
        pytest.skip(
            f"reference noise tests need a JIT Mitsuba variant (LLVM); got {variant}: install "
            "libllvm19 (README)"
        )
    return st.noise_scenes(CONFIG)


@pytest.mark.parametrize("name", ["diffuse_point", "phong1000_point"])
def test_reference_variance_falls_as_one_over_spp(cases, name):
    sweep = st.noise_ladder(*cases[name], CONFIG, name=name)
    check = sweep.check("variance ~ 1/spp (log-log slope)")
    assert check.passed, sweep.summary()
    assert abs(check.measured + 1.0) <= 0.35
    # Delta light, direct integrator: bounded samples, no firefly at any rung.
    assert max(sweep.series["firefly share"]) <= CONFIG.max_firefly_fraction
    json.dumps(sweep.to_dict(), allow_nan=False)


def test_trustworthy_spp_is_found_and_higher_for_phong_1000_than_diffuse(cases):
    # 5 % keeps the n = 1000 ladder at 16384 spp (a few seconds at 32 x 32 with LLVM); the
    # default 2 % target is reported by benchmarks/bench_stability.py.
    config = st.StabilityConfig(target=0.05)
    diffuse = st.trustworthy_spp(*cases["diffuse_point"], config=config, name="diffuse")
    glossy = st.trustworthy_spp(*cases["phong1000_point"], config=config, name="phong1000")
    assert diffuse.reached and glossy.reached, (diffuse.to_dict(), glossy.to_dict())
    assert glossy.spp > diffuse.spp
    last = glossy.rungs[-1]
    assert last.trustworthy and last.quantile_rse <= 0.05 and last.spp == glossy.spp
    assert all(not r.trustworthy for r in glossy.rungs[:-1])
    json.dumps(glossy.to_dict(), allow_nan=False)


@pytest.mark.slow
def test_fireflies_are_detected_for_a_small_light_under_gi_and_not_for_diffuse(cases):
    config = st.StabilityConfig(spp_ladder=(4, 16, 64), converged_factor=16)
    gi = st.noise_ladder(*cases["small_area_gi"], config, name="small_area_gi")
    diffuse = st.noise_ladder(*cases["diffuse_point"], config, name="diffuse_point")
    assert max(gi.series["firefly share"]) > config.max_firefly_fraction
    assert max(gi.series["max L / L_conv"]) > 1.3
    assert max(diffuse.series["firefly share"]) == 0.0
