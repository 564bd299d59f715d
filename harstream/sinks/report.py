"""A review report of a run as one self-contained HTML file (pictures as data URIs, no network).

It reads the run's outputs beside its ``.rrd`` (``<stem>.summary.json``, ``<stem>.hars.geojson``
and the positions table) and the ``.rrd`` itself (the map and the last heatmap, for the plan),
and, where a viewer can start, adds the viewer's pictures at the end and at the moment each HAR
appeared. Sections: what was read, the method and its parameters, the HARs, the plan, the
snapshots, each HAR's presence over time, the counts, the events and the warnings.
"""

from __future__ import annotations

import base64
import json
import math
import tempfile
from dataclasses import dataclass, field
from html import escape
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from harstream.errors import SinkError
from harstream.sinks.files import write_atomic
from harstream.sinks.plan import draw_plan, read_layers
from harstream.sinks.rerun_draw import label_text
from harstream.sinks.svg import bar_chart, profile_bins
from harstream.sinks.week import week_section
from harstream.temporal.clock import Clock

NS = 1_000_000_000
MAX_SNAPSHOTS = 6  # the end and up to five moments when HARs appeared
SNAPSHOT_SIZE = (1280, 720)


@dataclass
class Run:
    """What a report is made of: the summary, HAR outlines by id and the positions table."""

    rrd: Path
    summary: dict[str, Any]
    outlines: dict[int, npt.NDArray[np.float64]]
    t_ns: npt.NDArray[np.int64]
    xy: npt.NDArray[np.float64]
    status: npt.NDArray[np.str_]
    cluster: npt.NDArray[np.int64]
    notes: list[str] = field(default_factory=list)
    clock: Clock | None = None  # local time of the week pictures (None: UTC, models infer)


def sibling(rrd: Path, suffix: str) -> Path:
    """``recordings/demo.rrd`` -> ``recordings/demo<suffix>``."""
    return rrd.with_name(rrd.stem + suffix)


def load_run(rrd: Path, summary_path: Path | None = None) -> Run:
    """The run's outputs (the summary beside the ``.rrd`` unless given; the HARs and positions
    beside it, else where the summary says they were written)."""
    if not rrd.is_file():
        raise SinkError(f"{rrd}: no such recording")
    path = summary_path or sibling(rrd, ".summary.json")
    try:
        summary = json.loads(path.read_text())
    except FileNotFoundError as err:
        raise SinkError(
            f"{path}: no run summary beside the recording (harstream run writes one; "
            "name it with --summary)"
        ) from err
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise SinkError(f"{path}: not a harstream run summary ({err})") from err
    if not isinstance(summary, dict) or "hars" not in summary or "start_ns" not in summary:
        raise SinkError(f"{path}: not a harstream run summary (no HARs or start time)")
    written = summary.get("outputs", {})
    hars_path = _first_existing(sibling(rrd, ".hars.geojson"), written.get("hars"))
    table = _first_existing(
        sibling(rrd, ".positions.csv"), sibling(rrd, ".positions.parquet"), written.get("positions")
    )
    run = Run(rrd, summary, {}, *_no_positions())
    if hars_path is None:
        run.notes.append("no HAR outlines file found: the plan shows positions only")
    else:
        run.outlines = _outlines(hars_path)
    if table is None:
        run.notes.append("no positions table found: no positions or time profiles")
    else:
        run.t_ns, run.xy, run.status, run.cluster = _positions(table)
    return run


def _first_existing(*paths: Path | str | None) -> Path | None:
    for p in paths:
        if p and Path(p).is_file():
            return Path(p)
    return None


def _no_positions() -> tuple[Any, Any, Any, Any]:
    return np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros(0, "<U1"), np.zeros(0, np.int64)


