"""The fast shadow-map lookup (closed-form receiver depth, (k+1)^2 shared texel comparisons,
skipped cube faces) against the per-tap, per-texel ray evaluation written here from the
definition in ``localillum.shadows``' docstring (k x k bilinear taps, each blending its 2 x 2
nearest comparisons of the stored depth with the receiver plane's depth on the texel's ray)."""

import numpy as np
import pytest
from support.shadow_lookup_v1 import map_visibility_v1

from localillum import RenderSettings, parse_scene
from localillum.database import build_world, face_normals
from localillum.lights import expand_lights
from localillum.shadows import build_shadow_map, map_visibility

TAN_CAP = 10.0


def scene_with(light):
    return parse_scene(
        {
            "camera": {
                "origin": [0.0, 3.0, 5.5],
                "target": [0.0, 0.3, 0.0],
                "fov": 50.0,
                "width": 32,
                "height": 24,
            },
            "materials": {"m": {"k_d": 0.8}},
            "shapes": [
                {
                    "type": "rectangle",
                    "material": "m",
                    "transform": [{"scale": [4.0, 4.0, 1.0]}, {"rotate": {"axis": [1, 0, 0], "angle": -90}}],
                },
                {"type": "sphere", "material": "m", "center": [0.0, 0.75, 0.0], "radius": 0.75},
                {
                    "type": "box",
                    "material": "m",
                    "transform": [{"scale": 0.3}, {"translate": [-1.2, 0.5, 0.8]}],
                },
            ],
            "lights": [light],
        }
    )


def oracle_lookup(view, p, n, cos_theta, bias_constant, bias_slope, kernel):
    """The definition, one texel ray at a time per tap corner (as the first implementation did)."""
    xy, d = view.project(p)
    texel = view.texel_size(d)
    c = np.clip(np.abs(cos_theta), 1e-6, 1.0)
    bias = texel * (bias_constant + bias_slope * np.minimum(np.sqrt(1 - c * c) / c, TAN_CAP))
    radius = kernel // 2
    cap = texel * (radius + 2.0) * TAN_CAP
    total = np.zeros(p.shape[0])
    for dv in range(-radius, radius + 1):
        for du in range(-radius, radius + 1):
            tx, ty = xy[:, 0] + du - 0.5, xy[:, 1] + dv - 0.5
            i0, j0 = np.floor(tx), np.floor(ty)
            fx, fy = tx - i0, ty - j0
            lit = []
            for oi, oj in ((0, 0), (1, 0), (0, 1), (1, 1)):
                i = np.clip(i0 + oi, 0, view.width - 1).astype(int)
                j = np.clip(j0 + oj, 0, view.height - 1).astype(int)
                origin, direction = view.texel_rays(np.stack([i + 0.5, j + 0.5], axis=1))
                num = np.einsum("ij,ij->i", n, p - origin)
                den = np.einsum("ij,ij->i", n, direction)
                t = np.divide(num, den, out=d.copy(), where=np.abs(den) > 1e-12)
                plane = np.clip(t, d - cap, d + cap)
                lit.append((view.depth[j, i] >= plane - bias).astype(float))
            top = lit[0] + fx * (lit[1] - lit[0])
            bottom = lit[2] + fx * (lit[3] - lit[2])
            total += top + fy * (bottom - top)
    return total / kernel**2


def oracle_visibility(shadow_map, p, n, kernel, bias=(1.0, 1.0)):
    if shadow_map.position is None:
        view = shadow_map.views[0]
        cos = n @ view.view_from_world[2, :3]
        return oracle_lookup(view, p, n, cos, *bias, kernel)
    to_light = shadow_map.position - p
    cos = np.einsum("ij,ij->i", n, to_light) / np.linalg.norm(to_light, axis=1)
    out = np.ones(p.shape[0])
    if shadow_map.kind == "perspective":
        inside = shadow_map.views[0].project(p)[1] > 0
        out[inside] = oracle_lookup(shadow_map.views[0], p[inside], n[inside], cos[inside], *bias, kernel)
        return out
    local = -to_light @ shadow_map.cube_from_world.T
    axis = np.argmax(np.abs(local), axis=1)
    face = 2 * axis + (local[np.arange(p.shape[0]), axis] < 0)
    for k in range(6):
        sel = face == k
        if sel.any():
            view = shadow_map.views[k]
            assert view is not None, f"cube face {k} was skipped but points look it up"
            out[sel] = oracle_lookup(view, p[sel], n[sel], cos[sel], *bias, kernel)
    return out


