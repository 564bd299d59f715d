"""Regions and positions to a Rerun ``.rrd`` keyed by bag time (rerun-sdk 0.41).

One explicit RecordingStream, no wall-clock timeline and no start-time property, so the same
input gives the same file content. Positions go by ``send_columns`` in blocks of 1,000 rows.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr

from harstream.clustering.hars import Har
from harstream.engine.regions import FILTERED, RegionsResult
from harstream.errors import SinkError
from harstream.preprocess.reject import KEPT
from harstream.sinks import entities as E

BLOCK = 1000
COLORS = {
    E.POSITIONS_KEPT: (40, 170, 70),
    E.POSITIONS_FILTERED: (230, 150, 30),
    E.POSITIONS_REJECTED: (140, 140, 140),
}


def open_recording(path: str | Path, recording_id: str) -> rr.RecordingStream:
    """A RecordingStream saving to ``path``, with bag time as its only timeline."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream("harstream", recording_id=recording_id, send_properties=False)
    rec.set_log_time_enabled(False)
    rec.save(str(path))
    return rec


def log_positions(rec: rr.RecordingStream, result: RegionsResult) -> None:
    """Every position at its bag time, under kept / filtered / rejected."""
    groups = {
        E.POSITIONS_KEPT: result.status == KEPT,
        E.POSITIONS_FILTERED: result.status == FILTERED,
        E.POSITIONS_REJECTED: (result.status != KEPT) & (result.status != FILTERED),
    }
    for path, mask in groups.items():
        idx = np.flatnonzero(mask & np.isfinite(result.obs.xy).all(axis=1))
        rec.log(path, rr.Points3D.from_fields(colors=[COLORS[path]], radii=[0.05]), static=True)
        for s in range(0, len(idx), BLOCK):
            block = idx[s : s + BLOCK]
            xyz = np.column_stack([result.obs.xy[block], np.zeros(len(block))])
            rec.send_columns(
                path,
                indexes=[
                    rr.TimeColumn(
                        E.TIMELINE, timestamp=result.obs.t_ns[block].astype("datetime64[ns]")
                    )
                ],
                columns=rr.Points3D.columns(positions=xyz).partition(np.ones(len(block), int)),
            )


def log_hars(rec: rr.RecordingStream, hars: list[Har], t_ns: int) -> None:
    """HAR outlines (closed, at z = 0) with their ids as labels, at bag time ``t_ns``."""
    rec.set_time(E.TIMELINE, timestamp=np.datetime64(int(t_ns), "ns"))
    strips = [
        np.column_stack([np.vstack([h.polygon, h.polygon[:1]]), np.zeros(len(h.polygon) + 1)])
        for h in hars
    ]
    rec.log(
        E.HARS,
        rr.LineStrips3D(
            strips, labels=[f"HAR {h.id}" for h in hars], colors=[(220, 40, 40)], radii=[0.04]
        ),
    )
    rec.log(
        E.EVENTS,
        rr.TextLog(
            f"{len(hars)} HARs: "
            + ", ".join(f"{h.id} ({h.n_positions} positions, {h.area_m2:.1f} m2)" for h in hars)
        ),
    )


def write_regions_rrd(
    path: str | Path, result: RegionsResult, recording_id: str = "harstream"
) -> None:
    """The positions and final HARs of a regions run, as one ``.rrd`` file."""
    try:
        rec = open_recording(path, recording_id)
        log_positions(rec, result)
        if len(result.obs):
            log_hars(rec, result.hars, int(result.obs.t_ns.max()))
        rec.flush()
        rec.disconnect()
    except (OSError, RuntimeError, ValueError) as err:
        raise SinkError(f"cannot write {path}: {err}") from err
