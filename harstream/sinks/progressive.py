"""A Rerun sink that also leaves the HARs so far on disk at every re-clustering, for a run that
does not end by itself (``harstream watch``): ``hars.geojson`` and ``summary.json`` rewritten
atomically, so a reader always finds a whole file of the latest state."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from harstream.engine.stream import Clustering
from harstream.sinks.files import json_text, write_atomic
from harstream.sinks.geojson import write_hars
from harstream.sinks.rerun_sink import RerunSink


class ProgressiveSink(RerunSink):
    """:class:`RerunSink` + the latest HARs and a short summary, rewritten at each update.

    Args:
        path: the ``.rrd``.
        hars: where the HARs so far go (GeoJSON).
        summary: where the state so far goes (JSON).
        meta: the method and parameters the HAR file records.
        also: called after each update with its bag time (the watcher's checkpoint).
        live: more Rerun sinks (a viewer to stream to, or a server for viewers).
    """

    def __init__(
        self,
        path: str | Path,
        hars: Path,
        summary: Path,
        meta: dict[str, Any],
        recording_id: str = "harstream",
        also: Callable[[int], None] | None = None,
        live: list[Any] | None = None,
    ) -> None:
        super().__init__(path, recording_id, live)
        self.hars_path, self.summary_path, self.meta, self.also = hars, summary, meta, also
        self.events: list[dict[str, Any]] = []
        self.updates = 0

    def regions(self, t_ns: int, c: Clustering) -> None:
        super().regions(t_ns, c)
        from harstream.cli.run import har_json

        self.updates += 1
        self.events += [
            {"t_ns": e.t_ns, "kind": e.kind, "har": e.har_id, "other": e.other} for e in c.events
        ]
        write_hars(self.hars_path, c.hars, {**self.meta, "bag_time_ns": t_ns})
        write_atomic(
            self.summary_path,
            json_text(
                {
                    "running": True,
                    "bag_time_ns": t_ns,
                    "reclusterings": self.updates,
                    "positions": c.n_positions,
                    "hars": [har_json(h) for h in c.hars],
                    "events": self.events,
                    **self.meta,
                }
            ),
        )
        if self.also is not None:
            self.also(t_ns)
