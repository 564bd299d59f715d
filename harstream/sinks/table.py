"""Per-position tables as CSV: ``harstream regions --points-out``."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from harstream.errors import SinkError
from harstream.sinks.files import put_in_place, side_name, write_atomic

if TYPE_CHECKING:  # the results' modules pull in scipy: not for `harstream info`
    from harstream.engine.regions import RegionsResult
    from harstream.observation import IntArray
    from harstream.presence.result import PresenceResult

POINTS_COLUMNS = ("t", "x", "y", "density", "kept", "cluster")
PRESENCE_POINTS_COLUMNS = ("t", "x", "y", "track", "status", "rate", "cluster")


def ns_to_seconds_text(t_ns: IntArray) -> list[str]:
    """Exact decimal seconds (9 fractional digits) for int64 nanoseconds."""
    t = np.asarray(t_ns, dtype=np.int64)
    mag = np.abs(t)
    sec, frac = np.divmod(mag, 1_000_000_000)
    sign = np.where(t < 0, "-", "")
    return [
        f"{s}{a}.{b:09d}"
        for s, a, b in zip(sign.tolist(), sec.tolist(), frac.tolist(), strict=True)
    ]


def write_points(path: str | Path, result: RegionsResult | PresenceResult) -> None:
    """One row per input position, in input order.

    Thesis method: ``t,x,y,density,kept,cluster``: t in seconds, x/y in metres (map frame);
    density is NaN for rejected positions; kept is 0/1; cluster is -1 when not kept or noise.
    Presence method: ``t,x,y,track,status,rate,cluster``: track -1 for rejected positions,
    status dwell / transit / the rejection reason, rate at the position's cell (NaN where not
    observed), cluster the HAR whose cells hold it (-1: none).
    """
    from harstream.presence.result import PresenceResult  # scipy: not at import time

    t = ns_to_seconds_text(result.obs.t_ns)
    if isinstance(result, PresenceResult):
        rows = zip(
            t,
            result.obs.xy[:, 0].tolist(),
            result.obs.xy[:, 1].tolist(),
            result.track.tolist(),
            result.status.tolist(),
            result.rate.tolist(),
            result.cluster.tolist(),
            strict=True,
        )
        lines = [",".join(PRESENCE_POINTS_COLUMNS)]
        lines += [f"{a},{b!r},{c!r},{d},{e},{f:.6g},{g}" for a, b, c, d, e, f, g in rows]
        write_atomic(path, "\n".join(lines) + "\n")
        return
    x, y = result.obs.xy[:, 0].tolist(), result.obs.xy[:, 1].tolist()
    dens = result.density.tolist()
    kept = result.kept.astype(int).tolist()
    cl = result.cluster.tolist()
    lines = [",".join(POINTS_COLUMNS)]
    lines += [
        f"{a},{b!r},{c!r},{d:.12g},{e},{f}"
        for a, b, c, d, e, f in zip(t, x, y, dens, kept, cl, strict=True)
    ]
    write_atomic(path, "\n".join(lines) + "\n")


POSITIONS_COLUMNS = ("t", "x", "y", "source", "status", "density", "cluster", "score")
PRESENCE_COLUMNS = ("t", "x", "y", "source", "status", "track", "rate", "cluster", "score")


def write_positions(path: str | Path, result: RegionsResult | PresenceResult) -> None:
    """The positions table of a run: one row per position in the order they were seen.

    Thesis method: ``t,x,y,source,status,density,cluster,score``; presence method:
    ``t,x,y,source,status,track,rate,cluster,score``. t in seconds (bag time), x/y map-frame
    metres (empty when a detection could not be placed), status ``kept`` / ``filtered``
    (thesis), ``dwell`` / ``transit`` (presence) or the rejection reason, density or rate NaN
    where not computed, track -1 for rejected positions, cluster the HAR (-1: none).
    A ``.parquet`` path writes Parquet instead (pyarrow, which rerun-sdk brings), with ``t_ns``
    int64 nanoseconds in place of ``t`` and NaN x/y for unplaced detections.
    """
    from harstream.presence.result import PresenceResult  # scipy: not at import time

    if Path(path).suffix.lower() == ".parquet":
        _write_parquet(Path(path), result)
        return
    t = ns_to_seconds_text(result.obs.t_ns)
    xy = result.obs.xy
    x = ["" if not np.isfinite(v) else repr(v) for v in xy[:, 0].tolist()]
    y = ["" if not np.isfinite(v) else repr(v) for v in xy[:, 1].tolist()]
    src, st = result.obs.source.tolist(), result.status.tolist()
    cl, sc = result.cluster.tolist(), result.obs.score.tolist()
    if isinstance(result, PresenceResult):
        prow = zip(
            t, x, y, src, st, result.track.tolist(), result.rate.tolist(), cl, sc, strict=True
        )
        lines = [",".join(PRESENCE_COLUMNS)]
        lines += [
            f"{a},{b},{c},{d},{e},{f},{g:.6g},{h},{i:.4g}" for a, b, c, d, e, f, g, h, i in prow
        ]
    else:
        rows = zip(t, x, y, src, st, result.density.tolist(), cl, sc, strict=True)
        lines = [",".join(POSITIONS_COLUMNS)]
        lines += [f"{a},{b},{c},{d},{e},{f:.12g},{g},{h:.4g}" for a, b, c, d, e, f, g, h in rows]
    write_atomic(path, "\n".join(lines) + "\n")


def _write_parquet(path: Path, result: RegionsResult | PresenceResult) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    from harstream.presence.result import PresenceResult  # scipy: not at import time

    columns = {
        "t_ns": pa.array(result.obs.t_ns, pa.int64()),
        "x": result.obs.xy[:, 0],
        "y": result.obs.xy[:, 1],
        "source": result.obs.source.astype(str).tolist(),
        "status": result.status.astype(str).tolist(),
    }
    if isinstance(result, PresenceResult):
        columns["track"] = pa.array(result.track, pa.int64())
        columns["rate"] = result.rate
    else:
        columns["density"] = result.density
    columns["cluster"] = pa.array(result.cluster, pa.int64())
    columns["score"] = result.obs.score
    table = pa.table(columns)
    tmp = side_name(path, ".tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(table, tmp)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise SinkError(f"cannot write {path}: {err.strerror or err}") from err
    put_in_place(tmp, path)
