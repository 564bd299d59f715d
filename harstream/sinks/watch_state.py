"""A watcher's state folder: ``state.json`` — the harstream version and config that made it,
each input and how far it was read, and the bag time reached — and ``snapshot.npz``, the whole
state of the pass (its grids, trackers, HAR tracker, the sink's and the inputs' place; written
as data by :mod:`harstream.engine.checkpoint`), both rewritten atomically at the
re-clusterings (a snapshot at most every ``SNAPSHOT_S`` seconds of wall time) and at the end
of the messages; ``positions.bin`` holds the positions decided (the state names how many rows
are its own).

A watcher started on a folder made by another version or another config refuses it (one line).
Started on its own folder after a crash, it goes on from the snapshot: the files done are not
read again, the one being read is read on past the messages the pass had taken, and the HARs,
their ids and events come out exactly as from one uninterrupted pass — no message counted
twice or lost. With no snapshot yet (a crash in the first seconds) it replays the inputs from
their start.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from harstream import __version__
from harstream.engine import checkpoint
from harstream.engine.config import RunConfig
from harstream.errors import ParameterError, SinkError
from harstream.sinks.files import json_text, write_atomic

NAME = "state.json"
SNAPSHOT = "snapshot.npz"
POSITIONS = "positions.bin"
SNAPSHOT_S = 5.0  # wall seconds between snapshots at most (a crash loses less than this)


@functools.cache
def build_digest() -> str:
    """A digest of harstream's own code: a snapshot holds its classes' fields, so it is read
    back only by the build that wrote it."""
    h = hashlib.sha256()
    root = Path(__file__).resolve().parents[1]
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def config_digest(cfg: RunConfig) -> str:
    """A short digest of every setting of a run (two configs agree iff their digests do)."""
    text = json.dumps(dataclasses.asdict(cfg), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class WatchState:
    """The state folder of one watch (see the module).

    Args:
        folder: the ``--state`` folder (created if missing).
        cfg: the run's config.
        follower: the watch's inputs (their place: ``inputs()`` for ``state.json``,
            ``state()`` / ``resume()`` for the snapshot).
    """

    def __init__(self, folder: Path, cfg: RunConfig, follower: Any) -> None:
        self.folder, self.path, self.follower = folder, folder / NAME, follower
        self.snapshot_path = folder / SNAPSHOT
        self.positions_path = folder / POSITIONS
        self.digest = config_digest(cfg)
        self.previous: dict[str, Any] | None = None
        self.head: dict[str, Any] | None = None  # the snapshot's, once read
        self.said: list[str] = []  # the warnings shown so far (the run's list, once it runs)
        self.note = ""  # why a snapshot there is not used
        self._engine_bytes: bytes | None = None
        self._last = -math.inf  # wall time of the last snapshot
        if folder.exists() and not folder.is_dir():
            raise SinkError(f"--state {folder}: exists and is not a folder")
        if self.path.exists():
            self.previous = self._check(self._read_json(), "")
            if self.snapshot_path.exists():
                self._read_snapshot()
        self.runs = 1 + int(self.previous["runs"]) if self.previous else 1

    def _read_json(self) -> dict[str, Any]:
        try:
            doc = json.loads(self.path.read_text())
            if not isinstance(doc, dict):
                raise ValueError("not an object")
            return doc
        except (OSError, ValueError) as err:
            raise ParameterError(f"--state {self.folder}: not a harstream watch state") from err

    def _check(self, doc: dict[str, Any], what: str) -> dict[str, Any]:
        try:
            version, digest = doc["harstream"], doc["config"]
        except (KeyError, TypeError) as err:
            raise ParameterError(f"--state {self.folder}: not a harstream watch state") from err
        if version != __version__:
            raise ParameterError(
                f"--state {self.folder}{what} was written by harstream {version}, this is "
                f"{__version__}: give a new --state folder"
            )
        if digest != self.digest:
            raise ParameterError(
                f"--state {self.folder}{what} was made with another config (digest {digest}, "
                f"now {self.digest}): run with the same options or give a new --state folder"
            )
        return doc

    def _read_snapshot(self) -> None:
        try:
            doc = checkpoint.loads(self.snapshot_path.read_bytes())
            head, engine = doc["head"], doc["engine"]
        except (OSError, KeyError, TypeError, checkpoint.CheckpointError) as err:
            raise ParameterError(
                f"--state {self.folder}: {SNAPSHOT} is not a harstream snapshot ({err}); "
                "give a new --state folder"
            ) from err
        self._check(head, f" ({SNAPSHOT})")
        if head.get("build") != build_digest():
            self.note = f"{SNAPSHOT} is of another build of harstream {__version__}"
            return  # replayed instead
        self.head, self._engine_bytes = head, engine
        self.follower.resume(head["inputs"])

    def resumed(self) -> str | None:
        """What resuming does, for the user (None: a fresh start)."""
        if self.previous is None:
            return None
        if self.head is not None:
            done = sum(1 for f in self.head["inputs"]["files"] if f["done"])
            at = np.datetime64(int(self.head["t_ns"]), "ns").astype("datetime64[ms]")
            return (
                f"resuming {self.folder} from its snapshot at bag time {at} UTC "
                f"({done} recording(s) done, not read again)"
            )
        n = len(self.previous.get("inputs", []))
        t = self.previous.get("bag_time_ns")
        return (
            (f"{self.note}: " if self.note else "")
            + f"resuming {self.folder}: replaying the {n} recording(s) read before"
            + (f" (bag time reached: {t / 1e9:.3f} s)" if t else "")
            + ", then following"
        )

    def reached(self) -> int | None:
        """The bag time the previous watch on this folder had reached (None: a fresh one)."""
        t = None if self.previous is None else self.previous.get("bag_time_ns")
        return int(t) if isinstance(t, int) else None

    def warnings_before(self) -> list[str]:
        """The warnings the watch had shown when its snapshot was taken (none: a fresh start)."""
        return [] if self.head is None else list(self.head.get("warnings", []))

    def sink_state(self) -> dict[str, Any] | None:
        """The sink's part of the snapshot (None: no snapshot)."""
        return None if self.head is None else self.head["sink"]

    def engine_state(self, engine: Any) -> dict[str, Any] | None:
        """The engine's part of the snapshot, its live parts those of ``engine`` (None: no
        snapshot)."""
        if self._engine_bytes is None:
            return None
        try:
            state: dict[str, Any] = checkpoint.loads(self._engine_bytes, engine.externals())
        except checkpoint.CheckpointError as err:
            raise ParameterError(f"--state {self.folder}: {SNAPSHOT}: {err}") from err
        self._engine_bytes = None
        return state

    def checkpoint(self, engine: Any, at_end: bool = False) -> None:
        """At a re-clustering (or the end of the messages): ``state.json``, and a snapshot
        when the last is ``SNAPSHOT_S`` old (always at the end)."""
        now = time.monotonic()
        if at_end or now - self._last >= SNAPSHOT_S:
            self._last = now
            head = {
                "harstream": __version__,
                "config": self.digest,
                "build": build_digest(),
                "t_ns": engine.bag_time,
                "inputs": self.follower.state(),
                "sink": None if engine.sink is None else engine.sink.state(),
                "warnings": list(self.said),
            }
            body = checkpoint.dumps(engine.state(), engine.externals())
            write_atomic(self.snapshot_path, checkpoint.dumps({"head": head, "engine": body}))
        self.write(engine.bag_time)

    def write(self, t_ns: int, finished: bool = False) -> None:
        """Write ``state.json`` (atomically) as of bag time ``t_ns``."""
        self.folder.mkdir(parents=True, exist_ok=True)
        doc = {
            "harstream": __version__,
            "config": self.digest,
            "runs": self.runs,
            "bag_time_ns": t_ns,
            "finished": finished,
            "inputs": self.follower.inputs(),
        }
        write_atomic(self.path, json_text(doc))
