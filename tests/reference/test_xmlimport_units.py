"""Issue 24, item 3: the importer's units for point, spot and directional emitters, asserted with
the constants written here (not with ``localillum.radiometry``, which the importer uses): Mitsuba's
point and spot ``intensity`` I [W/sr] and directional ``irradiance`` E [W/m^2] become the scene's
empirical I_p = I / pi and E / pi (docs/CONVENTIONS.md), and a Lambertian surface then reflects the
same radiance in the rasterizer as in Mitsuba (checked in closed form: L = rho I cos / (pi d^2))."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from localillum import RenderSettings, render
from reference.xmlimport import import_xml
from reference.xmlimport.materials import lobe_albedo

SENSOR = (
    '<sensor type="perspective"><float name="fov" value="30"/>'
    '<transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/>'
    '</transform><film type="hdrfilm"><integer name="width" value="9"/>'
    '<integer name="height" value="9"/></film></sensor>'
)


def _import(tmp_path: Path, emitters: str):
    xml = tmp_path / "units.xml"
    # A unit square facing +z at the origin, rho = 0.5, and the emitters.
    xml.write_text(
        f'<scene version="3.0.0">{SENSOR}<shape type="rectangle"><bsdf type="diffuse">'
        '<rgb name="reflectance" value="0.5"/></bsdf></shape>' + emitters + "</scene>"
    )
    return import_xml(xml, tmp_path / "units.toml")


def test_point_spot_and_directional_units(tmp_path: Path) -> None:
    imported = _import(
        tmp_path,
        '<emitter type="point"><point name="position" x="0" y="0" z="2"/>'
        '<rgb name="intensity" value="10, 5, 2.5"/></emitter>'
        '<emitter type="spot"><transform name="to_world"><lookat origin="0, 0, 3" target="0, 0, 0"/>'
        '</transform><rgb name="intensity" value="7"/><float name="cutoff_angle" value="40"/></emitter>'
        '<emitter type="directional"><vector name="direction" x="0" y="0" z="-1"/>'
        '<rgb name="irradiance" value="3"/></emitter>',
    )
    lights = {light.kind: light for light in imported.scene.lights}
    np.testing.assert_allclose(lights["point"].intensity, np.array([10.0, 5.0, 2.5]) / math.pi, rtol=1e-6)
    np.testing.assert_allclose(lights["spot"].intensity, 7.0 / math.pi, rtol=1e-6)
    np.testing.assert_allclose(lights["directional"].intensity, 3.0 / math.pi, rtol=1e-6)
    notes = {entry.item: entry.note for entry in imported.mapping.entries}
    assert any(
        "W/sr" in note and "I_p = I/pi" in note for item, note in notes.items() if "PointLight" in item
    )


def test_an_imported_point_light_lights_the_closed_form(tmp_path: Path) -> None:
    # The physical answer at the centre pixel: L = (rho / pi) I cos / d^2 with I = 10 W/sr, d = 2,
    # cos = 1: 0.5 / pi * 10 / 4. The raster of the imported scene must give it.
    imported = _import(
        tmp_path,
        '<emitter type="point"><point name="position" x="0" y="0" z="2"/><rgb name="intensity" value="10"/></emitter>',
    )
    image = render(imported.scene, RenderSettings(shading="phong"))
    np.testing.assert_allclose(image.radiance[4, 4], 0.5 / math.pi * 10.0 / 4.0, rtol=1e-5)


def test_emitters_placed_by_to_world(tmp_path: Path) -> None:
    # A point light placed by its to_world (no position) and a directional light given by a
    # to_world whose z axis is the direction (no direction vector): Mitsuba's conventions.
    imported = _import(
        tmp_path,
        '<emitter type="point"><transform name="to_world"><translate x="0.5" y="-1" z="2"/></transform>'
        '<rgb name="intensity" value="1"/></emitter>'
        '<emitter type="directional"><transform name="to_world">'
        '<lookat origin="0, 0, 0" target="1, 0, -1" up="0, 1, 0"/></transform>'
        '<rgb name="irradiance" value="1"/></emitter>',
    )
    lights = {light.kind: light for light in imported.scene.lights}
    np.testing.assert_allclose(lights["point"].position, [0.5, -1.0, 2.0], atol=1e-6)
    np.testing.assert_allclose(
        lights["directional"].direction, np.array([1.0, 0.0, -1.0]) / math.sqrt(2.0), atol=1e-6
    )


@pytest.mark.parametrize(("theta", "n"), [(0.0, 1.0), (30.0, 10.0), (60.0, 100.0), (15.0, 400.0)])
def test_the_fit_s_lobe_albedo_is_the_local_blinn_lobe_integrated_over_outgoing_directions(theta, n):
    """``lobe_albedo`` (a half-vector grid) against an independent quadrature over the outgoing
    hemisphere of the normalised Blinn-Phong lobe, (n + 8) / (8 pi) (n . h)^n cos(theta_o) (the
    constant as Akenine-Moller et al. give it): the fit's k_s divides by this albedo, so a wrong
    normalisation there moves k_s and the stated sizes with it, which the size check cannot see."""
    wi = np.array([math.sin(math.radians(theta)), 0.0, math.cos(math.radians(theta))])
    cells = 1200
    t = (np.arange(cells) + 0.5) * (math.pi / 2 / cells)
    p = (np.arange(2 * cells) + 0.5) * (math.pi / cells)
    tt, pp = np.meshgrid(t, p, indexing="ij")
    wo = np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], -1)
    h = wo + wi
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    f = (n + 8.0) / (8.0 * math.pi) * np.clip(h[..., 2], 0.0, None) ** n
    d_omega = np.sin(tt) * (math.pi / 2 / cells) * (math.pi / cells)
    expected = float(np.sum(f * wo[..., 2] * d_omega))
    assert expected > 0.2
    assert lobe_albedo(theta, n) == pytest.approx(expected, rel=2e-3)
