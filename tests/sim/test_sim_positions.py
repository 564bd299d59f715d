"""The simulated office positions."""

from __future__ import annotations

import numpy as np

from harstream.geometry.polygon import contains
from harstream.sim.positions import simulate_positions


def test_deterministic_by_seed():
    a, b, c = simulate_positions(600, 4), simulate_positions(600, 4), simulate_positions(600, 5)
    assert np.array_equal(a.obs.xy, b.obs.xy) and np.array_equal(a.truth, b.truth)
    assert not np.array_equal(a.obs.xy[:10], c.obs.xy[:10])


def test_time_ordered_with_truth_and_regions():
    sim = simulate_positions(1800, 0)
    assert np.all(np.diff(sim.obs.t_ns) >= 0)
    assert 0.8 < sim.truth.mean() < 0.99
    kinds = [k for _, k, _ in sim.regions]
    assert kinds.count("har") == 7 and kinds.count("passing") == 1
    desk = sim.regions[0][2]
    assert contains(desk, sim.obs.xy).sum() > 50
    assert np.isfinite(sim.obs.robot_xy).all()