def _outlines(path: Path) -> dict[int, npt.NDArray[np.float64]]:
    try:
        doc = json.loads(path.read_text())
        return {
            int(f["id"]): np.asarray(f["geometry"]["coordinates"][0], np.float64)
            for f in doc["features"]
        }
    except (OSError, ValueError, KeyError, TypeError, IndexError) as err:
        raise SinkError(f"{path}: not a HAR GeoJSON file ({err})") from err


def _positions(path: Path) -> tuple[Any, Any, Any, Any]:
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    try:
        if path.suffix.lower() == ".parquet":
            table = pq.read_table(path, columns=["t_ns", "x", "y", "status", "cluster"])
            t = table.column("t_ns").to_numpy().astype(np.int64)
        else:
            opts = pcsv.ConvertOptions(
                include_columns=["t", "x", "y", "status", "cluster"],
                column_types={"t": "float64", "x": "float64", "y": "float64"},
            )
            table = pcsv.read_csv(path, convert_options=opts)
            t = (table.column("t").to_numpy() * NS).round().astype(np.int64)
        xy = np.column_stack(
            [table.column(k).to_numpy(zero_copy_only=False) for k in ("x", "y")]
        ).astype(np.float64)
        status = np.asarray(table.column("status").to_pylist(), dtype=str)
        cluster = table.column("cluster").to_numpy(zero_copy_only=False).astype(np.int64)
    except (OSError, ValueError, KeyError) as err:
        raise SinkError(f"{path}: not a harstream positions table ({err})") from err
    return t, xy, status, cluster


def snapshots(run: Run, viewer: bool = True) -> list[tuple[str, bytes]]:
    """The viewer's pictures (caption, JPEG) at the end and when each HAR appeared; none,
    with a note, where no viewer starts."""
    if not viewer:
        return []
    from harstream.sinks.snapshot import snapshot

    start = int(run.summary["start_ns"])
    appeared: dict[int, list[str]] = {}  # bag time -> the HARs that appeared then
    for ev in run.summary.get("events", []):
        if ev.get("kind") == "appeared":
            appeared.setdefault(int(ev["t_ns"]), []).append(str(ev["har"]))
    moments: list[tuple[str, str]] = [("end", "the end of the run")]
    for t_ns, ids in sorted(appeared.items())[: MAX_SNAPSHOTS - 1]:
        s = max(t_ns - start, 0) / NS
        what = f"HAR {ids[0]} appeared" if len(ids) == 1 else f"HARs {', '.join(ids)} appeared"
        moments.append((f"{s:.1f}", f"{what} ({_clock(s)})"))
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        try:
            pngs = snapshot(run.rrd, [m for m, _ in moments], Path(tmp), SNAPSHOT_SIZE)
        except SinkError as err:
            run.notes.append(f"no viewer snapshots: {err}")
            return []
        for png, (_, caption) in zip(pngs, moments, strict=True):
            img = cv2.imread(str(png))
            if img is not None:
                out.append((caption, _jpeg(np.asarray(img, np.uint8))))
    return out


def _jpeg(img: npt.NDArray[np.uint8]) -> bytes:
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, 85])
    if not ok:
        raise SinkError("could not encode a picture")
    return bytes(buf)


def plan_picture(run: Run) -> bytes:
    """The plan (map, last heatmap, positions, HAR outlines) as JPEG."""
    hars = [
        (int(h["id"]), run.outlines[int(h["id"])], _label(h))
        for h in run.summary["hars"]
        if int(h["id"]) in run.outlines
    ]
    return _jpeg(draw_plan(read_layers(run.rrd), run.xy, run.status, hars))


def _label(h: dict[str, Any]) -> str:
    dwell = h.get("dwell_s")
    return label_text(h["id"], h["area_m2"], math.nan if dwell is None else dwell, h["n_positions"])


