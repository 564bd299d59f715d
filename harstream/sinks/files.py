"""Writing an output file so that a reader never sees half of it, and nothing but a regular
file is ever replaced.

Every output goes to a name beside its target (``NAME.tmp``, or ``NAME.partial`` for an ``.rrd``
written during a run) and is renamed into place once complete: a run killed half-way leaves the
earlier output of the same name byte for byte as it was (and the next run to write that name
says that it replaces what the killed one left). A target (or its temporary name) that
exists and is not a regular file — a directory, a device such as ``/dev/full``, a FIFO — is
refused with one line, never renamed over.

Within ``together()``, outputs are renamed into place only once every one of them is written:
a write that fails (a full disk) leaves the whole earlier set as it was.
"""

from __future__ import annotations

import json
import math
import os
import stat
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from harstream.errors import SinkError


def check_target(path: str | Path) -> None:
    """Raise SinkError when ``path`` exists and is not a regular file (a symlink to one is
    followed: it is what would be replaced)."""
    p = Path(path)
    try:
        mode = os.stat(p).st_mode
    except FileNotFoundError:
        return
    except OSError as err:
        raise SinkError(f"cannot write {p}: {err.strerror or err}") from err
    if not stat.S_ISREG(mode):
        kind = "a directory" if stat.S_ISDIR(mode) else "not a regular file"
        raise SinkError(f"cannot write {p}: it exists and is {kind}; choose another name")


def side_name(path: str | Path, suffix: str) -> Path:
    """The temporary name beside ``path`` (``NAME`` + ``suffix``), checked like the target; one
    that a run which did not finish left there (killed, the machine down) is replaced, and a
    warning says so."""
    target = Path(path)
    check_target(target)
    tmp = target.with_name(target.name + suffix)
    check_target(tmp)
    if tmp.exists():
        warnings.warn(
            f"{tmp} was left by a run that did not finish (killed?): it is replaced", stacklevel=2
        )
    return tmp


_staged: list[list[tuple[Path, Path, bool]]] = []  # (tmp, target, keep if not committed)


@contextmanager
def together() -> Iterator[None]:
    """Outputs finished inside the block are renamed into place together at its end; when
    the block raises, none is, and their temporary files are removed (but those added with
    ``keep``, such as the ``.rrd.partial`` of the run so far)."""
    moves: list[tuple[Path, Path, bool]] = []
    _staged.append(moves)
    try:
        yield
    except BaseException:
        for tmp, _, keep in moves:
            if not keep:
                tmp.unlink(missing_ok=True)
        raise
    finally:
        _staged.remove(moves)
    for tmp, target, _ in moves:
        put_in_place(tmp, target, now=True)


def put_in_place(tmp: Path, target: Path, keep: bool = False, now: bool = False) -> None:
    """Rename a finished temporary file over its target (inside ``together()``: at its end;
    ``keep``: the temporary file stays if the block fails)."""
    if _staged and not now:
        _staged[-1].append((tmp, target, keep))
        return
    try:
        check_target(target)
        tmp.replace(target)
    except OSError as err:
        raise SinkError(f"cannot write {target}: {err.strerror or err}") from err


def write_atomic(path: str | Path, text: str | bytes) -> None:
    """Write ``text`` to a temporary name beside ``path``, then rename it into place."""
    target = Path(path)
    tmp = side_name(target, ".tmp")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "wb" if isinstance(text, bytes) else "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise SinkError(f"cannot write {path}: {err.strerror or err}{free_space(tmp)}") from err
    put_in_place(tmp, target)


def free_space(path: str | Path) -> str:
    """' (the disk is full)' or ' (N MB free on its disk)': what a failed write should say."""
    import shutil

    try:
        free = shutil.disk_usage(Path(path).parent).free
    except OSError:
        return ""
    return " (the disk is full)" if free < 1 << 20 else f" ({free / 1e6:,.0f} MB free on its disk)"


def json_text(doc: Any, indent: int | None = 1) -> str:
    """Strict JSON (RFC 8259: no NaN or Infinity): non-finite numbers become null."""
    return json.dumps(_finite(doc), indent=indent, allow_nan=False) + "\n"


def _finite(v: Any) -> Any:
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_finite(x) for x in v]
    if hasattr(v, "item") and getattr(v, "shape", None) == ():  # a numpy scalar
        return _finite(v.item())
    return v
