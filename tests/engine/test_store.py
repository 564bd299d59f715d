"""The position store: spilled rows read back exactly; memory bounded by ``keep``."""

from __future__ import annotations

import numpy as np
import pytest

from harstream.engine.store import STATUS_CODE, PositionStore
from harstream.observation import Observations


def _batch(rng: np.random.Generator, t0: int, k: int) -> Observations:
    return Observations(
        t0 + np.arange(k, dtype=np.int64),
        rng.normal(size=(k, 2)),
        np.array(["positions"] * k),
        rng.normal(size=(k, 2)),
        rng.random(k),
    )


def _fill(store: PositionStore, seed: int) -> int:
    """Batches of positions, some rejected, each decided a few batches later (as the presence
    method does), spilling up to what is decided; the most rows ever in memory."""
    rng = np.random.default_rng(seed)
    undecided: list[np.ndarray] = []
    most = 0
    for b in range(60):
        k = int(rng.integers(1, 40))
        status = np.where(rng.random(k) < 0.2, STATUS_CODE["outside_map"], 0).astype(np.int8)
        first = store.n
        store.append(_batch(rng, 1000 * b, k), 2, status)
        undecided.append(first + np.flatnonzero(status == 0))
        if len(undecided) > 3:
            rows = undecided.pop(0)
            names = np.where(rng.random(len(rows)) < 0.5, "dwell", "transit")
            store.decide(rows, names, rows % 7)
            store.spill_upto(store.decided_upto(store.base))
        most = max(most, store.n - store.base)
    return most


@pytest.mark.parametrize("seed", [0, 1])
def test_spilled_rows_read_back_as_if_kept(seed):
    plain, spilled = PositionStore(capacity=8), PositionStore(capacity=8, spill=True, keep=20)
    _fill(plain, seed)
    most = _fill(spilled, seed)
    assert spilled.base > 0  # rows did go to disk
    assert most <= 2 * 20 + 4 * 40  # bounded by keep and the undecided rows, not by history
    a, b = plain.observations(), spilled.observations()
    for name in ("t_ns", "xy", "source", "robot_xy", "score"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    np.testing.assert_array_equal(plain.names(), spilled.names())
    np.testing.assert_array_equal(plain.tracks(), spilled.tracks())
    spilled.close()


def test_a_decision_for_a_spilled_row_is_a_bug():
    store = PositionStore(capacity=8, spill=True, keep=1)
    rng = np.random.default_rng(0)
    store.append(_batch(rng, 0, 10), 2, np.zeros(10, np.int8))
    store.decide(np.arange(10), np.array(["dwell"] * 10))
    store.spill_upto(10)
    assert store.base == 10
    with pytest.raises(AssertionError):
        store.decide(np.array([3]), np.array(["transit"]))
