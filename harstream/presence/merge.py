"""The presence grids of many runs as one: ``harstream batch``.

Each recording is an independent robot run: its own tracks, dwell decisions and grids. What the
regions need from a run is only its grids (seconds observed and looked, dwell and transit
person-seconds, dwell counts, first and last dwell per cell), a few counters and, for
``sigma=auto``, the thinned dwell positions LSCV chooses from. The grids merge by addition
(first / last by min / max), so the regions of a fleet are found once, from the sum, exactly as
if one model had seen every run; a fixed merge order (the inputs' order) makes the sums, hence
the HARs, the same whatever the number of workers.

>>> from harstream.presence.params import PresenceParams
>>> a, b = PresenceModel(PresenceParams()), PresenceModel(PresenceParams())
>>> a.dwell.add_points(np.array([[1.0, 1.0]]), np.array([2.0]))
>>> b.dwell.add_points(np.array([[1.0, 1.0]]), np.array([3.0]))
>>> merged([part_of(a), part_of(b)], PresenceParams()).dwell.total()
5.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harstream.errors import ParameterError
from harstream.observation import FloatArray
from harstream.presence.model import PresenceModel
from harstream.presence.params import PresenceParams
from harstream.presence.tiles import TileGrid
from harstream.temporal.cells import CellBins

GRIDS = ("dwell", "transit", "count", "first", "last")  # besides the coverage's


@dataclass
class Part:
    """What one run contributes to the merged regions."""

    grids: dict[str, TileGrid]  # GRIDS, "coverage" and "looked" (the coverage's total)
    bins: CellBins  # observed and dwell seconds per cell per time bin
    n_valid: int
    n_dwell: int
    sources: set[str]
    observer: str
    thinned: FloatArray  # (M, 2) dwell positions, one per track per tau_s (sigma=auto)
    sigma: float  # the run's own sigma (NaN: auto and not chosen)


def part_of(model: PresenceModel) -> Part:
    """A run's share (copies nothing: the model is done with)."""
    grids = {name: getattr(model, name) for name in GRIDS}
    grids["coverage"] = model.coverage.grid
    grids["looked"] = model.coverage.looked
    return Part(
        grids,
        model.bins,
        model._n_valid,
        model._n_dwell,
        set(model.sources),
        model.observer,
        np.asarray(model._thin_xy, np.float64).reshape(-1, 2),
        model.sigma,
    )


def merged(parts: list[Part], params: PresenceParams) -> PresenceModel:
    """A model holding the sum of the parts' grids (in the parts' order), ready for its one
    ``update(t, final=True)``: the regions of all of them."""
    if not parts:
        raise ParameterError("nothing to merge: no run gave any grid")
    model = PresenceModel(params)
    for name in (*GRIDS, "coverage", "looked"):
        total = parts[0].grids[name]
        for p in parts[1:]:
            total = total.merge(p.grids[name])
        if name == "coverage":
            model.coverage.grid = total
        elif name == "looked":
            model.coverage.looked = total
        else:
            setattr(model, name, total)
    bins = parts[0].bins
    for p in parts[1:]:
        bins = bins.merge(p.bins)
    model.bins = model.coverage.bins = bins
    model._n_valid = sum(p.n_valid for p in parts)
    model._n_dwell = sum(p.n_dwell for p in parts)
    model.sources = set().union(*(p.sources for p in parts))
    model.observer = "fixed" if all(p.observer == "fixed" for p in parts) else "sensors"
    if params.sigma == "auto":  # LSCV once, on every run's thinned dwell positions
        model._thin_xy = [(x, y) for x, y in np.vstack([p.thinned for p in parts]).tolist()]
        model.sigma = math.nan
    return model
