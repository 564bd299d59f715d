"""Small inline SVG plots for the report (no plotting library, no network)."""

from __future__ import annotations

from html import escape

import numpy as np
import numpy.typing as npt

NS = 1_000_000_000
DAY_NS = 86_400 * NS
BINS = 24


def profile_bins(start_ns: int, end_ns: int) -> tuple[npt.NDArray[np.float64], list[str], str]:
    """Bin edges, bin labels and what they are for a presence profile: hours of the day (UTC)
    for a recording of most of a day or more, else 24 slices of the recording's own span
    (labelled in time from its start)."""
    span = max(end_ns - start_ns, 1)
    if span >= 20 * 3600 * NS:
        return (
            np.arange(25, dtype=np.float64),
            [f"{h:02d}" for h in range(24)],
            ("by hour of day (UTC), all days together"),
        )
    edges = np.linspace(start_ns, end_ns + 1, BINS + 1)
    labels = [_elapsed(int(e - start_ns)) for e in edges[:-1]]
    return edges, labels, f"over the recording, in {BINS} slices of {_elapsed(span // BINS)}"


def _elapsed(ns: int) -> str:
    s = ns // NS
    if s >= 3600:
        return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"
    return f"{s // 60}:{s % 60:02d}"


def bar_chart(
    counts: npt.NDArray[np.int64], labels: list[str], width: int = 560, height: int = 110
) -> str:
    """Bars of ``counts`` with every few labels under them and the top value at the left."""
    n = len(counts)
    top = max(int(np.max(counts)) if n else 0, 1)
    left, bottom, plot_h = 40, 20, height - 30
    bw = (width - left - 5) / max(n, 1)
    out = [
        f"<svg width='{width}' height='{height}' "
        f"role='img'><rect width='{width}' height='{height}' fill='white'/>",
        f"<text x='2' y='14' font-size='11'>{top:,}</text>",
        f"<text x='2' y='{height - bottom}' font-size='11'>0</text>",
        f"<line x1='{left}' y1='{height - bottom}' x2='{width - 5}' y2='{height - bottom}' "
        "stroke='#444'/>",
    ]
    every = max(1, n // 8)
    for i, c in enumerate(np.asarray(counts).tolist()):
        h = plot_h * c / top
        x = left + i * bw
        out.append(
            f"<rect x='{x + 1:.1f}' y='{height - bottom - h:.1f}' width='{max(bw - 2, 1):.1f}' "
            f"height='{h:.1f}' fill='#3a8'><title>{escape(labels[i])}: {c:,}</title></rect>"
        )
        if i % every == 0:
            out.append(
                f"<text x='{x:.1f}' y='{height - 5}' font-size='10'>{escape(labels[i])}</text>"
            )
    return "".join(out) + "</svg>"
