"""Human Activity Regions: clusters turned into polygons, with ids that stay stable.

A HAR is one DBSCAN cluster of kept positions (the thesis method: its convex hull) or one region
of grid cells (the presence method: its outline, with the dwell time, the time observed and the
rate behind it); either way a centroid, area, number of positions and the bag time it was first
and last seen. :class:`HarTracker` matches each re-clustering to the previous regions by
overlap, so a desk keeps its id while it grows, and reports what changed (appeared, grew,
shrank, merged, split, vanished, reappeared).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from harstream.geometry.polygon import area, centroid, contains, convex_hull
from harstream.geometry.raster import Heatmap
from harstream.observation import FloatArray, IntArray

GROWTH = 0.2  # relative change in area that counts as "grew" / "shrank"


@dataclass(frozen=True)
class Har:
    """One Human Activity Region (map frame, metres, bag-time nanoseconds).

    Attributes:
        id: stable id (>= 1).
        polygon: (K, 2) counter-clockwise convex hull of its positions.
        centroid: (2,) area centroid of the polygon.
        area_m2: polygon area.
        n_positions: positions in the cluster.
        first_seen_ns / last_seen_ns: earliest and latest bag time of those positions (or of
            the HAR this one continues).
        dwell_s, observed_s, rate, rate_low: presence method only (NaN otherwise): person-
            seconds of dwell in the region, seconds its peak cell was observed, the rate there
            (person-seconds per observed second) and its lower credible bound.
    """

    id: int
    polygon: FloatArray
    centroid: FloatArray
    area_m2: float
    n_positions: int
    first_seen_ns: int
    last_seen_ns: int
    dwell_s: float = math.nan
    observed_s: float = math.nan
    rate: float = math.nan
    rate_low: float = math.nan


@dataclass(frozen=True)
class HarEvent:
    """Something that happened to a HAR at a re-clustering (``kind`` is one of appeared, grew,
    shrank, merged, split, vanished, reappeared; ``other`` is the HAR merged into or split from)."""

    t_ns: int
    kind: str
    har_id: int
    other: int | None = None

    def describe(self) -> str:
        """One line for a log."""
        if self.kind == "merged":
            return f"HAR {self.har_id} merged into HAR {self.other}"
        if self.kind == "split":
            return f"HAR {self.har_id} split from HAR {self.other}"
        return f"HAR {self.har_id} {self.kind}"


@dataclass(frozen=True)
class RegionUpdate:
    """What one re-clustering decided, for the engine to route.

    Attributes:
        t_ns: bag time of the re-clustering.
        hars, events: the HARs now and what changed.
        rows: store rows whose status is decided now, with ``status`` (N,) each (``kept`` /
            ``filtered`` for the thesis method, ``dwell`` / ``transit`` for presence) and, for
            presence, ``track`` (N,) their track ids.
        n_used, n_valid: positions behind the HARs (kept, or dwell) and valid positions so far.
        heatmaps: name -> heatmap (``density``; presence also ``coverage`` and ``rate``).
        forecasts: presence, in a run that draws, at its final update and the first update a
            minute after each time bin ended: each HAR's series and FreMEn's fit of it
            (:class:`harstream.temporal.forecast.PlaceForecast`).
    """

    t_ns: int
    hars: list[Har]
    events: list[HarEvent]
    rows: IntArray
    status: npt.NDArray[np.str_]
    n_used: int
    n_valid: int
    heatmaps: dict[str, Heatmap] = field(default_factory=dict)
    track: IntArray | None = None
    forecasts: dict[int, Any] = field(default_factory=dict)  # HAR id -> PlaceForecast


def build_hars(xy: FloatArray, t_ns: IntArray, labels: IntArray) -> list[Har]:
    """One provisional HAR per cluster label >= 0 (id = label + 1), in label order."""
    out: list[Har] = []
    if len(labels) == 0 or labels.max() < 0:
        return out
    order = np.argsort(labels, kind="stable")
    sorted_labels = labels[order]
    first = np.searchsorted(sorted_labels, 0)
    bounds = np.flatnonzero(np.diff(sorted_labels[first:])) + 1 + first
    for idx in np.split(order[first:], bounds - first):
        poly = convex_hull(xy[idx])
        t = t_ns[idx]
        out.append(
            Har(
                id=int(labels[idx[0]]) + 1,
                polygon=poly,
                centroid=centroid(poly),
                area_m2=area(poly),
                n_positions=len(idx),
                first_seen_ns=int(t.min()),
                last_seen_ns=int(t.max()),
            )
        )
    return out


@dataclass
class HarTracker:
    """Keeps HAR ids stable across re-clusterings by matching overlaps.

    A new cluster continues the previous HAR that contains most of its positions (each previous
    HAR continues at most one cluster, greedily by overlap); clusters left over get fresh ids.
    """

    hars: list[Har] = field(default_factory=list)
    next_id: int = 1
    vanished: list[Har] = field(default_factory=list)  # may come back with their id
    label_ids: list[int] = field(default_factory=list)  # the last update's ids, by label

    def update(
        self,
        xy: FloatArray,
        t_ns: IntArray,
        labels: IntArray,
        now_ns: int,
        fresh: list[Har] | None = None,
    ) -> tuple[list[Har], list[HarEvent]]:
        """Match a new clustering (member points, their times, labels) to the previous HARs.

        ``fresh``: the provisional HARs of labels 0, 1, ... when they are built otherwise than
        as the convex hulls of their points (the presence method's regions of cells)."""
        if fresh is None:
            fresh = build_hars(xy, t_ns, labels)
        prev = self.hars
        # overlap[i, j]: positions of new cluster i inside previous HAR j
        overlap = np.zeros((len(fresh), len(prev)), dtype=np.int64)
        for j, old in enumerate(prev):
            inside = contains(old.polygon, xy) & (labels >= 0)
            counts = np.bincount(labels[inside], minlength=len(fresh))
            overlap[:, j] = counts[: len(fresh)]
        assigned: dict[int, int] = {}
        taken: set[int] = set()
        for flat in np.argsort(-overlap, axis=None, kind="stable").tolist():
            i, j = divmod(flat, max(len(prev), 1))
            if overlap[i, j] == 0:
                break
            if i in assigned or j in taken:
                continue
            assigned[i], taken = j, taken | {j}
        events: list[HarEvent] = []
        out: list[Har] = []
        for i, har in enumerate(fresh):
            if i in assigned:
                old = prev[assigned[i]]
                har = replace(
                    har, id=old.id, first_seen_ns=min(old.first_seen_ns, har.first_seen_ns)
                )
                change = (har.area_m2 - old.area_m2) / max(old.area_m2, 1e-9)
                if change > GROWTH:
                    events.append(HarEvent(now_ns, "grew", har.id))
                elif change < -GROWTH:
                    events.append(HarEvent(now_ns, "shrank", har.id))
            else:
                row = overlap[i]
                back = None if row.any() else self._returning(xy[labels == i])
                if back is not None:
                    har = replace(har, id=back.id, first_seen_ns=back.first_seen_ns)
                    events.append(HarEvent(now_ns, "reappeared", har.id))
                else:
                    har = replace(har, id=self.next_id)
                    self.next_id += 1
                    if row.any():
                        events.append(HarEvent(now_ns, "split", har.id, prev[int(row.argmax())].id))
                    else:
                        events.append(HarEvent(now_ns, "appeared", har.id))
            out.append(har)
        ids = {i: h.id for i, h in enumerate(out)}
        self.label_ids = [h.id for h in out]
        for j, old in enumerate(prev):
            if j in taken:
                continue
            col = overlap[:, j]
            if col.any():
                events.append(HarEvent(now_ns, "merged", old.id, ids[int(col.argmax())]))
            else:
                events.append(HarEvent(now_ns, "vanished", old.id))
                self.vanished.append(old)
        self.hars = sorted(out, key=lambda h: h.id)
        return self.hars, events

    def _returning(self, xy: FloatArray) -> Har | None:
        """The vanished HAR holding most of these positions (it comes back with its id)."""
        best, best_n = None, 0
        for k, old in enumerate(self.vanished):
            n = int(contains(old.polygon, xy).sum())
            if n > best_n:
                best, best_n = k, n
        return None if best is None else self.vanished.pop(best)