LIGHTS = [
    {"type": "point", "position": [1.5, 2.5, 1.5], "intensity": 6.0},
    {"type": "directional", "direction": [-0.5, -1.0, -0.6], "intensity": 0.7},
    {
        "type": "spot",
        "position": [0.5, 2.5, 0.5],
        "direction": [0.0, -1.0, 0.0],
        "cutoff": 40.0,
        "falloff": "linear",
        "beam_width": 20.0,
        "intensity": 3.0,
    },
]


@pytest.mark.parametrize("kernel", [1, 3, 5])
@pytest.mark.parametrize("light", LIGHTS)
def test_fast_lookup_matches_the_per_texel_ray_definition(light, kernel):
    scene = scene_with(light)
    settings = RenderSettings(tessellation=24)
    world = build_world(scene, settings)
    rng = np.random.default_rng(1)
    faces = rng.integers(0, world.faces.shape[0], 4000)
    bary = rng.dirichlet([1.0, 1.0, 1.0], faces.size)
    p = np.einsum("pk,pkc->pc", bary, world.p_world[world.faces[faces]])
    n, _ = face_normals(world.p_world, world.faces[faces])
    # Receivers: the sampled faces (the cube faces they cannot reach are skipped).
    shadow_map = build_shadow_map(
        world, expand_lights(scene, settings)[0], 256, receivers_world=p, receiver_faces=np.unique(faces)
    )
    got = map_visibility(shadow_map, p, n, kernel=kernel)
    expected = oracle_visibility(shadow_map, p, n, kernel)
    shadowed = expected < 1.0
    assert 50 < shadowed.sum() < p.shape[0] - 50  # lit and shadowed points
    # Equal up to rounding, except at knife edges of single comparisons (float32 plane offsets).
    close = np.abs(got - expected) <= 1e-9
    assert close.mean() >= 0.998, f"{(~close).sum()} of {close.size} differ"
    assert np.all(got[close] == got[close].clip(0, 1))
    np.testing.assert_array_equal(got[expected == 0.0] == 0.0, np.ones((expected == 0.0).sum(), bool))


AREA = {
    "type": "area",
    "radiance": 8.0,
    "transform": [
        {"scale": [0.5, 0.5, 1.0]},
        {"rotate": {"axis": [1.0, 0.0, 0.0], "angle": 90.0}},
        {"translate": [0.3, 2.8, 0.3]},
    ],
}
WIDE_SPOT = {
    "type": "spot",
    "position": [0.5, 2.5, 0.5],
    "direction": [0, -1, 0],
    "cutoff": 90.0,
    "intensity": 3.0,
}


def hard_points(world, rng, light):
    """Points that reach every branch of the lookup: on the faces (lit and shadowed), anywhere
    in a box around the scene with random normals (outside a spot's map, beyond a directional
    map's border, behind a hemicube), zero normals (the |den| guard), normals at grazing angles
    to the light (the clamp), the light's own position."""
    faces = rng.integers(0, world.faces.shape[0], 3000)
    bary = rng.dirichlet([1.0, 1.0, 1.0], faces.size)
    on = np.einsum("pk,pkc->pc", bary, world.p_world[world.faces[faces]])
    n_on, _ = face_normals(world.p_world, world.faces[faces])
    box = rng.uniform([-4.0, -1.0, -4.0], [4.0, 4.0, 4.0], (1500, 3))
    n_box = rng.normal(size=box.shape)
    n_box /= np.linalg.norm(n_box, axis=1, keepdims=True)
    n_box[:100] = 0.0
    centre = np.asarray(light.position if light.position is not None else [0.0, 0.0, 0.0])
    to_light = centre - on[:500] if light.position is not None else -np.asarray(light.direction)
    grazing = np.cross(np.broadcast_to(to_light, (500, 3)), rng.normal(size=(500, 3)))
    grazing /= np.linalg.norm(grazing, axis=1, keepdims=True)
    p = np.concatenate([on, box, on[:500], centre[None]])
    n = np.concatenate([n_on, n_box, grazing, [[0.0, 1.0, 0.0]]])
    order = rng.permutation(p.shape[0])
    return p[order], n[order]


