"""Pictures of a recording at chosen moments, from a headless Rerun viewer (rerun-sdk 0.41).

The viewer renders with whatever Vulkan adapter the machine has; a machine without a screen or
a GPU needs Mesa's software one (``apt-get install mesa-vulkan-drivers``). Loading is
asynchronous: the recording is open once the viewer reports nothing loading.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import socket
import sys
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from rerun.chunk import RrdReader

from harstream.errors import ParameterError, SinkError
from harstream.sinks import entities as E

NS = 1_000_000_000
LOAD_TIMEOUT_S = 120.0
NO_ADAPTER = (
    "no graphics adapter for the headless viewer (on a machine without a GPU, "
    "apt-get install mesa-vulkan-drivers gives a software one)"
)


def parse_moment(text: str) -> float | None:
    """Seconds from the start: ``95``, ``95.5``, ``1:35`` (M:SS) or ``end`` (None)."""
    t = text.strip().lower()
    if t == "end":
        return None
    m = re.fullmatch(r"(\d+):([0-5]\d(?:\.\d*)?)", t)
    if m:
        return int(m.group(1)) * 60 + float(m.group(2))
    try:
        s = float(t)
    except ValueError:
        s = -1.0
    if not s >= 0:
        raise ParameterError(f"--at {text!r}: give seconds from the start, M:SS or end")
    return s


def moment_name(text: str) -> str:
    """A file-name-safe form of a moment as given (``1:35`` -> ``1m35``)."""
    return re.sub(r"[^0-9a-z.]+", "m", text.strip().lower())


def time_span(path: Path) -> tuple[int, int]:
    """First and last bag time (ns) in a recording."""
    lo, hi = None, None
    try:
        for chunk in RrdReader(str(path)).stream().to_chunks():
            batch = chunk.to_record_batch()
            if E.TIMELINE not in batch.schema.names or chunk.num_rows == 0:
                continue
            t = np.asarray(batch.column(E.TIMELINE).cast("int64").to_numpy(zero_copy_only=False))
            lo = int(t.min()) if lo is None else min(lo, int(t.min()))
            hi = int(t.max()) if hi is None else max(hi, int(t.max()))
    except (OSError, RuntimeError, ValueError) as err:
        raise SinkError(f"cannot read {path}: {err}") from err
    if lo is None or hi is None:
        raise SinkError(f"{path} holds nothing on the {E.TIMELINE} timeline")
    return lo, hi


def _chosen_views(viewer: Any, names: list[str]) -> list[tuple[str, str]]:
    if not names:
        return []
    ids = {v.name.lower(): v.view_id for v in viewer.get_state().views}
    missing = [n for n in names if n.strip().lower() not in ids]
    if missing:
        raise SinkError(
            f"--view {missing[0]!r}: the recording has no such view (it has: "
            f"{', '.join(sorted(ids))})"
        )
    return [(n, ids[n.strip().lower()]) for n in names]


def _slug(name: str) -> str:
    return re.sub(r"[^0-9a-z]+", "-", name.lower()).strip("-") or "view"


def _resize(png: Path, size: tuple[int, int]) -> None:
    img = cv2.imread(str(png))
    if img is None:
        raise SinkError(f"the viewer wrote no picture to {png}")
    cv2.imwrite(str(png), cv2.resize(img, size, interpolation=cv2.INTER_AREA))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _viewer_executable() -> str | None:
    here = Path(sys.executable).parent / "rerun"
    return str(here) if here.exists() else shutil.which("rerun")


def snapshot(
    path: Path,
    moments: list[str],
    out_dir: Path,
    size: tuple[int, int] | None = None,
    views: list[str] | None = None,
) -> list[Path]:
    """One PNG of the whole viewer per moment, ``out_dir/<stem>-<moment>.png``, and one of each
    view named in ``views`` (as the viewer titles it: ``camera``, ``map (top-down)``…),
    ``out_dir/<stem>-<moment>-<view>.png``."""
    if not path.is_file():
        raise SinkError(f"{path}: no such recording")
    seconds = [parse_moment(m) for m in moments]
    start, end = time_span(path)
    exe = _viewer_executable()
    if exe is None:
        raise SinkError("the rerun viewer is not installed (pip install rerun-sdk==0.41.*)")
    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp")
    import rerun.experimental as rx

    out_dir.mkdir(parents=True, exist_ok=True)
    quiet = "RUST_LOG" not in os.environ  # the viewer's own log: errors only, unless asked
    if quiet:
        os.environ["RUST_LOG"] = "error"
    try:
        viewer = rx.ViewerClient.spawn(headless=True, port=_free_port(), executable_path=exe)
    except (RuntimeError, OSError, TimeoutError) as err:
        raise SinkError(f"{NO_ADAPTER}: {err}") from err
    finally:
        if quiet:
            del os.environ["RUST_LOG"]
    written = []
    try:
        viewer.open(str(path.resolve()))
        deadline = time.monotonic() + LOAD_TIMEOUT_S
        time.sleep(1.0)
        while viewer.get_state().loading:
            if time.monotonic() > deadline:
                raise SinkError(
                    f"{path}: the viewer did not finish loading in {LOAD_TIMEOUT_S:g} s"
                )
            time.sleep(0.3)
        chosen = _chosen_views(viewer, views or [])
        for text, s in zip(moments, seconds, strict=True):
            at = end if s is None else min(end, start + round(s * NS))
            viewer.set_time(
                timeline=E.TIMELINE, timestamp=np.datetime64(at, "ns"), play_state="paused"
            )
            time.sleep(1.0)  # a frame or two to draw the new moment
            stem = f"{path.stem}-{moment_name(text)}"
            for png, view_id in [(out_dir / f"{stem}.png", None)] + [
                (out_dir / f"{stem}-{_slug(name)}.png", vid) for name, vid in chosen
            ]:
                viewer.save_screenshot(str(png), view_id=view_id)
                if size is not None and view_id is None:
                    _resize(png, size)
                written.append(png)
    except (RuntimeError, OSError) as err:
        raise SinkError(f"{NO_ADAPTER}: {err}") from err
    finally:
        with contextlib.suppress(RuntimeError, OSError):
            viewer.quit()
    return written
