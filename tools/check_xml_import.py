"""Issue 23's acceptance figures for imported XML scenes (Mitsuba on both sides, same spp).

    PYTHONPATH=. python3 tools/check_xml_import.py [--spp 1024] [--scenes a.xml b.xml]

For each scene (default: ``bsdf_diffuse_plain.xml`` and ``bsdf_plastic_shiny.xml`` of
``../shared/external/mitsuba-data/docs/scenes``), imported with ``--allow-outside``, at the size
its import measured at:

* two-seed noise: relMSE of the original XML with every translated stand-in put in (the scene the
  exactness check compares, with its box filter) rendered with two seeds (gi rung); the original
  XML's own two-seed noise is printed beside it: its film filter (a Gaussian in Mitsuba's
  documentation scenes) blurs the noise of neighbouring pixels together, about 3x below that of
  the box-filtered images compared;
* exactness: relMSE of the imported scene's own reference (``reference.render``, gi rung) against
  the original XML with every stand-in of the import put in (``reference.xmlimport.standins``;
  not the ``raster_only`` ones, such as an environment map's ambient constant: the imported scene
  renders the map itself):
  where the mapping says exact, the two are the same scene, so this is noise: the check is
  ``<= 2 x`` the two-seed noise;
* the import cause: relMSE of the imported scene's reference against the original XML;
* every approximation's stated size (the import's ``measured size``, paired seeds) against an
  independent measurement: the XML and the XML with that stand-in rendered with independent seeds
  at ``--spp`` samples, relMSE minus its noise part: within 10 %.

Prints one table per scene; exit 1 when a check fails.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from reference.render import render_reference  # noqa: E402
from reference.variant import import_mitsuba, select_variant  # noqa: E402
from reference.xmlimport import import_xml  # noqa: E402
from reference.xmlimport.loader import load_xml  # noqa: E402
from reference.xmlimport.standins import (  # noqa: E402
    PATH,
    build_scene,
    render_batches,
)

DOCS = ROOT.parent / "shared" / "external" / "mitsuba-data" / "docs" / "scenes"


def relmse(truth: np.ndarray, image: np.ndarray) -> float:
    return float(np.mean((image - truth) ** 2 / (truth * truth + 1e-2)))


def unpaired_size(original: np.ndarray, other: np.ndarray) -> tuple[float, float]:
    """relMSE of ``other`` against ``original`` ((K, H, W, 3) batches of independent seeds) minus
    its noise part mean(w (Var[O] + Var[S])) from the batch spreads."""
    o, s = original.mean(axis=0), other.mean(axis=0)
    w = 1.0 / (o * o + 1e-2)
    k = original.shape[0]
    noise = float(np.mean(w * (original.var(axis=0, ddof=1) + other.var(axis=0, ddof=1)) / k))
    return float(np.mean(w * (o - s) ** 2)) - noise, noise


def check(xml: Path, spp: int, folder: Path) -> bool:
    imported = import_xml(xml, folder / f"{xml.stem}.toml", allow_outside=True)
    record = next(iter(imported.measured.values()), None)
    mi = import_mitsuba(select_variant())
    _, loaded = load_xml(xml)
    width, height = (record["width"], record["height"]) if record else (96, 72)
    scene = imported.scene.with_camera(width=width, height=height)
    standins = list(imported.standins)
    batches = 8
    o0 = render_batches(mi, build_scene(mi, loaded, (), width, height, PATH), spp, batches, 11).mean(0)
    o1 = render_batches(mi, build_scene(mi, loaded, (), width, height, PATH), spp, batches, 12).mean(0)
    translated_in = [s for s in standins if not s.raster_only]
    all_in = render_batches(mi, build_scene(mi, loaded, translated_in, width, height, PATH), spp, batches, 13)
    again = render_batches(mi, build_scene(mi, loaded, translated_in, width, height, PATH), spp, batches, 15)
    translated = render_reference(scene, "gi", spp=spp, seed=14, progress=False)
    noise = relmse(all_in.mean(0), again.mean(0))
    exact = relmse(all_in.mean(0), np.asarray(translated.radiance, np.float64))
    cause = relmse(o0, np.asarray(translated.radiance, np.float64))
    ok = exact <= 2.0 * noise
    print(f"\n{xml.name} at {width}x{height}, {spp} spp (gi rung, Mitsuba on both sides)")
    print(f"  two-seed noise relMSE(all stand-ins in, s13 vs s15)    {noise:.4g}")
    print(f"  (the original XML's own, its film filter: {relmse(o0, o1):.4g})")
    print(
        f"  exact parts: relMSE(all stand-ins in, translated)       {exact:.4g}  "
        f"({exact / noise:.2f} x noise, limit 2) {'ok' if ok else 'FAIL'}"
    )
    print(f"  import cause: relMSE(original, translated)             {cause:.4g}")
    print("  approximation                      stated      re-measured   ratio")
    base = render_batches(mi, build_scene(mi, loaded, (), width, height, PATH), spp, batches, 21)
    for number, standin in enumerate(standins):
        stated = imported.measured[standin.item]["relmse"]
        other = render_batches(
            mi, build_scene(mi, loaded, (standin,), width, height, PATH), spp, batches, 31 + number
        )
        again, part = unpaired_size(base, other)
        ratio = stated / again if again > 0 else float("inf")
        good = abs(ratio - 1.0) <= 0.1
        ok &= good
        print(
            f"  {standin.item.split(' at ')[0][:34]:34s} {stated:10.4g}  {again:10.4g} (noise {part:.2g})  "
            f"{ratio:5.3f} {'ok' if good else 'FAIL'}"
        )
    return ok


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--spp", type=int, default=1024)
    parser.add_argument(
        "--scenes",
        nargs="*",
        default=[str(DOCS / "bsdf_diffuse_plain.xml"), str(DOCS / "bsdf_plastic_shiny.xml")],
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        results = [check(Path(s), args.spp, Path(folder)) for s in args.scenes]
    return 0 if all(results) else 1


if __name__ == "__main__":
    sys.exit(main())