@pytest.mark.parametrize("kernel", [1, 3, 5, 9])
@pytest.mark.parametrize(
    "light", [*LIGHTS, WIDE_SPOT, AREA], ids=["point", "directional", "spot", "wide_spot", "area"]
)
def test_lookup_is_bit_for_bit_the_first_implementation(light, kernel):
    """The rewritten lookup (one stable sort instead of a mask per cube face, blocks, one stacked
    depth array, bounds that skip the guard and the clamp) against the first vectorised lookup
    kept verbatim in tests/support/shadow_lookup_v1.py: the same bits for every point, whether
    the points come in one call, in calls of 777 or one or two at a time (a (1, 3) row is
    multiplied by NumPy's matrix-vector path, rounded apart), at every kernel size (k = 9 sums
    8 middle rows: NumPy's pairwise order)."""
    scene = scene_with(light)
    settings = RenderSettings(tessellation=16, area_light_samples=2)
    world = build_world(scene, settings)
    rng = np.random.default_rng(7)
    sample = expand_lights(scene, settings)[-1]
    p, n = hard_points(world, rng, sample)
    # Receivers on the floor only: cube faces looking up are skipped, points there stay lit.
    floor = np.flatnonzero(world.face_shape == 0)
    shadow_map = build_shadow_map(world, sample, 128, receivers_world=None, receiver_faces=floor)
    if shadow_map.kind == "cube":
        assert any(view is None for view in shadow_map.views)
    expected = map_visibility_v1(shadow_map, p, n, kernel=kernel)
    assert 0.05 < np.mean(expected < 1.0) < 0.95
    np.testing.assert_array_equal(map_visibility(shadow_map, p, n, kernel=kernel), expected)
    for count in (777, 2, 1):  # both group by face; a one-row product is rounded apart (in both)
        calls = [slice(s, s + count) for s in range(0, p.shape[0] if count > 2 else 60, count)]
        got = [map_visibility(shadow_map, p[s], n[s], kernel=kernel) for s in calls]
        old = [map_visibility_v1(shadow_map, p[s], n[s], kernel=kernel) for s in calls]
        np.testing.assert_array_equal(np.concatenate(got), np.concatenate(old))


def test_the_stacked_depth_is_the_views_depth():
    """ShadowMap.depth stacks the rendered views (no copy: the views' arrays are its slices)."""
    scene = scene_with(AREA)
    settings = RenderSettings(tessellation=16, area_light_samples=1)
    world = build_world(scene, settings)
    shadow_map = build_shadow_map(world, expand_lights(scene, settings)[0], 64)
    assert shadow_map.views[5] is None and shadow_map.slot.tolist() == [0, 1, 2, 3, 4, -1]
    for view, slot in zip(shadow_map.views[:5], shadow_map.slot[:5], strict=True):
        assert np.shares_memory(view.depth, shadow_map.depth)
        np.testing.assert_array_equal(view.depth, shadow_map.depth[slot])
    assert not shadow_map.depth.flags.writeable