def render(run: Run, shots: list[tuple[str, bytes]]) -> str:
    """The whole HTML document."""
    s = run.summary
    parts = [
        f"<h1>harstream review: {escape(run.rrd.stem)}</h1>",
        _read_section(s, run.rrd),
        _method_section(s),
        _har_section(s),
        "<h2>Plan at the end</h2>",
        "<p>Occupancy map (grey unknown, white free, dark occupied), the last heatmap "
        "(viridis), every position by status, the HAR outlines in red.</p>",
        _img(plan_picture(run), "plan of the HARs over the map and heatmap"),
    ]
    if shots:
        parts.append("<h2>Viewer snapshots</h2>")
        for caption, jpeg in shots:
            parts.append(f"<figure>{_img(jpeg, caption)}<figcaption>{escape(caption)}</figcaption>")
            parts.append("</figure>")
    parts += [
        _profile_section(run),
        week_section(s, run.clock),
        _counts_section(s),
        _events_section(s),
        _warnings_section(s, run.notes),
    ]
    return (
        "<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
        f"<title>harstream review: {escape(run.rrd.stem)}</title><style>{_CSS}</style>"
        "</head><body>\n" + "\n".join(parts) + "\n</body></html>\n"
    )


_CSS = (
    "body{font-family:sans-serif;max-width:1200px;margin:1em auto;color:#222}"
    "table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:2px 8px}"
    "td.n{text-align:right}img{max-width:100%;border:1px solid #ccc}"
    "figure{margin:1em 0}.warn{color:#a40}"
)


def _img(jpeg: bytes, alt: str) -> str:
    data = base64.b64encode(jpeg).decode("ascii")
    return f"<img alt='{escape(alt)}' src='data:image/jpeg;base64,{data}'>"


def _table(head: list[str], rows: list[list[Any]]) -> str:
    def cell(v: Any) -> str:
        if isinstance(v, int | float) and not isinstance(v, bool):
            return f"<td class='n'>{escape(f'{v:,}' if isinstance(v, int) else f'{v:.3g}')}</td>"
        return f"<td>{escape(str(v))}</td>"

    out = ["<table><tr>" + "".join(f"<th>{escape(h)}</th>" for h in head) + "</tr>"]
    out += ["<tr>" + "".join(cell(v) for v in row) + "</tr>" for row in rows]
    return "\n".join(out) + "</table>"


def _utc(t_ns: int) -> str:
    return str(np.datetime64(int(t_ns), "ns").astype("datetime64[s]")).replace("T", " ") + " UTC"


def _clock(s: float) -> str:
    s = int(s)
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


def _read_section(s: dict[str, Any], rrd: Path) -> str:
    inputs = s.get("inputs") or []
    rows = [[i["path"], f"{i['bytes'] / 1e6:,.1f} MB"] for i in inputs]
    topics = [[role, ", ".join(t)] for role, t in sorted(s.get("topics", {}).items())]
    msgs = [[k, v] for k, v in sorted(s.get("messages", {}).items())]
    return "\n".join(
        [
            "<h2>What was read</h2>",
            _table(["recording", "size"], rows) if rows else "<p>(inputs not recorded)</p>",
            f"<p>Bag time {escape(_utc(s['start_ns']))} to {escape(_utc(s['end_ns']))} "
            f"({_clock(s.get('duration_s', 0))}); world frame "
            f"{escape(str(s.get('world_frame')))}; {s.get('frames', 0):,} camera frames and "
            f"{s.get('scans', 0):,} scans perceived; read in {s.get('wall_s', 0):.1f} s"
            f"{'; interrupted' if s.get('interrupted') else ''}. Recording: "
            f"{escape(str(rrd))}.</p>",
            _table(["role", "topics"], topics) if topics else "",
            _table(["role", "messages"], msgs) if msgs else "",
        ]
    )


def _method_section(s: dict[str, Any]) -> str:
    params = [[k, v if isinstance(v, int | float) else str(v)] for k, v in s["params"].items()]
    extra = f"; leg model {escape(str(s['leg_model']))}" if s.get("leg_model") else ""
    return (
        f"<h2>Method</h2><p>{escape(str(s.get('method')))}{extra}; "
        f"{s.get('reclusterings', 0)} re-clusterings.</p>" + _table(["parameter", "value"], params)
        if "params" in s
        else ""
    )


