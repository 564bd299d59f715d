"""Readers for position files: CSV with ``t,x,y``, ETH/UCY 4-column text, Edinburgh Forum tracks.

Every reader returns :class:`~harstream.observation.Observations` (times in int nanoseconds,
positions in metres) in file order, plus the track id of each row where the format has one.
"""

from __future__ import annotations

import csv
import io
import re
import warnings
from pathlib import Path

import numpy as np

from harstream.errors import SourceError
from harstream.observation import IntArray, Observations

FORMATS = ("csv", "ethucy", "edinburgh")
ETHUCY_FPS = 25.0  # frame numbers count at 25 fps; annotated every 10th frame = 2.5 fps
EDINBURGH_FPS = 9.0  # "~9 fps (frame index = time)"
EDINBURGH_M_PER_PX = 0.0247
MAX_T_S = 9.2e9  # int64 nanoseconds end in 2262: a later (or negative) time is no clock's
_TRACK = re.compile(rb"\[(-?\d+(?:\.\d+)?) (-?\d+(?:\.\d+)?) (\d+)\]")


def detect_format(path: str | Path) -> str:
    """``csv``, ``ethucy`` or ``edinburgh`` from the first few kilobytes of a file."""
    head = _read(path, limit=8192)
    if b"TRACK.R" in head or b"Properties.R" in head:
        return "edinburgh"
    lines = [ln.strip() for ln in head.decode("utf-8", "replace").splitlines() if ln.strip()]
    if not lines:
        raise SourceError(f"{path}: empty file")
    first = [c.strip().lower() for c in lines[0].split(",")]
    if {"t", "x", "y"} <= set(first):
        return "csv"
    fields = lines[0].split()
    if len(fields) == 4 and all(_is_number(f) for f in fields):
        return "ethucy"
    raise SourceError(
        f"{path}: cannot tell the format (expected a CSV header with t,x,y, ETH/UCY "
        "'frame id x y' rows or Edinburgh TRACK.R lines); pass --format"
    )


def read_positions(path: str | Path, fmt: str = "auto") -> tuple[Observations, IntArray]:
    """Read one position file; returns (observations, track id per row or -1)."""
    if fmt == "auto":
        fmt = detect_format(path)
    if fmt == "csv":
        return read_csv(path)
    if fmt == "ethucy":
        return read_ethucy(path)
    if fmt == "edinburgh":
        return read_edinburgh(path)
    raise SourceError(f"unknown position format {fmt!r} (choose from auto, {', '.join(FORMATS)})")


def read_csv(path: str | Path) -> tuple[Observations, IntArray]:
    """CSV with a header holding ``t,x,y`` (t in seconds; any other columns are allowed).

    Optional columns: ``robot_x,robot_y`` (robot position, for the range limit), ``score``,
    ``source``, ``id`` or ``track`` (track id).
    """
    text = _read(path).decode("utf-8", "replace")
    reader = csv.reader(io.StringIO(text, newline=""))  # \r, \n and \r\n all end a row
    try:
        header = [h.strip().lower() for h in next(reader)]
        missing = [c for c in ("t", "x", "y") if c not in header]
        if missing:
            raise SourceError(f"{path}: CSV header lacks column(s) {', '.join(missing)}")
        rows = [r for r in reader if r and any(c.strip() for c in r)]
    except StopIteration as err:
        raise SourceError(f"{path}: empty file") from err
    except csv.Error as err:
        raise SourceError(f"{path}:{reader.line_num}: not CSV ({err})") from err
    col = {name: i for i, name in enumerate(header)}

    def numeric(name: str) -> np.ndarray:
        i = col[name]
        try:
            return np.array([float(r[i]) if r[i].strip() else np.nan for r in rows])
        except (ValueError, IndexError) as err:
            line = next(k for k, r in enumerate(rows, 2) if not _cell_ok(r, i))
            raise SourceError(f"{path}:{line}: column {name!r} is not a number") from err

    t = numeric("t")
    if np.isnan(t).any():  # (an infinite time is absurd: skipped with the others)
        line = int(np.flatnonzero(np.isnan(t))[0]) + 2
        raise SourceError(f"{path}:{line}: missing time t")
    xy = np.column_stack([numeric("x"), numeric("y")])
    robot = (
        np.column_stack([numeric("robot_x"), numeric("robot_y")])
        if "robot_x" in col and "robot_y" in col
        else None
    )
    score = numeric("score") if "score" in col else None
    source = np.array([r[col["source"]] for r in rows]) if "source" in col else "positions"
    track_col = "id" if "id" in col else "track" if "track" in col else None
    track = _ids(numeric(track_col)) if track_col else np.full(len(rows), -1, np.int64)
    keep = _sane_times(path, t)
    obs = Observations.create(
        seconds_to_ns(t[keep]),
        xy[keep],
        source if isinstance(source, str) else source[keep],
        None if robot is None else robot[keep],
        None if score is None else score[keep],
    )
    return obs, track[keep]


