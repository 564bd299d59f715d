"""Blueprints written again and again without the process growing (rerun-sdk 0.41).

``RecordingStream.save(default_blueprint=...)`` and ``send_blueprint()`` make a new blueprint
stream at every call, and rerun keeps about a megabyte of each after it is gone (a one-off
experiment, one stream: 60 ``save`` calls with a blueprint, 101 -> 187 MB; 60
``send_blueprint`` calls, 101 -> 152 MB; 60 ``save`` calls without one, flat): a watch writing
a file an hour, its blueprint at the start and again at the end, grew ~2 MB an hour from them
alone. Here one blueprint stream per application is made once; each blueprint is logged into
it at a later step (the viewer shows the latest) after it is given a fresh in-memory sink
(which carries the store's info again, so every file's blueprint is whole: each of 200 files
read back holds one, and the viewer lays the views out by it). 200 files, two blueprints each:
+5 MB from the 20th file to the 200th.

It uses rerun's ``bindings`` and ``Blueprint._log_to_stream`` (what ``save`` does inside, in
0.41, the version pinned); where those are missing it falls back to the public calls.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import rerun as rr

_SENDERS: dict[str, _Sender] = {}


class _Sender:
    """One application's blueprint stream and its memory storage."""

    def __init__(self, application_id: str) -> None:
        from rerun import bindings  # type: ignore[attr-defined]
        from rerun.recording_stream import RecordingStream

        self._stream = RecordingStream._from_native(
            bindings.new_blueprint(
                application_id=application_id,
                make_default=False,
                make_thread_default=False,
                default_enabled=True,
            )
        )
        self._n = 0  # each blueprint at a later step than the last: the viewer takes the latest

    def storage(self, blueprint: Any) -> Any:
        """The storage holding ``blueprint`` alone (what save / send take, and empty)."""
        memory: Any = self._stream.memory_recording()  # a new sink: the store's info again
        self._stream.set_time("blueprint", sequence=self._n)
        self._n += 1
        blueprint.to_blueprint()._log_to_stream(self._stream)
        self._stream.flush()
        return memory.storage


def _sender(rec: rr.RecordingStream) -> _Sender | None:
    from rerun.recording_stream import get_application_id

    app = get_application_id(recording=rec)
    if app is None:
        return None
    try:
        if app not in _SENDERS:
            _SENDERS[app] = _Sender(app)
        return _SENDERS[app]
    except (AttributeError, ImportError, TypeError):  # another rerun: its public calls
        return None


def save(rec: rr.RecordingStream, path: str | Path, blueprint: Any = None) -> None:
    """``rec.save(path, default_blueprint=blueprint)``, without the leak (see the module)."""
    sender = None if blueprint is None else _sender(rec)
    if sender is None:
        rec.save(str(path), default_blueprint=blueprint)
        return
    from rerun import bindings  # type: ignore[attr-defined]

    bindings.save(
        path=str(path),
        default_blueprint=sender.storage(blueprint),
        recording=rec.to_native(),
        write_footer=True,
    )


def send(rec: rr.RecordingStream, blueprint: Any) -> None:
    """``rec.send_blueprint(blueprint)``, without the leak (see the module)."""
    sender = _sender(rec)
    if sender is None:
        rec.send_blueprint(blueprint)
        return
    from rerun import bindings  # type: ignore[attr-defined]

    bindings.send_blueprint(sender.storage(blueprint), True, True, recording=rec.to_native())
