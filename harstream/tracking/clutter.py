"""Static clutter: where segments that are not legs keep being seen (a chair's or a table's leg
the classifier sometimes takes for a leg). Per cell of CLUTTER_CELL metres, decaying counts
(half-life CLUTTER_HALF_LIFE_S) of non-leg and of leg sightings; a cell is clutter when its
non-leg sightings are at least CLUTTER_MIN and at least CLUTTER_SHARE of all sightings there."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from harstream.observation import FloatArray

NS = 1_000_000_000
CLUTTER_CELL = 0.15  # metres
CLUTTER_HALF_LIFE_S = 30.0
CLUTTER_MIN = 5.0  # non-leg sightings (decayed) that make a cell clutter ...
CLUTTER_SHARE = 0.5  # ... when they are at least this share of all sightings there
FLUSH_NS = 1_000_000_000  # the clutter map learns once per second of bag time


class ClutterMap:
    """Where segments that are not legs keep being seen: per cell, decaying counts of non-leg
    and of leg sightings. Sightings are learnt once per FLUSH_NS of bag time, in one batch."""

    def __init__(self) -> None:
        self._cells: dict[tuple[int, int], list[float]] = {}  # [non-leg, leg, t_s]
        self._pending: list[tuple[int, FloatArray, FloatArray]] = []
        self._since: int | None = None

    def add(self, t_ns: int, legs: FloatArray, others: FloatArray | None) -> None:
        """One scan's legs and other segments (centres, the tracker's frame)."""
        o = np.zeros((0, 2)) if others is None else np.asarray(others, np.float64).reshape(-1, 2)
        if len(legs) == 0 and len(o) == 0:
            return
        self._pending.append((t_ns, legs, o))
        if self._since is None:
            self._since = t_ns
        elif t_ns - self._since >= FLUSH_NS:
            self._flush()

    def _flush(self) -> None:
        if not self._pending:
            return
        for column in (0, 1):  # non-leg sightings (the scans' others), then legs
            seen = [(t, o if column == 0 else lg) for t, lg, o in self._pending]
            seen = [(t, q) for t, q in seen if len(q)]
            if not seen:
                continue
            pts = [q for _, q in seen]
            times = np.concatenate([np.full(len(q), t, np.int64) for t, q in seen])
            ij = np.floor(np.vstack(pts) / CLUTTER_CELL).astype(np.int64)
            key = (ij[:, 0] << 32) + (ij[:, 1] & 0xFFFFFFFF)  # one int64 per cell: a fast unique
            keys, first, inv, n = np.unique(
                key, return_index=True, return_inverse=True, return_counts=True
            )
            last = np.zeros(len(keys), np.int64)
            np.maximum.at(last, inv.reshape(-1), times)
            cells = ij[first]
            for (i, j), count, t in zip(
                cells.tolist(), n.tolist(), (last / NS).tolist(), strict=True
            ):
                cell = self._cells.get((i, j))
                if cell is None:
                    self._cells[(i, j)] = cell = [0.0, 0.0, t]
                f = 0.5 ** (max(0.0, t - cell[2]) / CLUTTER_HALF_LIFE_S)
                cell[0] *= f
                cell[1] *= f
                cell[2] = max(cell[2], t)
                cell[column] += count
        t_now = self._pending[-1][0] / NS
        self._pending.clear()
        self._since = None
        if len(self._cells) > 200_000:  # forget cells not seen for many half-lives
            old = [k for k, c in self._cells.items() if t_now - c[2] > 10 * CLUTTER_HALF_LIFE_S]
            for cell_key in old:
                del self._cells[cell_key]

    def at(self, xy: FloatArray, t_ns: int) -> npt.NDArray[np.bool_]:
        """(N,) which points lie on clutter at bag time ``t_ns`` (the learnt cells plus the
        sightings still waiting for their batch)."""
        pts = np.asarray(xy, np.float64).reshape(-1, 2)
        if len(pts) == 0 or (not self._cells and not self._pending):
            return np.zeros(len(pts), bool)
        ij = np.floor(pts / CLUTTER_CELL).astype(np.int64)
        non = np.zeros(len(pts))
        leg = np.zeros(len(pts))
        for column, counts in ((1, non), (2, leg)):
            waiting = [p[2] if column == 1 else p[1] for p in self._pending]  # others, legs
            if any(len(w) for w in waiting):
                cells = np.floor(np.vstack(waiting) / CLUTTER_CELL).astype(np.int64)
                counts += (ij[:, None, :] == cells[None, :, :]).all(axis=2).sum(axis=1)
        t = t_ns / NS
        for k, (i, j) in enumerate(ij.tolist()):
            cell = self._cells.get((i, j))
            if cell is not None:
                f = 0.5 ** (max(0.0, t - cell[2]) / CLUTTER_HALF_LIFE_S)
                non[k] += cell[0] * f
                leg[k] += cell[1] * f
        return np.asarray((non >= CLUTTER_MIN) & (non >= CLUTTER_SHARE * (non + leg)))
