"""A watcher's state folder: ``state.json``, rewritten atomically at every re-clustering and at
the end — the harstream version and config that made it, each input and how far it was read,
and the bag time reached.

A watcher started on a folder made by another version or another config refuses it (one line).
Started on its own folder after a crash, it resumes by replaying: the inputs are read again
from their start (the outputs rebuilt from nothing on the way), so the HARs, their ids and
events come out exactly as from one uninterrupted pass — no message counted twice or lost.
Replay costs the reading time of the history; snapshots of the grids will make it bounded.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from harstream import __version__
from harstream.engine.config import RunConfig
from harstream.errors import ParameterError, SinkError
from harstream.sinks.files import json_text, write_atomic

NAME = "state.json"


def config_digest(cfg: RunConfig) -> str:
    """A short digest of every setting of a run (two configs agree iff their digests do)."""
    text = json.dumps(dataclasses.asdict(cfg), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


class WatchState:
    """The state folder of one watch (see the module).

    Args:
        folder: the ``--state`` folder (created if missing).
        cfg: the run's config.
        inputs: called at each checkpoint: each input's path, bytes read and whether done.
    """

    def __init__(
        self, folder: Path, cfg: RunConfig, inputs: Callable[[], list[dict[str, Any]]]
    ) -> None:
        self.folder, self.path, self.inputs = folder, folder / NAME, inputs
        self.digest = config_digest(cfg)
        self.previous: dict[str, Any] | None = None
        if folder.exists() and not folder.is_dir():
            raise SinkError(f"--state {folder}: exists and is not a folder")
        if self.path.exists():
            self.previous = self._read()
        self.runs = 1 + int(self.previous["runs"]) if self.previous else 1

    def _read(self) -> dict[str, Any]:
        try:
            doc = json.loads(self.path.read_text())
            version, digest = doc["harstream"], doc["config"]
        except (OSError, ValueError, KeyError, TypeError) as err:
            raise ParameterError(f"--state {self.folder}: not a harstream watch state") from err
        if version != __version__:
            raise ParameterError(
                f"--state {self.folder} was written by harstream {version}, this is "
                f"{__version__}: give a new --state folder"
            )
        if digest != self.digest:
            raise ParameterError(
                f"--state {self.folder} was made with another config (digest {digest}, now "
                f"{self.digest}): run with the same options or give a new --state folder"
            )
        return doc  # type: ignore[no-any-return]

    def resumed(self) -> str | None:
        """What resuming replays, for the user (None: a fresh start)."""
        if self.previous is None:
            return None
        n = len(self.previous.get("inputs", []))
        t = self.previous.get("bag_time_ns")
        return (
            f"resuming {self.folder}: replaying the {n} recording(s) read before"
            + (f" (bag time reached: {t / 1e9:.3f} s)" if t else "")
            + ", then following"
        )

    def reached(self) -> int | None:
        """The bag time the previous watch on this folder had reached (None: a fresh one)."""
        t = None if self.previous is None else self.previous.get("bag_time_ns")
        return int(t) if isinstance(t, int) else None

    def checkpoint(self, t_ns: int, finished: bool = False) -> None:
        """Write ``state.json`` (atomically) as of bag time ``t_ns``."""
        self.folder.mkdir(parents=True, exist_ok=True)
        doc = {
            "harstream": __version__,
            "config": self.digest,
            "runs": self.runs,
            "bag_time_ns": t_ns,
            "finished": finished,
            "inputs": self.inputs(),
        }
        write_atomic(self.path, json_text(doc))
