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


WEEKDAYS = ("Mon", "Tue", "Wed", "Thu", "Fri", "Sat", "Sun")


def week_heatmap(values: npt.NDArray[np.float64], title: str, cell: int = 14) -> str:
    """A weekday × hour grid (7, 24) of values in 0..1, darker for more; NaN grey (nobody
    watched). Each cell's value is its tooltip."""
    left, top = 34, 18
    width, height = left + 24 * cell + 4, top + 7 * cell + 16
    out = [
        f"<svg width='{width}' height='{height}' role='img'>"
        f"<rect width='{width}' height='{height}' fill='white'/>"
        f"<text x='{left}' y='12' font-size='11'>{escape(title)}</text>"
    ]
    for d in range(7):
        y = top + d * cell
        out.append(f"<text x='2' y='{y + cell - 3}' font-size='10'>{WEEKDAYS[d]}</text>")
        for h in range(24):
            v = float(values[d, h])
            fill = "#bbb" if not np.isfinite(v) else _green(v)
            tip = "not watched" if not np.isfinite(v) else f"{v:.2f}"
            out.append(
                f"<rect x='{left + h * cell}' y='{y}' width='{cell - 1}' height='{cell - 1}' "
                f"fill='{fill}'><title>{WEEKDAYS[d]} {h:02d}:00: {tip}</title></rect>"
            )
    out += [
        f"<text x='{left + h * cell}' y='{height - 3}' font-size='10'>{h:02d}</text>"
        for h in range(0, 24, 3)
    ]
    return "".join(out) + "</svg>"


def _green(v: float) -> str:
    """White (0) to dark green (1)."""
    v = min(max(v, 0.0), 1.0)
    r, g, b = (round(255 + (c - 255) * v) for c in (0, 100, 40))
    return f"#{r:02x}{g:02x}{b:02x}"
