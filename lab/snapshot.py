""" "Save this state": a static page of what a client sees, to share or put on a course site.

``<snapshot_dir>/<scene>-<time>-<digest>/index.html`` holds the raster and Mitsuba images (PNG, and
the report viewer's EXR and values files, ``comparison.figures.viewer_files``), the error map, every number
shown with its noise, and the full state (``state.json``: control values and edits, enough to set
the lab to it again). The page uses the report's viewer (``comparison.site.viewer_block``) and its
stylesheet, written beside the snapshot folders as the report writes them beside its pages.
Everything is written atomically; a folder appears complete or not at all.
"""

from __future__ import annotations

import html
import json
import os
import shutil
import tempfile
import time
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from comparison.analysis.scene import display_exposure
from comparison.figures.viewer_files import write_viewer_files
from comparison.results.files import write_text
from comparison.site.viewer_block import viewer_script, viewer_section
from localillum.hashing import stable_hash
from localillum.imageio import write_png_preview
from localillum.testing import heat_map

from .measures import Measures
from .state import control_values

__all__ = ["write_snapshot"]


def _number(value: float | None, digits: int = 4) -> str:
    return "&ndash;" if value is None else f"{value:.{digits}g}"


def _measures_rows(measures: Measures | None) -> str:
    if measures is None:
        return "<tr><td class='l' colspan='3'>not measured yet</td></tr>"
    rows = [("relMSE", measures.relmse, measures.noise)]
    if measures.delta_e is not None:
        rows.append(("CIEDE2000 (mean)", measures.delta_e, None))
    if measures.highlight:
        rows.append(
            (
                f"peak highlight error ({html.escape(measures.highlight['shape'])})",
                measures.highlight["relative_peak_error"],
                measures.highlight["noise"],
            )
        )
    if measures.mach:
        rows.append(
            (
                f"Mach-band strength (row {measures.mach['row']})",
                measures.mach["relative"],
                measures.mach["noise"],
            )
        )
    return "".join(
        f"<tr><td class='l'>{name}</td><td>{_number(value)}</td><td>{_number(noise, 2)}</td></tr>"
        for name, value, noise in rows
    )


def write_snapshot(snapshot_dir: Path, frame: Any, reference: Any, measures: Measures | None) -> Path:
    """Write the snapshot of a raster ``frame`` (``lab.engine.RasterFrame``), a ``reference``
    (``lab.progressive.ReferenceUpdate``) and their ``measures``; returns its folder."""
    snapshot_dir = Path(snapshot_dir)
    snapshot_dir.mkdir(parents=True, exist_ok=True)
    state = frame.state
    values = control_values(frame.scene, state)
    record = {
        "values": values,
        "materials": {k: dict(v) for k, v in state.materials.items()},
        "lights": {str(k): dict(v) for k, v in state.lights.items()},
        "reference": {"spp": reference.spp, "passes": reference.passes, "done": reference.done},
        "raster_ms": frame.seconds * 1e3,
        "measures": None if measures is None else measures.to_json(),
        "scene_hash": frame.scene.content_hash(),
    }
    digest = stable_hash(record)[:10]
    name = f"{state.scene}-{time.strftime('%Y%m%d-%H%M%S')}-{digest}"
    final = snapshot_dir / name
    work = Path(tempfile.mkdtemp(prefix=".snapshot-", dir=snapshot_dir))
    try:
        raster = np.asarray(frame.image.radiance, np.float32)
        truth = np.asarray(reference.radiance, np.float32)
        exposure = display_exposure(truth)
        write_png_preview(work / "raster.png", raster, exposure=exposure, tonemap="reinhard")
        write_png_preview(work / "reference.png", truth, exposure=exposure, tonemap="reinhard")
        images = [
            ("raster", "raster (NumPy)", "raster.png", raster),
            ("reference", "Mitsuba", "reference.png", truth),
        ]
        if measures is not None:
            scale = float(np.percentile(measures.error_map, 99.5)) or 1.0
            write_png_preview(work / "error.png", heat_map(measures.error_map, scale))
        entries = write_viewer_files(work, images, truth, {"reference": reference.variance})
        write_text(work / "state.json", json.dumps(record, indent=2, sort_keys=True, default=float))
        settings = "".join(
            f"<tr><td class='l'>{html.escape(str(k))}</td><td class='l'>{html.escape(str(v))}</td></tr>"
            for k, v in values.items()
        )
        error_img = (
            f"<figure><img class='px' src='error.png' alt='error map'><figcaption>per-pixel "
            f"{html.escape(measures.error_kind)}, white = the 99.5th percentile</figcaption></figure>"
            if measures is not None
            else ""
        )
        page = (
            "<!DOCTYPE html><html><head><meta charset='utf-8'>"
            f"<title>localillum lab: {html.escape(state.scene)}</title>"
            "<link rel='stylesheet' href='../style.css'></head><body>"
            f"<h1>localillum lab snapshot: {html.escape(state.scene)}</h1>"
            f"<p class='note'>Raster frame {frame.seconds * 1e3:.1f} ms, {frame.image.triangle_count} "
            f"triangles; Mitsuba {html.escape(values['rung'])} at {reference.spp} spp "
            f"({reference.passes} passes{', converged' if reference.done else ', still refining'}), "
            f"seed {values['seed']}.</p>"
            "<div class='strip'>"
            "<figure><img class='px' src='raster.png' alt='raster'><figcaption>raster</figcaption></figure>"
            "<figure><img class='px' src='reference.png' alt='Mitsuba'><figcaption>Mitsuba</figcaption></figure>"
            f"{error_img}</div>"
            "<h2>Measures</h2><table><tr><th class='l'>measure</th><th>value</th><th>reference noise</th></tr>"
            f"{_measures_rows(measures)}</table>"
            + viewer_section([e.to_json() for e in entries], exposure)
            + "<h2>Settings</h2><table>"
            f"{settings}</table><p class='note'>All of it in <a href='state.json'>state.json</a>.</p>"
            "</body></html>"
        )
        write_text(work / "index.html", page)
        os.replace(work, final)
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    write_text(snapshot_dir / "viewer.js", viewer_script())
    css = resources.files("comparison.site").joinpath("style.css").read_text(encoding="utf-8")
    write_text(snapshot_dir / "style.css", css)
    return final