def _har_section(s: dict[str, Any]) -> str:
    credible = s.get("params", {}).get("credible", 0.95)
    head = ["HAR", "x (m)", "y (m)", "area (m²)", "dwell (min)", "observed (min)", "rate"]
    head += [f"rate ≥ ({credible:.0%})", "first seen", "last seen", "positions"]
    rows = [
        [
            f"HAR {h['id']}",
            h["centroid"][0],
            h["centroid"][1],
            h["area_m2"],
            h["dwell_s"] / 60 if "dwell_s" in h else "",
            h["observed_s"] / 60 if "observed_s" in h else "",
            h.get("rate", ""),
            h.get("rate_low", ""),
            _utc(h["first_seen_ns"]),
            _utc(h["last_seen_ns"]),
            h["n_positions"],
        ]
        for h in s["hars"]
    ]
    units = s.get("params", {}).get("rate_units")
    note = f"<p>Rate: {escape(units)}.</p>" if units else ""
    if not rows:
        return "<h2>HARs</h2><p>No HAR was found.</p>"
    return f"<h2>HARs ({len(rows)})</h2>" + _table(head, rows) + note


def _profile_section(run: Run) -> str:
    s = run.summary
    used = np.isin(run.status, ["dwell", "kept"])
    edges, labels, what = profile_bins(int(s["start_ns"]), int(s["end_ns"]))
    parts = [f"<h2>Presence over time</h2><p>Positions of someone staying in each HAR {what}.</p>"]
    for h in s["hars"]:
        t = run.t_ns[used & (run.cluster == int(h["id"]))]
        counts = np.histogram(_profile_key(t, what), bins=edges)[0]
        parts.append(
            f"<figure><figcaption>HAR {h['id']}: {int(counts.sum()):,} positions</figcaption>"
            f"{bar_chart(counts, labels)}</figure>"
        )
    return "\n".join(parts)


def _profile_key(t_ns: npt.NDArray[np.int64], what: str) -> npt.NDArray[np.float64]:
    if what.startswith("by hour of day"):
        return (t_ns % (86400 * NS)) / (3600 * NS)
    return t_ns.astype(np.float64)


def _counts_section(s: dict[str, Any]) -> str:
    st = sorted(s.get("by_status", {}).items(), key=lambda kv: -kv[1])
    src = sorted(s.get("by_source", {}).items(), key=lambda kv: -kv[1])
    return (
        f"<h2>Positions ({s.get('positions', 0):,})</h2>"
        + _table(["status", "positions"], [[k, v] for k, v in st])
        + _table(["source", "positions"], [[k, v] for k, v in src])
    )


def _events_section(s: dict[str, Any]) -> str:
    rows = [
        [_clock((e["t_ns"] - s["start_ns"]) / NS), e["kind"], e["har"], e.get("other") or ""]
        for e in s.get("events", [])
    ]
    body = _table(["bag time", "event", "HAR", "other"], rows) if rows else "<p>None.</p>"
    return "<h2>HAR events</h2>" + body


def _warnings_section(s: dict[str, Any], notes: list[str]) -> str:
    said = [*s.get("warnings", []), *notes]
    if not said:
        return "<h2>Warnings</h2><p>None.</p>"
    items = "".join(f"<li class='warn'>{escape(w)}</li>" for w in said)
    return f"<h2>Warnings</h2><ul>{items}</ul>"


def write_report(
    rrd: Path,
    out: Path | None = None,
    summary: Path | None = None,
    viewer: bool = True,
    clock: Clock | None = None,
) -> tuple[Path, Run]:
    """Write the report (default ``<stem>.report.html`` beside the ``.rrd``; the week pictures'
    hours by ``clock``)."""
    run = load_run(rrd, summary)
    run.clock = clock
    target = out or sibling(rrd, ".report.html")
    write_atomic(target, render(run, snapshots(run, viewer)))
    return target, run
