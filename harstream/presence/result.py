"""What the presence method hands on: a position's status, the final result and the cell table
positions are looked up in (:mod:`harstream.presence.model` makes them)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from harstream.clustering.hars import Har
from harstream.observation import FloatArray, IntArray, Observations
from harstream.presence.params import PresenceParams
from harstream.temporal.cells import CellBins

DWELL, TRANSIT, UNKNOWN = "dwell", "transit", "unknown"


@dataclass
class PresenceResult:
    """Everything the presence method found, one row per input position.

    Attributes:
        obs: the observations, in input order.
        status: (N,) ``dwell``, ``transit`` or the rejection reason.
        track: (N,) track id (-1 for rejected positions).
        rate: (N,) the rate at the position's cell (NaN where not observed or rejected).
        cluster: (N,) id of the HAR whose cells hold the position (-1: none).
        hars: the regions.
        params: the parameters asked for; sigma (m) the one used, sigma_note how it was chosen.
        observer: ``sensors`` (coverage from what was looked at) or ``fixed`` (position files
            without a robot: the data's extent observed for its whole span).
        totals: seconds observed (summed over cells' area, m2 s), dwell and transit
            person-seconds, grid tiles.
        seconds: wall time per stage.
        bins: observed and dwell seconds per cell per time bin (a place's series: see
            :mod:`harstream.temporal.cells`).
    """

    obs: Observations
    status: npt.NDArray[np.str_]
    track: IntArray
    rate: FloatArray
    cluster: IntArray
    hars: list[Har]
    params: PresenceParams
    sigma: float
    sigma_note: str
    observer: str
    totals: dict[str, float]
    seconds: dict[str, float] = field(default_factory=dict)
    bins: CellBins | None = None

    @property
    def kept(self) -> npt.NDArray[np.bool_]:
        """(N,) dwell positions inside a HAR."""
        return np.asarray((self.status == DWELL) & (self.cluster >= 0))


@dataclass(frozen=True)
class CellTable:
    """Cells (sorted keys), their rate and the HAR id holding each (-1: none)."""

    cell: float
    key: IntArray
    rate: FloatArray
    har: IntArray

    def lookup(self, xy: FloatArray) -> tuple[FloatArray, IntArray]:
        """(N,) rate at each point's cell (NaN: not observed) and its HAR id (-1: none)."""
        n = len(xy)
        rate = np.full(n, np.nan)
        har = np.full(n, -1, np.int64)
        finite = np.isfinite(xy).all(axis=1)
        if len(self.key) == 0 or not finite.any():
            return rate, har
        q = cell_key(np.floor(np.asarray(xy, np.float64)[finite] / self.cell).astype(np.int64))
        pos = np.minimum(np.searchsorted(self.key, q), len(self.key) - 1)
        hit = self.key[pos] == q
        idx = np.flatnonzero(finite)
        rate[idx[hit]] = self.rate[pos[hit]]
        har[idx[hit]] = self.har[pos[hit]]
        return rate, har

    def at_positions(
        self, xy: FloatArray, status: npt.NDArray[np.str_]
    ) -> tuple[FloatArray, IntArray]:
        """:meth:`lookup` for a positions table: rejected positions get NaN and -1."""
        rate, har = self.lookup(xy)
        ok = np.isin(status, (DWELL, TRANSIT, UNKNOWN))
        rate[~ok], har[~ok] = np.nan, -1
        return rate, har


def cell_key(ij: IntArray) -> IntArray:
    """One int64 per cell index pair, for sorting and lookup."""
    return np.asarray((ij[:, 0] << 32) + ij[:, 1], np.int64)
