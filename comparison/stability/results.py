"""Result types of the stability sweeps: :class:`Check`, :class:`StabilitySweep`, and the
reference noise study's :class:`NoiseRung` and :class:`Trust`.

Each has ``to_dict()`` (strict-JSON-ready) and, for the sweeps and the trust ladder, ``plot(ax)``
(matplotlib; the Axes is passed in, so this module does not import matplotlib).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from comparison.results.files import to_jsonable


@dataclass(frozen=True)
class Check:
    """One assertion of a sweep: ``passed`` when ``measured`` satisfies ``bound`` as ``rule`` says.

    name: short label ("finite", "peak <= bound", ...). measured: the worst value found (e.g. the
    largest ratio of a step to its bound). bound: the number it was compared with. rule: how the
    bound is derived, in words.
    """

    name: str
    passed: bool
    measured: float
    bound: float
    rule: str

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "passed": bool(self.passed),
            "measured": float(self.measured),
            "bound": float(self.bound),
            "rule": self.rule,
        }


@dataclass(frozen=True)
class StabilitySweep:
    """Result of one sweep (treat the dicts as read-only).

    name, title: identifier and chart title. parameter: axis label with unit. values: (K,) the
    parameter values (or 0..K-1 with ``labels`` for a table of cases). series: name -> (K,) measured
    floats (may hold inf/NaN when a finiteness check fails). bounds: name -> (K,) bound curves,
    drawn dashed. checks: the assertions. headline: the numbers a report quotes. method: how the
    sweep is measured and how each bound is derived. log_x, log_y: axis scales of :meth:`plot`.
    labels: case names of a categorical sweep (values are then 0..K-1 or the raw parameter, drawn
    as categories). extra: other JSON-ready data (timings, fits). hidden: series kept in the data
    but not drawn by :meth:`plot` (other units or scales).
    """

    name: str
    title: str
    parameter: str
    values: tuple[float, ...]
    series: dict
    bounds: dict
    checks: tuple[Check, ...]
    headline: dict
    method: str
    log_x: bool = True
    log_y: bool = True
    labels: tuple[str, ...] = ()
    extra: dict = field(default_factory=dict)
    hidden: tuple[str, ...] = ()

    @property
    def passed(self) -> bool:
        """True when every check passed."""
        return all(check.passed for check in self.checks)

    def failures(self) -> list[Check]:
        return [check for check in self.checks if not check.passed]

    def check(self, name: str) -> Check:
        """The check called ``name`` (KeyError when there is none)."""
        for item in self.checks:
            if item.name == name:
                return item
        raise KeyError(f"{self.name}: no check {name!r}; have {[c.name for c in self.checks]}")

    def to_dict(self) -> dict:
        """Plain JSON types; non-finite floats as ``"inf"``/``"-inf"``/None (``comparison.results.files``)."""
        return to_jsonable(
            {
                "name": self.name,
                "title": self.title,
                "parameter": self.parameter,
                "values": list(self.values),
                "labels": list(self.labels),
                "series": {k: list(v) for k, v in self.series.items()},
                "bounds": {k: list(v) for k, v in self.bounds.items()},
                "checks": [c.to_dict() for c in self.checks],
                "passed": self.passed,
                "headline": self.headline,
                "method": self.method,
                "extra": self.extra,
            }
        )

    def summary(self) -> str:
        """Several text lines: title, headline numbers, each check."""
        lines = [f"{self.title}: {'PASS' if self.passed else 'FAIL'}"]
        lines += [f"  {k} = {_fmt(v)}" for k, v in self.headline.items()]
        for c in self.checks:
            lines.append(
                f"  [{'ok' if c.passed else 'FAIL'}] {c.name}: {_fmt(c.measured)} vs {_fmt(c.bound)}"
            )
        return "\n".join(lines)

    def plot(self, ax):
        """Draw the sweep on a matplotlib Axes: series solid, bounds dashed, failing checks noted.

        A categorical sweep (``labels``) is drawn as grouped bars. Returns ``ax``.
        """
        x = np.asarray(self.values, dtype=np.float64)
        colours = ["#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b2", "#937860", "#da8bc3", "#8c8c8c"]
        shown = {k: v for k, v in self.series.items() if k not in self.hidden}
        if self.labels:
            x = np.arange(len(self.labels), dtype=np.float64)
            names = list(shown)
            width = 0.8 / max(1, len(names))
            for k, name in enumerate(names):
                y = np.asarray(shown[name], dtype=np.float64)
                y = np.where(np.isfinite(y), y, np.nan)
                ax.bar(
                    x + (k - (len(names) - 1) / 2) * width,
                    y,
                    width,
                    label=name,
                    color=colours[k % len(colours)],
                )
            ax.set_xticks(x)
            ax.set_xticklabels(self.labels, rotation=30, ha="right", fontsize=6)
        else:
            for k, (name, values) in enumerate(shown.items()):
                y = np.asarray(values, dtype=np.float64)
                ax.plot(
                    x,
                    np.where(np.isfinite(y), y, np.nan),
                    marker=".",
                    markersize=3,
                    linewidth=1.0,
                    label=name,
                    color=colours[k % len(colours)],
                )
            for k, (name, values) in enumerate(self.bounds.items()):
                y = np.asarray(values, dtype=np.float64)
                ax.plot(
                    x,
                    np.where(np.isfinite(y), y, np.nan),
                    linestyle="--",
                    linewidth=0.8,
                    label=name,
                    color=colours[(k + len(shown)) % len(colours)],
                )
            if self.log_x:
                ax.set_xscale("log")
        if self.log_y:
            ax.set_yscale("log", nonpositive="mask")
        ax.set_xlabel(self.parameter)
        failed = self.failures()
        status = "all checks pass" if not failed else "FAILED: " + ", ".join(c.name for c in failed)
        ax.set_title(f"{self.title}\n{status}", fontsize=8)
        ax.legend(fontsize=6, loc="best")
        ax.grid(True, which="both", linewidth=0.3, alpha=0.5)
        return ax


def _fmt(value) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


@dataclass(frozen=True)
class NoiseRung:
    """Noise of one reference (``spp`` samples) measured against a better-converged one.

    Over the lit pixel-channels (see :func:`_lit_mask`): mean_variance, median_variance = mean and
    median of the reference's ``variance_of_mean``; mean_rse, quantile_rse = mean and
    ``config.quantile`` quantile of the relative standard error sqrt(variance_of_mean) / L_conv;
    firefly_fraction = share of
    pixel-channels with z = (L - L_conv) / sqrt(s2_conv / spp + var_conv) > k (a value more than k
    predicted standard deviations above the converged mean; s2_conv is the converged render's
    per-sample variance (:func:`_per_sample_variance`), so a firefly cannot hide in its own
    variance estimate); max_ratio = max of L / L_conv; effective_pixels = (sum v)^2 / sum v^2 of the
    variances (how many pixel-channels the mean variance really averages). trustworthy: the
    rung meets the target and the firefly limit.
    """

    spp: int
    seed: int
    seconds: float
    mean_variance: float
    median_variance: float
    mean_rse: float
    quantile_rse: float
    firefly_fraction: float
    max_ratio: float
    lit: int
    effective_pixels: float
    trustworthy: bool

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@dataclass(frozen=True)
class Trust:
    """Result of :func:`trustworthy_spp`.

    spp: the smallest rung found trustworthy (None when the ladder ended first). reached: spp is
    not None. rungs: every rung measured (each against the next, 4x larger one). criteria: the
    definition, in words.
    """

    name: str
    integrator: str
    spp: int | None
    target: float
    rungs: tuple[NoiseRung, ...]
    criteria: str

    @property
    def reached(self) -> bool:
        return self.spp is not None

    def to_dict(self) -> dict:
        return to_jsonable(
            {
                "name": self.name,
                "integrator": self.integrator,
                "spp": self.spp,
                "reached": self.reached,
                "target": self.target,
                "rungs": [r.to_dict() for r in self.rungs],
                "criteria": self.criteria,
            }
        )

    def plot(self, ax):
        """RSE quantile and firefly share against spp, the target dashed, the trusted spp marked."""
        spp = [r.spp for r in self.rungs]
        ax.plot(spp, [r.quantile_rse for r in self.rungs], marker="o", markersize=3, label="RSE quantile")
        ax.plot(spp, [r.mean_rse for r in self.rungs], marker=".", markersize=3, label="mean RSE")
        ax.plot(
            spp,
            [max(r.firefly_fraction, 1e-6) for r in self.rungs],
            marker="x",
            markersize=3,
            label="firefly share (floor 1e-6)",
        )
        ax.axhline(self.target, linestyle="--", linewidth=0.8, color="k", label=f"target {self.target:g}")
        if self.spp is not None:
            ax.axvline(self.spp, linestyle=":", color="#c44e52", label=f"trustworthy at {self.spp} spp")
        ax.set_xscale("log", base=2)
        ax.set_yscale("log", nonpositive="mask")
        ax.set_xlabel("samples per pixel")
        ax.set_title(
            f"{self.name} ({self.integrator}): "
            + (f"trustworthy at {self.spp} spp" if self.spp else "not trustworthy in the ladder"),
            fontsize=8,
        )
        ax.legend(fontsize=6)
        ax.grid(True, which="both", linewidth=0.3, alpha=0.5)
        return ax
