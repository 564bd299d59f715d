"""The streaming thesis method's sigma=auto: LSCV on the first positions, chosen once."""

from __future__ import annotations

import numpy as np
import pytest

from harstream.density.bandwidth import lscv_sigma
from harstream.engine.regions import RegionParams
from harstream.engine.thesis import MIN_AUTO_SIGMA, ThesisStream


def _add(stream: ThesisStream, xy: np.ndarray, first_row: int) -> None:
    n = len(xy)
    rows = np.arange(first_row, first_row + n)
    stream.detect("positions", rows, rows * 100_000_000, xy, np.full(n, 0.1))


def test_sigma_auto_is_lscv_of_the_positions_so_far_and_is_kept():
    """A surviving mutant replaced the streaming LSCV by a constant: no test failed."""
    rng = np.random.default_rng(8)
    stream = ThesisStream(RegionParams(sigma="auto"))
    few = rng.normal([2.0, 1.0], 0.4, (MIN_AUTO_SIGMA - 1, 2))
    _add(stream, few, 0)
    stream.update(10**9)
    assert stream.grid is None  # too few positions to choose from
    more = np.vstack([rng.normal([2.0, 1.0], 0.4, (60, 2)), rng.normal([8.0, 3.0], 0.2, (60, 2))])
    _add(stream, more, len(few))
    stream.update(2 * 10**9)
    seen = np.vstack([few, more])
    assert stream.sigma == pytest.approx(lscv_sigma(seen), rel=1e-12)
    chosen = stream.sigma
    _add(stream, rng.normal([20.0, 20.0], 3.0, (200, 2)), len(seen))
    stream.update(3 * 10**9)
    assert stream.sigma == chosen  # chosen once: the grid's kernel does not change under it
