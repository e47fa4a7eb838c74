"""How to read the gap's cause shares (issue 12, items 3 and 6): why a share can be negative or
above 100 %, an order-independent view (each cause alone), and which shares are Monte Carlo noise.

The chain's share c_k = mean(w e_k e) is the Shapley value of the game v(S) = mean(w (sum_{j in S}
e_j)^2) over the chain's *own* differences e_k (the cross terms mean(w e_j e_k) split evenly), so
it is order-independent *given* the e_k. The e_k themselves are not: each is measured with the
causes before it in the chain removed, and a Shapley average over chain orders would need an image
for every subset of causes (the empirical BRDF with shadows and GI, say), which neither renderer
makes. The page therefore shows each cause alone as well: its stand-alone relMSE(I_(k+1), I_k) =
mean(w e_k^2), as a share of their sum (always in [0, 100 %]).
"""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from typing import Any

from .markup import fmt, html_table, pct

__all__ = ["NOISE_FACTOR", "alone_shares", "cause_notes", "is_noise", "share_cell"]

#: A cause whose stand-alone relMSE is at most this multiple of its expected Monte Carlo part is
#: indistinguishable from the references' noise: its share is shown as "noise".
NOISE_FACTOR = 2.0

JsonMap = Mapping[str, Any]


def alone_shares(standalone: Sequence[float]) -> list[float | None]:
    """Each cause alone: stand-alone relMSE over their sum (None for all when the sum is 0)."""
    total = float(sum(max(0.0, s) for s in standalone))
    if not total > 0:
        return [None for _ in standalone]
    return [max(0.0, s) / total for s in standalone]


def is_noise(step: JsonMap) -> bool:
    """The cause's stand-alone difference is within :data:`NOISE_FACTOR` of its expected noise."""
    noise = step.get("noise_relmse") or 0.0
    return noise > 0 and (step.get("standalone_relmse") or 0.0) <= NOISE_FACTOR * noise


def share_cell(step: JsonMap) -> str:
    """The fraction column of a cause: the percentage, or "noise (x %)" where it is noise."""
    if is_noise(step):
        return (
            f'<span class="noise" title="below the references\' noise">noise ({pct(step["fraction"])})</span>'
        )
    return pct(step.get("fraction"))


def cause_notes(gap: JsonMap) -> str:
    """The explanation under the cause table, and the each-cause-alone table."""
    steps = gap.get("steps", [])
    parts = []
    outside = [s for s in steps if s.get("fraction") is not None and not 0.0 <= s["fraction"] <= 1.0]
    if outside:
        names = ", ".join(f"{html.escape(s['label'])} {pct(s['fraction'])}" for s in outside)
        parts.append(
            f'<p class="note caveat"><b>Shares outside 0&ndash;100 %</b> ({names}): c_k = mean(w e_k e) '
            "is the part of the total error along e_k. A cause whose difference points against the total "
            "error (it cancels part of another cause's error, e.g. shadows darkening what missing "
            "indirect light already left too dark) gets a negative share, and the others then add up to "
            "more than 100 %. The split also depends on the order of the chain, since each cause is "
            "measured with the causes before it removed; the table below does not.</p>"
        )
    noise = [s for s in steps if is_noise(s)]
    if noise:
        parts.append(
            '<p class="note caveat"><b>Noise, not causes:</b> '
            + ", ".join(html.escape(s["label"]) for s in noise)
            + f": stand-alone relMSE within {NOISE_FACTOR:g}&times; of "
            "the references' expected Monte Carlo part; these shares are not resolved at this "
            "sample count.</p>"
        )
    alone = alone_shares([s.get("standalone_relmse") or 0.0 for s in steps])
    rows = [
        [html.escape(s["label"]), fmt(s.get("standalone_relmse")), pct(a), "noise" if is_noise(s) else ""]
        for s, a in zip(steps, alone, strict=False)
    ]
    parts.append(
        '<h3>Each cause alone (order-independent)</h3><p class="note">Stand-alone relMSE '
        "mean(w e_k&sup2;) of each step, and its share of their sum (in 0&ndash;100 %, no cross "
        "terms). The chain's c_k is the Shapley value of its own differences e_k; a Shapley "
        "average over chain orders would need images of every subset of causes, which are not "
        "rendered.</p>" + html_table(["cause", "stand-alone relMSE", "share alone", ""], rows)
    )
    return "".join(parts)
