"""A place's time series: dwell person-seconds and observed seconds per bin of wall-clock time.

Bins are ``bin_ns`` long and aligned on the Unix epoch (bin i covers [i·bin_ns, (i + 1)·bin_ns)
of UTC time), so the series of one place from two recordings, or two parts of a watch, add bin by
bin (:meth:`BinSeries.merge`: the same as one series fed both). A bin nobody watched has observed
0 and is *missing*, not empty: :meth:`BinSeries.states` leaves it out. The series is dense between
the first and the last bin it was given (15-minute bins: 35,000 a year, 0.6 MB per place).

>>> s = BinSeries(bin_ns=900 * NS)
>>> s.add(np.array([0, 100, 1000]) * NS, dwell_s=[5.0, 5.0, 0.0], observed_s=[10.0, 10.0, 60.0])
>>> s.first, s.dwell_s.tolist(), s.observed_s.tolist()
(0, [10.0, 0.0], [20.0, 60.0])
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from harstream.errors import ParameterError
from harstream.observation import FloatArray, IntArray

NS = 1_000_000_000
BIN_NS = 15 * 60 * NS  # 15 minutes


@dataclass
class BinSeries:
    """Dwell and observed seconds of bins ``first`` .. ``first + len(dwell_s) - 1``."""

    bin_ns: int = BIN_NS
    first: int = 0
    dwell_s: FloatArray = field(default_factory=lambda: np.zeros(0))
    observed_s: FloatArray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        if not (isinstance(self.bin_ns, int) and self.bin_ns > 0):
            raise ParameterError(f"bin_ns must be an integer > 0, got {self.bin_ns!r}")

    @property
    def starts_ns(self) -> IntArray:
        """(B,) UTC ns at which each bin held starts."""
        return (self.first + np.arange(len(self.dwell_s), dtype=np.int64)) * self.bin_ns

    def add(
        self,
        t_ns: IntArray,
        dwell_s: npt.ArrayLike = 0.0,
        observed_s: npt.ArrayLike = 0.0,
    ) -> None:
        """Add seconds at UTC ns ``t_ns`` (each to the bin it falls in)."""
        t = np.asarray(t_ns, np.int64).reshape(-1)
        if len(t) == 0:
            return
        d = np.broadcast_to(np.asarray(dwell_s, np.float64), t.shape)
        o = np.broadcast_to(np.asarray(observed_s, np.float64), t.shape)
        b = t // self.bin_ns
        self._cover(int(b.min()), int(b.max()))
        np.add.at(self.dwell_s, b - self.first, d)
        np.add.at(self.observed_s, b - self.first, o)

    def merge(self, other: BinSeries) -> BinSeries:
        """The sum of two series of one bin size (neither is changed)."""
        if other.bin_ns != self.bin_ns:
            raise ParameterError(f"bins differ: {self.bin_ns} ns and {other.bin_ns} ns")
        out = BinSeries(self.bin_ns, self.first, self.dwell_s.copy(), self.observed_s.copy())
        if len(other.dwell_s):
            out._cover(other.first, other.first + len(other.dwell_s) - 1)
            at = slice(other.first - out.first, other.first - out.first + len(other.dwell_s))
            out.dwell_s[at] += other.dwell_s
            out.observed_s[at] += other.observed_s
        return out

    def rebin(self, bin_ns: int) -> BinSeries:
        """The same seconds in bins of ``bin_ns`` (a whole multiple of this series' bins)."""
        if bin_ns == self.bin_ns:
            return self
        if not (isinstance(bin_ns, int) and bin_ns > 0 and bin_ns % self.bin_ns == 0):
            raise ParameterError(
                f"bins of {bin_ns / NS:g} s are not a whole number of {self.bin_ns / NS:g} s bins"
            )
        out = BinSeries(bin_ns)
        out.add(self.starts_ns, self.dwell_s, self.observed_s)
        return out

    def states(
        self, min_observed_s: float = 0.0
    ) -> tuple[IntArray, FloatArray, FloatArray, FloatArray]:
        """The observed bins (observed over ``min_observed_s``): their middles (UTC ns), whether
        someone dwelt there while watched (0/1), the watched share of the bin (a model's
        weight) and the rate (dwell / observed person-s per s)."""
        seen = self.observed_s > min_observed_s
        mid = self.starts_ns[seen] + self.bin_ns // 2
        obs = self.observed_s[seen]
        occupied = (self.dwell_s[seen] > 0).astype(np.float64)
        share = np.minimum(obs / (self.bin_ns / NS), 1.0)
        return mid, occupied, share, self.dwell_s[seen] / obs

    def _cover(self, lo: int, hi: int) -> None:
        """Grow the dense arrays to hold bins lo .. hi."""
        if not len(self.dwell_s):
            self.first = lo
            self.dwell_s, self.observed_s = np.zeros(hi - lo + 1), np.zeros(hi - lo + 1)
            return
        last = self.first + len(self.dwell_s) - 1
        new_first, new_last = min(self.first, lo), max(last, hi)
        if (new_first, new_last) == (self.first, last):
            return
        pad = (self.first - new_first, new_last - last)
        self.dwell_s = np.pad(self.dwell_s, pad)
        self.observed_s = np.pad(self.observed_s, pad)
        self.first = new_first
