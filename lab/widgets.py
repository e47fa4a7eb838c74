"""The lab's controls as Jupyter widgets (ipywidgets): the same control table, the same sessions,
the same measures as the web page, for students who work in a notebook (``docs/lab.ipynb``).

``LabWidgets(scene, size=...)`` builds one widget per control of ``lab.controls.CONTROLS``
(sliders for numbers, log sliders where the page has them, drop-downs, check boxes), the raster,
Mitsuba and error images, and the measures table; moving a widget sends the same ``set`` message
the page sends (``lab.engine.ClientSession.handle``). Display ``lab.box``; ``lab.wait()`` blocks
until the Mitsuba side has converged and the numbers belong to the last change (for scripts and
the test that runs the notebook).
"""

from __future__ import annotations

import base64
import html
import io
import tempfile
import threading
from pathlib import Path
from typing import Any

import ipywidgets as widgets
import numpy as np
from PIL import Image as PILImage

from comparison.analysis.scene import display_exposure
from localillum.imageio import to_display_srgb
from localillum.testing import heat_map

from .controls import CONTROLS
from .engine import ClientSession, LabEngine
from .state import SceneLibrary

__all__ = ["LabWidgets"]


def _png(rgb: np.ndarray, exposure: float = 0.0, tonemap: str = "reinhard") -> bytes:
    pixels = np.round(255 * to_display_srgb(rgb, exposure=exposure, tonemap=tonemap)).astype(np.uint8)
    buffer = io.BytesIO()
    PILImage.fromarray(pixels).save(buffer, format="PNG")
    return buffer.getvalue()


def _decode(message: dict[str, Any], key: str = "data") -> np.ndarray:
    data = np.frombuffer(base64.b64decode(message[key]), dtype="<f4")
    return data.reshape(int(message["height"] if "height" in message else message["error_height"]), -1)