@pytest.mark.parametrize("kernel", [1, 3, 5])
@pytest.mark.parametrize(
    "light", [LIGHTS[0], LIGHTS[1], LIGHTS[2], AREA], ids=["point", "directional", "spot", "area"]
)
def test_lookup_terms_are_those_of_the_first_implementation(light, kernel):
    """The per-point terms of the lookup (issue 20's second round computes them with fewer
    passes: columns instead of (N, 2) pairs, offsets as steps + one exact bracket, in-place
    bias and clamp) against the formulas of tests/support/shadow_lookup_v1.py, bit for bit,
    and the bound that lets a pass skip the clamp: |slope| <= reach at every texel. A last-bit
    change of a term flips a comparison only at a knife edge, which the end-to-end test above
    rarely meets; this test sees it."""
    scene = scene_with(light)
    settings = RenderSettings(tessellation=16, area_light_samples=1)
    world = build_world(scene, settings)
    sample = expand_lights(scene, settings)[0]
    p, n = hard_points(world, np.random.default_rng(9), sample)
    shadow_map = build_shadow_map(world, sample, 128)
    checked, clamps = 0, 0
    for slot, view in enumerate(view for view in shadow_map.views if view is not None):
        xy, d, _, _ = view.plane_depth_coefficients(p, n)
        front = (d > 0) & (np.abs(xy) < 1e6).all(axis=1)  # in front of the view (any face)
        margin = kernel // 2 + 1
        within = front & (xy >= margin + 1).all(axis=1) & (xy < view.width - margin - 1).all(axis=1)
        # Points of the map's interior (no texel clamped: the fast offsets) and all points in
        # front (the border clamps some: the clamped offsets).
        for pick, clamped in ((within, False), (front, True)):
            if pick.sum() < 50:
                continue
            clamps += check_terms(view, slot, p[pick], n[pick], shadow_map.position, kernel, clamped)
            checked += 1
    assert checked >= 2 and (clamps or shadow_map.kind == "orthographic")


def check_terms(view, slot, q, m, position, kernel, clamped) -> bool:
    """Compare the terms (assert) and say whether the border clamped some texel."""
    from localillum.shadow_lookup import _TAN_CAP, _Taps

    if position is None:
        cos = m @ view.view_from_world[2, :3]
    else:
        to_light = position - q
        cos = np.einsum("ij,ij->i", m, to_light) / np.linalg.norm(to_light, axis=1)
    taps = _Taps(view, slot, q, m, cos, 0.7, 1.3, kernel)
    xy, d, g, base = view.plane_depth_coefficients(q, m)
    texel = view.texel_size(d)
    c = np.clip(np.abs(cos), 1e-6, 1.0)
    bias = texel * (0.7 + 1.3 * np.minimum(np.sqrt(1.0 - c * c) / c, _TAN_CAP))
    radius = kernel // 2
    steps = np.arange(-radius, radius + 2)
    tx, ty = xy[:, 0] - 0.5, xy[:, 1] - 0.5
    i0, j0 = np.floor(tx), np.floor(ty)
    cols = np.clip(i0[:, None] + steps, 0, view.width - 1)
    rows = np.clip(j0[:, None] + steps, 0, view.height - 1)
    some_clamped = bool(np.any(cols != i0[:, None] + steps) or np.any(rows != j0[:, None] + steps))
    assert clamped or not some_clamped
    g32 = g.astype(np.float32)
    dx = (cols + 0.5 - xy[:, :1]).astype(np.float32) * g32[:, :1]
    dy = (rows + 0.5 - xy[:, 1:]).astype(np.float32) * g32[:, 1:]
    expected = {
        "bias": bias.astype(np.float32),
        "cap": (texel * (radius + 2.0) * _TAN_CAP).astype(np.float32),
        "fx": tx - i0,
        "fy": ty - j0,
        "sx": dx.T,
        "sy": dy.T,
        "col": cols.T.astype(np.int64),
        "row": (rows.T * view.width + slot * view.width * view.height).astype(np.int64),
        "d": d,
        "neg_d32": -d.astype(np.float32),
        "base32": base.astype(np.float32),
    }
    for name, want in expected.items():
        got = getattr(taps, name)
        assert got.dtype == want.dtype and got.tobytes() == want.tobytes(), name
    slope = taps.sy[:, None, :] + taps.sx[None, :, :]  # float32, as each pass forms it
    assert np.all(np.abs(slope).max(axis=(0, 1)) <= taps.reach)
    if not taps.clamped:  # the bound that lets the passes skip the clamp holds at every texel
        with np.errstate(divide="ignore", invalid="ignore"):
            delta = taps.neg_d32 * slope / (slope + taps.base32) if taps.perspective else slope
        assert np.all(np.abs(delta) <= taps.cap)
    return some_clamped
