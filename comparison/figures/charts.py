"""Figures of the report: gap waterfall, speed/accuracy chart, error heat maps (matplotlib, Agg).

Figures are built on ``matplotlib.figure.Figure`` with an Agg canvas (no pyplot, no global figure
state) and saved as PNG and SVG. The SVG is reproducible: ``svg.hashsalt`` is fixed (ids do not
depend on a random salt) and the ``Date`` metadata is dropped, so the same data give the same
bytes. Every write is atomic.
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from localillum.radiometry import REC709_LUMINANCE

from ..results.files import write_text

__all__ = [
    "RC",
    "gap_chart",
    "heatmap_figure",
    "noise_chart",
    "save_figure",
    "series_chart",
    "stability_chart",
    "step_maps_figure",
    "sweep_chart",
]

#: matplotlib settings of every figure (applied with rc_context, never globally).
RC: dict[str, Any] = {
    "svg.hashsalt": "localillum-report",
    "svg.fonttype": "none",
    "font.size": 8.0,
    "axes.titlesize": 9.0,
    "axes.labelsize": 8.0,
    "legend.fontsize": 7.0,
    "figure.dpi": 100.0,
    "savefig.dpi": 100.0,
    "path.simplify": False,
}

STEP_COLOURS = ("#4c72b0", "#8172b2", "#937860", "#c44e52", "#dd8452")


def _new_figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def save_figure(figure, stem: str | Path) -> tuple[Path, Path]:
    """Write ``stem``.png and ``stem``.svg (reproducible SVG: module docstring)."""
    import matplotlib

    stem = Path(stem)
    written = []
    with matplotlib.rc_context(RC):  # type: ignore[arg-type]  # RC holds valid rcParams keys (typed as Literal)
        # Lay the figure out once, in the PNG's draw (constrained layout is the slow part of a
        # save), then freeze it for the SVG, so that both show the same layout.
        for suffix, metadata in ((".png", {"Software": None}), (".svg", {"Date": None})):
            buffer = io.BytesIO()
            figure.savefig(buffer, format=suffix[1:], metadata=metadata)
            figure.set_layout_engine("none")
            written.append(write_text(stem.with_suffix(suffix), buffer.getvalue()))
    return written[0], written[1]


def _in_rc(function):
    def wrapped(*args, **kwargs):
        import matplotlib

        with matplotlib.rc_context(RC):  # type: ignore[arg-type]  # RC holds valid rcParams keys (typed as Literal)
            return function(*args, **kwargs)

    wrapped.__doc__ = function.__doc__
    wrapped.__name__ = function.__name__
    return wrapped


@_in_rc
def gap_chart(gap: dict, ambient: dict | None, title: str):
    """Three panels: relMSE shares as a waterfall, mean signed error as a waterfall, ambient fit.

    gap: :meth:`comparison.gap.chain.GapDecomposition.to_dict`; ambient: :meth:`AmbientFit.to_dict`.
    """
    figure = _new_figure(10.0, 3.4)
    axes = figure.subplots(1, 3, width_ratios=[1.3, 1.3, 1.0])
    steps = gap["steps"]
    labels = [s["label"].split(" (")[0] for s in steps]
    for ax, key, total_key, name in (
        (axes[0], "relmse_share", "total_relmse", "relMSE share c_k"),
        (axes[1], "mean_signed", "total_mean_signed", "mean signed error e_k (radiance)"),
    ):
        start = 0.0
        levels = [0.0, gap[total_key]]
        for i, step in enumerate(steps):
            value = step[key]
            levels += [start, start + value]
            ax.bar(
                i,
                value,
                bottom=start,
                color=STEP_COLOURS[i % len(STEP_COLOURS)],
                edgecolor="black",
                linewidth=0.4,
            )
            if i:
                ax.plot([i - 1.4, i + 0.4], [start, start], color="grey", linewidth=0.5)
            if key == "relmse_share" and gap["total_relmse"] > 0:
                ax.text(
                    i,
                    start + value,
                    f"{100 * value / gap['total_relmse']:.0f}%",
                    ha="center",
                    va="bottom" if value >= 0 else "top",
                    fontsize=6.5,
                )
            start += value
        ax.bar(len(steps), gap[total_key], color="#555555", edgecolor="black", linewidth=0.4)
        ax.axhline(0.0, color="black", linewidth=0.6)
        # Explicit limits with room for the percentage labels: autoscaling ignores text, and a
        # waterfall whose running sum overshoots the total (shares > 100 %) lost its tallest label.
        low, high = min(levels), max(levels)
        room = 0.18 * ((high - low) or 1.0)
        ax.set_ylim(low - (room if low < 0 else 0.02 * room), high + room)
        ax.set_xticks(range(len(steps) + 1), [*labels, "total"], rotation=35, ha="right")
        ax.set_ylabel(name)
    axes[0].set_title("share of relMSE(GI, empirical)")
    axes[1].set_title("signed error: empirical - GI")
    ax = axes[2]
    if ambient:
        names = ["no ambient", "scene's I_a", f"best I_a={ambient['best_ambient']:.3g}", "best RGB"]
        values = [
            ambient["relmse_without"],
            ambient["relmse_scene"],
            ambient["relmse_best"],
            ambient["relmse_best_rgb"],
        ]
        ax.bar(
            range(4),
            values,
            color=["#999999", "#bbbbbb", "#55a868", "#8cc08c"],
            edgecolor="black",
            linewidth=0.4,
        )
        ax.set_xticks(range(4), names, rotation=35, ha="right")
        ax.set_ylabel("relMSE vs GI")
        ax.set_title(f"ambient term (recovers {100 * ambient['recovered']:.0f}%)")
    else:
        ax.set_axis_off()
    figure.suptitle(title)
    return figure


RENDERER_STYLE = {
    ("rasterizer", "flat"): ("s", "#4c72b0"),
    ("rasterizer", "gouraud"): ("^", "#55a868"),
    ("rasterizer", "phong"): ("o", "#c44e52"),
    ("reference", "direct"): ("D", "#8172b2"),
    ("reference", "gi"): ("P", "#222222"),
    ("reference", "unshadowed"): ("x", "#937860"),
    ("rasterizer", "radiosity"): ("v", "#dd8452"),
}


@_in_rc
def sweep_chart(sweep: dict, title: str):
    """Error (relMSE vs converged GI) against median time, log-log, Pareto front, budget, pick.

    sweep: :meth:`comparison.sweep.points.SweepResult.to_dict`.
    """
    figure = _new_figure(6.4, 4.2)
    ax = figure.subplots()
    points = sweep["points"]
    floor = 1e-12
    groups: dict = {}
    for i, p in enumerate(points):
        kind = p["params"].get("shading") if p["renderer"] == "rasterizer" else p["params"].get("integrator")
        if p["params"].get("indirect", "none") != "none":
            kind = "radiosity"  # annotated below with its precomputation (not part of the time axis)
        groups.setdefault((p["renderer"], kind), []).append(i)
    for (renderer, kind), indices in groups.items():
        marker, colour = RENDERER_STYLE.get((renderer, kind), ("o", "grey"))
        t = [points[i]["seconds"] for i in indices]
        e = [max(points[i]["relmse"], floor) for i in indices]
        label = f"{'raster' if renderer == 'rasterizer' else 'Mitsuba'} {kind}"
        if renderer == "reference":
            order = np.argsort(t)
            ax.plot(np.array(t)[order], np.array(e)[order], color=colour, linewidth=0.8, alpha=0.7)
            for i in indices:
                ax.annotate(
                    f"{points[i]['params'].get('spp')}",
                    (points[i]["seconds"], max(points[i]["relmse"], floor)),
                    textcoords="offset points",
                    xytext=(3, 3),
                    fontsize=6,
                    color=colour,
                )
        if kind == "radiosity":
            for i in indices:
                ax.annotate(
                    f"+{points[i].get('precompute_seconds') or 0:.3g} s pre.",
                    (points[i]["seconds"], max(points[i]["relmse"], floor)),
                    textcoords="offset points",
                    xytext=(3, -7),
                    fontsize=5,
                    color=colour,
                )
        ax.scatter(
            t,
            e,
            marker=marker,
            s=22,
            facecolors="none" if marker not in "xP" else colour,
            edgecolors=colour,
            linewidths=0.9,
            label=label,
        )
    front = sweep["front"]
    if front:
        ft = [points[i]["seconds"] for i in front]
        fe = [max(points[i]["relmse"], floor) for i in front]
        ax.step(
            ft, fe, where="post", color="#ff9f1c", linewidth=1.6, alpha=0.8, label="Pareto front", zorder=0
        )
    ax.axhline(
        sweep["budget"],
        color="#2a9d8f",
        linestyle="--",
        linewidth=1.0,
        label=f"budget relMSE {sweep['budget']:.3g}",
    )
    if sweep.get("noise_floor_relmse", 0) > 0:
        ax.axhline(
            sweep["noise_floor_relmse"],
            color="grey",
            linestyle=":",
            linewidth=0.9,
            label="noise of converged ref.",
        )
    cross = sweep.get("crossover") or {}
    if cross.get("error") is not None:
        # only a crossing of the speed curves is a crossover (the index's rule, issue 12 item 5)
        crossing = cross.get("kind") in ("speed", "always")
        ax.axhline(
            cross["error"],
            color="#e76f51",
            linestyle="-.",
            linewidth=0.9,
            label=f"crossover {cross['error']:.3g}"
            if crossing
            else f"no crossover ({cross.get('kind')}): level {cross['error']:.3g}",
        )
    if sweep.get("pick") is not None:
        p = points[sweep["pick"]]
        ax.scatter(
            [p["seconds"]],
            [max(p["relmse"], floor)],
            s=160,
            facecolors="none",
            edgecolors="#2a9d8f",
            linewidths=1.8,
            label=f"pick: {p['label']}",
        )
    ax.set_xscale("log")
    ax.set_yscale("log")
    raster = ((sweep.get("engines") or {}).get("raster") or {}).get("name")
    engine = {"gl": "OpenGL", "numpy": "NumPy"}.get(str(raster), "NumPy")
    ax.set_xlabel(f"cost per frame [s] (raster on {engine}, static lights amortised; Mitsuba warm frames)")
    ax.set_ylabel("relMSE vs converged GI reference")
    ax.grid(True, which="major", linewidth=0.3, alpha=0.6)
    ax.legend(loc="best", ncol=2, frameon=False)
    ax.set_title(title)
    return figure


@_in_rc
def heatmap_figure(maps: list[tuple[str, np.ndarray, str]], title: str):
    """Error maps side by side, each with its own colour bar.

    maps: (title, (H, W) float map, scale) with scale "log" (positive error, log colours),
    "unit" (0..1, e.g. FLIP) or "linear".
    """
    from matplotlib.colors import LogNorm, Normalize

    count = len(maps)
    figure = _new_figure(3.1 * count, 2.9)
    axes = np.atleast_1d(figure.subplots(1, count))
    for ax, (name, data, scale) in zip(axes, maps, strict=True):
        data = np.asarray(data, dtype=np.float64)
        if scale == "log":
            positive = data[data > 0]
            high = float(positive.max()) if positive.size else 1.0
            low = max(float(np.percentile(positive, 1)) if positive.size else high * 1e-4, high * 1e-5)
            norm: Normalize = LogNorm(vmin=low, vmax=max(high, low * 10))
            shown = np.maximum(data, low)
            cmap = "inferno"
        elif scale == "unit":
            norm, shown, cmap = Normalize(0.0, 1.0), data, "magma"
        else:
            norm, shown, cmap = (
                Normalize(float(data.min()), float(max(data.max(), data.min() + 1e-12))),
                data,
                "viridis",
            )
        image = ax.imshow(shown, cmap=cmap, norm=norm, interpolation="nearest")
        figure.colorbar(image, ax=ax, shrink=0.85)
        ax.set_title(name)
        ax.set_xticks([])
        ax.set_yticks([])
    figure.suptitle(title)
    return figure


@_in_rc
def step_maps_figure(steps: list[tuple[str, np.ndarray]], title: str):
    """Signed per-step error maps (luminance of e_k), one diverging colour scale shared by all.

    steps: (label, (H, W, 3) signed e_k). The scale is symmetric at the 99.5th percentile of |e|.
    """
    from matplotlib.colors import Normalize

    weights = np.asarray(REC709_LUMINANCE)
    lum = [np.asarray(e, dtype=np.float64) @ weights for _, e in steps]
    stacked = np.abs(np.concatenate([m.ravel() for m in lum])) if lum else np.zeros(1)
    limit = float(np.percentile(stacked, 99.5)) if stacked.size else 1.0
    limit = limit if limit > 0 else max(float(stacked.max()), 1e-6)
    count = len(steps)
    figure = _new_figure(2.4 * count + 0.8, 2.8)
    axes = np.atleast_1d(figure.subplots(1, count))
    norm = Normalize(-limit, limit)
    image = None
    for ax, (name, _), data in zip(axes, steps, lum, strict=True):
        image = ax.imshow(data, cmap="RdBu_r", norm=norm, interpolation="nearest")
        ax.set_title(_wrap(name), fontsize=7.5)
        ax.set_xticks([])
        ax.set_yticks([])
    if image is not None:
        figure.colorbar(image, ax=list(axes), shrink=0.85, label="luminance of e_k (red: too bright)")
    figure.suptitle(title)
    return figure


@_in_rc
def series_chart(
    x, series: dict, *, xlabel: str, ylabel: str, title: str, logx: bool = False, logy: bool = False
):
    """Line chart of several series over the same x (artefact measures and stability sweeps).

    Non-positive values are left out of a log axis (matplotlib would drop them silently).
    """
    figure = _new_figure(5.2, 3.2)
    ax = figure.subplots()
    x = np.asarray(x, dtype=np.float64)
    markers = "osd^vP*x"
    for i, (label, y) in enumerate(series.items()):
        y = np.asarray(y, dtype=np.float64)
        keep = np.isfinite(y) & ((y > 0) if logy else True) & ((x > 0) if logx else True)
        ax.plot(
            x[keep], y[keep], marker=markers[i % len(markers)], markersize=3.5, linewidth=1.0, label=label
        )
    if logx:
        ax.set_xscale("log")
    if logy:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, linewidth=0.3, alpha=0.6)
    ax.legend(frameon=False)
    return figure


@_in_rc
def stability_chart(sweep):
    """One stability sweep (:class:`comparison.stability.StabilitySweep`), drawn by its ``plot``."""
    figure = _new_figure(6.0, 3.8)
    sweep.plot(figure.subplots())
    return figure


@_in_rc
def noise_chart(ladder, trust=None):
    """Reference noise of one case: the noise ladder (a StabilitySweep) and, when given, the trust
    ladder (:class:`comparison.stability.Trust`) beside it."""
    figure = _new_figure(10.0 if trust is not None else 6.0, 3.8)
    axes = np.atleast_1d(figure.subplots(1, 2 if trust is not None else 1))
    ladder.plot(axes[0])
    if trust is not None:
        trust.plot(axes[1])
    return figure


def _wrap(text: str, width: int = 26) -> str:
    words, lines, line = text.split(), [], ""
    for word in words:
        if line and len(line) + 1 + len(word) > width:
            lines.append(line)
            line = word
        else:
            line = f"{line} {word}".strip()
    lines.append(line)
    return "\n".join(lines)


def finite(value) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)