class LabWidgets:
    """The lab in a notebook (module docstring). cache_dir: the reference cache (default: a
    temporary folder); reference: False for the raster alone."""

    def __init__(
        self,
        scene: str = "phong_highlights",
        *,
        size: int = 128,
        cache_dir: str | Path | None = None,
        reference: bool = True,
    ) -> None:
        self._tmp = tempfile.TemporaryDirectory(prefix="localillum-lab-")
        cache = Path(cache_dir) if cache_dir is not None else Path(self._tmp.name) / "cache"
        self.engine = LabEngine(
            SceneLibrary(),
            cache_dir=cache,
            snapshot_dir=Path(self._tmp.name) / "snapshots",
            size=size,
            reference=reference,
            default_scene=scene,
        )
        self.controls: dict[str, widgets.Widget] = {}
        self._quiet = False
        self._changed = threading.Condition()
        self.last: dict[str, dict[str, Any]] = {}
        self.exposure = 0.0
        for spec in CONTROLS:
            self.controls[spec.name] = self._widget(spec)
        self.raster = widgets.Image(format="png")
        self.mitsuba = widgets.Image(format="png")
        self.error = widgets.Image(format="png")
        self.status = widgets.HTML()
        self.numbers = widgets.HTML()
        groups: dict[str, list[widgets.Widget]] = {}
        for spec in CONTROLS:
            groups.setdefault(spec.group, []).append(self.controls[spec.name])
        panel = widgets.Accordion(children=[widgets.VBox(v) for v in groups.values()])
        for i, title in enumerate(groups):
            panel.set_title(i, title)
        images = widgets.HBox(
            [
                widgets.VBox([widgets.Label(t), w])
                for t, w in (("raster", self.raster), ("Mitsuba", self.mitsuba), ("error", self.error))
            ]
        )
        self.box = widgets.HBox([panel, widgets.VBox([self.status, images, self.numbers])])
        self.session: ClientSession = self.engine.session(self._receive, scene)

    def _widget(self, spec: Any) -> widgets.Widget:
        style = {"description_width": "8em"}
        label = spec.symbol
        if spec.kind == "choice":
            w = widgets.Dropdown(options=list(spec.choices) or [""], description=label, style=style)
        elif spec.kind == "bool":
            w = widgets.Checkbox(description=label, style=style)
        elif spec.kind == "int":
            w = widgets.IntSlider(
                min=int(spec.minimum), max=int(spec.maximum), description=label, style=style
            )
        elif spec.log:
            w = widgets.FloatLogSlider(
                base=10, min=-2, max=np.log10(spec.maximum), description=label, style=style
            )
        else:
            w = widgets.FloatSlider(
                min=spec.minimum, max=spec.maximum, step=spec.step or 0.01, description=label, style=style
            )
        w.tooltip = spec.label

        def moved(change: dict[str, Any], name: str = spec.name) -> None:
            if not self._quiet:
                self.session.handle({"type": "set", "values": {name: change["new"]}})

        w.observe(moved, names="value")
        return w

    def set(self, **values: Any) -> None:
        """Move widgets as a student would (each one a message, in order)."""
        for name, value in values.items():
            self.controls[name].value = value

    def _receive(self, message: dict[str, Any]) -> None:
        kind = message["type"]
        if kind == "init":
            self._quiet = True
            self.controls["scene"].options = message["scenes"]
            self._quiet = False
        elif kind == "state":
            self._quiet = True
            try:
                self.controls["material"].options = message["materials"]
                self.controls["light"].options = list(range(len(message["lights"]))) or [0]
                for name, value in message["values"].items():
                    if name in self.controls and value is not None:
                        self.controls[name].value = value
            finally:
                self._quiet = False
        elif kind == "raster":
            rgb = _decode(message).reshape(message["height"], message["width"], 3)
            if not self.last.get("raster"):
                self.exposure = display_exposure(rgb)
            self.raster.value = _png(rgb, self.exposure)
            self.status.value = f"raster {message['ms']:.1f} ms, {message['triangles']} triangles"
        elif kind == "reference":
            rgb = _decode(message).reshape(message["height"], message["width"], 3)
            self.mitsuba.value = _png(rgb, self.exposure)
        elif kind == "measures":
            error = _decode(message, "error_data").reshape(message["error_height"], message["error_width"])
            scale = float(np.percentile(error, 99.5)) or 1.0
            self.error.value = _png(heat_map(error, scale), tonemap="clip")
            noise = "unknown" if message["noise"] is None else f"{message['noise']:.2g}"
            rows = [f"relMSE {message['relmse']:.4g} (reference noise {noise}, {message['spp']} spp)"]
            if message["highlight"]:
                h = message["highlight"]
                rows.append(
                    f"peak highlight error {h['relative_peak_error']:+.3f} ({html.escape(h['shape'])})"
                )
            if message["mach"]:
                rows.append(f"Mach-band strength {message['mach']['relative']:.3g} / peak")
            self.numbers.value = "<br>".join(rows)
        elif kind == "error":
            self.numbers.value = f"<b style='color:#b00020'>{html.escape(message['message'])}</b>"
        with self._changed:
            self.last[kind] = message
            self._changed.notify_all()

    def wait(self, timeout: float = 120.0) -> dict[str, Any]:
        """Block until the reference is converged and measured against the latest raster frame;
        returns that ``measures`` message."""
        self.engine.queue.submit(lambda: None).result(timeout)

        def settled() -> bool:
            ref, m, r = self.last.get("reference"), self.last.get("measures"), self.last.get("raster")
            return bool(
                ref and m and r and ref["done"] and m["spp"] == ref["spp"] and m["raster_seq"] == r["seq"]
            )

        with self._changed:
            if not self._changed.wait_for(settled, timeout):
                raise TimeoutError(f"the lab did not settle in {timeout:g} s")
        return self.last["measures"]

    def close(self) -> None:
        self.engine.forget(self.session)
        self.engine.close()
        self._tmp.cleanup()
