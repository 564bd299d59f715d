"""Writing an output file so that a reader never sees half of it."""

from __future__ import annotations

from pathlib import Path

from harstream.errors import SinkError


def write_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to a temporary name beside ``path``, then rename it into place."""
    target = Path(path)
    tmp = target.with_name(target.name + ".tmp")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_text(text)
        tmp.replace(target)
    except OSError as err:
        raise SinkError(f"cannot write {path}: {err.strerror or err}") from err
