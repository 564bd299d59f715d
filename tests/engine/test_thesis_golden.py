"""``--method thesis`` is bit-identical to harstream before the presence method existed.

``thesis_golden.json`` holds SHA-256 digests of every position's time, place, status, density
and cluster, of every HAR and of every HAR event, computed by the commit before the presence
method (a8eb6dd) on these same inputs; the simulated bag's own digest shows the simulator did
not change under it either.
"""

from __future__ import annotations

import hashlib
import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from harstream.engine.config import RunConfig
from harstream.engine.regions import RegionParams, RegionsResult, find_regions
from harstream.engine.stream import Engine
from harstream.sim.positions import simulate_positions
from harstream.sim.recording import simulate_recording
from tests.engine import office_bag

GOLDEN = json.loads((Path(__file__).parent / "thesis_golden.json").read_text())
P = RegionParams(sigma=0.5, theta=0.4, eps=1.4, min_pts=3)


def digest(r: RegionsResult, events=()) -> dict:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(r.obs.t_ns).tobytes())
    h.update(np.ascontiguousarray(r.obs.xy).tobytes())
    h.update("|".join(r.status.tolist()).encode())
    h.update(np.ascontiguousarray(r.density).tobytes())
    h.update(np.ascontiguousarray(r.cluster).tobytes())
    for har in r.hars:
        h.update(
            repr(
                (
                    har.id,
                    har.n_positions,
                    har.first_seen_ns,
                    har.last_seen_ns,
                    round(har.area_m2, 12),
                )
            ).encode()
        )
        h.update(np.ascontiguousarray(har.polygon).tobytes())
    for e in events:
        h.update(repr((e.t_ns, e.kind, e.har_id, e.other)).encode())
    return {
        "sha256": h.hexdigest(),
        "n": len(r.obs),
        "hars": len(r.hars),
        "kept": int((r.status == "kept").sum()),
        "sigma": r.sigma,
        "peak": r.peak,
    }


def _engine(path: Path) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = Engine(RunConfig(method="thesis", regions=P)).run([path])
    assert isinstance(res.regions, RegionsResult)
    return digest(res.regions, res.events)


@pytest.mark.parametrize(
    ("name", "sensor", "duration"),
    [("office_positions_bag", "positions", 240.0), ("office_laser_bag", "laser", 120.0)],
)
def test_independent_office(tmp_path, name, sensor, duration):
    bag = office_bag.write(tmp_path / "office.bag", duration=duration, sensor=sensor)
    assert _engine(bag) == GOLDEN[name]


def test_simulated_office_and_its_bag(tmp_path):
    sim = simulate_recording(tmp_path / "sim.bag", "bag", 60.0, seed=2)
    assert hashlib.sha256(sim.path.read_bytes()).hexdigest() == GOLDEN["sim_bag_sha256"]
    assert _engine(sim.path) == GOLDEN["sim_office_60s_seed2"]


def test_batch_regions_with_given_and_auto_sigma():
    sp = simulate_positions(600.0, seed=0)
    assert digest(find_regions(sp.obs, P)) == GOLDEN["sim_positions_600s"]
    assert (
        digest(find_regions(sp.obs, RegionParams(sigma="auto")))
        == GOLDEN["sim_positions_600s_auto"]
    )
