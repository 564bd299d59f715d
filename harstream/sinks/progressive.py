"""A Rerun sink for a run that does not end by itself (``harstream watch``): the HARs so far
left on disk at every re-clustering (``hars.geojson`` and ``summary.json`` rewritten atomically,
so a reader always finds a whole file of the latest state), and the ``.rrd`` written in
segments of bag time, each a file of its own (``<UTC start>Z.rrd``, its map, legend and
blueprint in it). A segment ends at the first re-clustering at or after its end."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from harstream.engine.contracts import Clustering
from harstream.sinks.files import json_text, write_atomic
from harstream.sinks.geojson import event_json, har_json, write_hars
from harstream.sinks.rerun_sink import RerunSink


def segment_name(t_ns: int) -> str:
    """``2026-01-05T09-00-00Z``: a segment's start in UTC, as a file name."""
    return str(np.datetime64(int(t_ns), "ns").astype("datetime64[s]")).replace(":", "-") + "Z"


class ProgressiveSink(RerunSink):
    """:class:`RerunSink` + the latest HARs and a short summary, rewritten at each update.

    Args:
        path: the ``.rrd``.
        hars: where the HARs so far go (GeoJSON).
        summary: where the state so far goes (JSON).
        meta: the method and parameters the HAR file records.
        live: more Rerun sinks (a viewer to stream to, or a server for viewers).
        segment: (start, length) in ns of bag time: a file per segment (None: one file).
        replay_until: bag time a resumed watch had reached: the updates before it rebuild
            the state and leave the files on disk as they are (no step back in time).
    """

    def __init__(
        self,
        path: str | Path,
        hars: Path,
        summary: Path,
        meta: dict[str, Any],
        recording_id: str = "harstream",
        live: list[Any] | None = None,
        segment: tuple[int, int] | None = None,
        replay_until: int | None = None,
    ) -> None:
        super().__init__(path, recording_id, live)
        self.hars_path, self.summary_path, self.meta = hars, summary, meta
        self.events: list[dict[str, Any]] = []
        self.updates = 0
        self.segments: list[Path] = []  # finished segment files
        self.replay_until = replay_until
        self._segment = segment  # (start ns, length ns) of the segments, or None: one file
        self._next: int | None = None  # the start of the segment to open at the next call
        self._end = None if segment is None else segment[0] + segment[1]

    def state(self) -> dict[str, Any]:
        """The sink's place at a checkpoint: the segments written, the one being written,
        the next, and the events so far."""
        return {
            **super().state(),
            "events": list(self.events),
            "updates": self.updates,
            "segments": [str(p) for p in self.segments],
            "next": self._next,
            "end": self._end,
        }

    @staticmethod
    def resume_name(state: dict[str, Any], t_ns: int) -> str:
        """The file a resumed watch writes first: the segment due next, else one named by
        the bag time it resumes at (its segment's start is in the file the crash left)."""
        return segment_name(t_ns if state["next"] is None else int(state["next"]))

    def resume(self, state: dict[str, Any]) -> None:
        """Go on from a saved :meth:`state` (the file opened: :meth:`resume_name`)."""
        super().resume(state)
        self.events, self.updates = list(state["events"]), int(state["updates"])
        self.segments = [Path(p) for p in state["segments"]]
        self._next, self._end = None, state["end"]

    def _series_since(self) -> int | None:
        """A segment holds its own time only: the HARs' rates from its start."""
        if self._segment is None or self._end is None:
            return None
        return int(self._end - self._segment[1])

    def _roll(self) -> None:
        """Finish this segment and open the next, when a re-clustering has ended it."""
        if self._next is None:
            return
        start, self._next = self._next, None
        self.segments.append(self.path)
        self._next_file(self.path.with_name(f"{segment_name(start)}.rrd"))

    def map(self, t_ns: int, occupancy: Any) -> None:
        self._roll()
        super().map(t_ns, occupancy)

    def image(self, t_ns: int, jpeg: bytes) -> None:
        self._roll()
        super().image(t_ns, jpeg)

    def boxes(self, t_ns: int, boxes: Any) -> None:
        self._roll()
        super().boxes(t_ns, boxes)

    def scans(self, t_ns: Any, points: Any) -> None:
        self._roll()
        super().scans(t_ns, points)

    def robot(self, t_ns: Any, poses: Any) -> None:
        self._roll()
        super().robot(t_ns, poses)

    def positions(self, t_ns: Any, xy: Any, status: Any) -> None:
        self._roll()
        super().positions(t_ns, xy, status)

    def regions(self, t_ns: int, c: Clustering) -> None:
        self._roll()
        super().regions(t_ns, c)
        if self._segment is not None and self._end is not None and t_ns >= self._end:
            length = self._segment[1]
            while self._end <= t_ns:  # a gap in bag time skips the empty segments
                start, self._end = self._end, self._end + length
            self._next = start
        self.updates += 1
        self.events += [event_json(e) for e in c.events]
        if self.replay_until is not None and t_ns < self.replay_until:
            return  # replaying what a resumed watch had done: its files stay as they are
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