def read_ethucy(path: str | Path) -> tuple[Observations, IntArray]:
    """ETH/UCY ``frame id x y`` rows (whitespace separated, metres); t = frame / 25 s."""
    try:
        data = np.loadtxt(io.BytesIO(_read(path)), ndmin=2)
    except ValueError as err:
        raise SourceError(f"{path}: not ETH/UCY 'frame id x y' text ({err})") from err
    if data.shape[1] != 4:
        raise SourceError(f"{path}: ETH/UCY rows need 4 columns, found {data.shape[1]}")
    data = data[_sane_times(path, data[:, 0] / ETHUCY_FPS)]
    t_ns = np.round(data[:, 0] * (1e9 / ETHUCY_FPS)).astype(np.int64)
    return Observations.create(t_ns, data[:, 2:4]), _ids(data[:, 1])


def read_edinburgh(path: str | Path) -> tuple[Observations, IntArray]:
    """Edinburgh Informatics Forum ``TRACK.Rn=[[x y frame];...]`` lines.

    Pixels x 0.0247 m, axes as in the camera image (x right, y down); t = frame / 9 s.
    """
    parts, tracks = [], []
    for line in _read(path).splitlines():
        if not line.lstrip().startswith(b"TRACK.R"):
            continue
        found = _TRACK.findall(line)
        if found:
            parts.append(np.array(found, dtype=np.float64))
            tid = line.split(b"=", 1)[0].strip()[7:]
            tid_ok = tid.isdigit() and len(tid) < 19
            tracks.append(np.full(len(found), int(tid) if tid_ok else -1, np.int64))
    if not parts:
        raise SourceError(f"{path}: no TRACK.R lines with [x y frame] points")
    data, track = np.concatenate(parts), np.concatenate(tracks)
    keep = _sane_times(path, data[:, 2] / EDINBURGH_FPS)
    data, track = data[keep], track[keep]
    t_ns = np.round(data[:, 2] * (1e9 / EDINBURGH_FPS)).astype(np.int64)
    return Observations.create(t_ns, data[:, :2] * EDINBURGH_M_PER_PX), track


def _sane_times(path: str | Path, t_s: np.ndarray) -> np.ndarray:
    """Rows whose time (seconds) is one a clock can give: 0 <= t < MAX_T_S. The others are
    skipped, with one warning that counts them."""
    keep = np.asarray((t_s >= 0) & (t_s < MAX_T_S))
    if not keep.all():
        bad = np.flatnonzero(~keep)
        warnings.warn(
            f"{path}: {len(bad)} row(s) with a negative or absurd time skipped "
            f"(the first is row {int(bad[0]) + 1}: t = {float(t_s[bad[0]]):.6g} s)",
            stacklevel=3,
        )
    return keep


def _ids(values: np.ndarray) -> IntArray:
    """Track ids as int64; a value that is no integer in int64's range is no id (-1)."""
    ok = np.isfinite(values) & (np.abs(values) < 2.0**62) & (values == np.round(values))
    return np.where(ok, values, -1.0).astype(np.int64)


def seconds_to_ns(t: np.ndarray) -> IntArray:
    """Seconds (float) to int64 nanoseconds, rounded to the nearest."""
    return np.round(np.asarray(t, dtype=np.float64) * 1e9).astype(np.int64)


def _read(path: str | Path, limit: int | None = None) -> bytes:
    p = Path(path)
    try:
        with p.open("rb") as fh:
            return fh.read(limit) if limit else fh.read()
    except FileNotFoundError as err:
        raise SourceError(f"{path}: no such file") from err
    except IsADirectoryError as err:
        raise SourceError(f"{path}: is a directory, not a position file") from err
    except OSError as err:
        raise SourceError(f"{path}: cannot read ({err.strerror or err})") from err


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _cell_ok(row: list[str], i: int) -> bool:
    return i < len(row) and (not row[i].strip() or _is_number(row[i]))
