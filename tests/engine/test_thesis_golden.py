"""``--method thesis`` gives what harstream gave before the presence method existed.

``thesis_golden.npz`` holds every position's time, place, status, density and cluster, every
HAR (id, positions, first/last seen, area, outline) and every HAR event, computed by the commit
before the presence method (a8eb6dd) on these same inputs, by this module run as a script at
that commit (``python -m tests.engine.test_thesis_golden OUT.npz``). Discrete results must be
equal; floating-point ones equal to 1e-9 (relative), since numpy and scipy releases may change
the last bits of a sum (at a8eb6dd and at the commit that added this file, in one environment,
every array was bit-identical). Exceptions: ``office_laser_bag``'s arrays were written again
at issue 27, when the default leg model became one model (real+sim) instead of a choice made
on the first legs (which scored the first scans with the real-scan model), and again with
``sim_office_60s_seed2``'s when that model was retrained on random floors too, and both again
at issue 28, when two leg-like segments side by side became legs in the world-frame tracker
(``perception/legs.py: leg_mask``): different legs in, the same thesis method (the other three
cases, untouched, still hold it to a8eb6dd).
"""

from __future__ import annotations

import inspect
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from harstream.engine.config import RunConfig
from harstream.engine.regions import RegionParams, find_regions
from harstream.engine.stream import Engine
from harstream.sim.positions import simulate_positions
from harstream.sim.recording import simulate_recording
from tests.engine import office_bag

GOLDEN = Path(__file__).parent / "thesis_golden.npz"
P = RegionParams(sigma=0.5, theta=0.4, eps=1.4, min_pts=3)
EXACT = ("t_ns", "status", "cluster", "har_int", "events")
CLOSE = ("xy", "density", "sigma", "peak", "har_area", "har_polygon")


def dump(r: Any, events: Any = ()) -> dict[str, np.ndarray]:
    """Everything the thesis method decided, as arrays."""
    hars = r.hars
    return {
        "t_ns": np.asarray(r.obs.t_ns),
        "xy": np.asarray(r.obs.xy),
        "status": np.array(r.status.tolist()),
        "density": np.asarray(r.density),
        "cluster": np.asarray(r.cluster),
        "sigma": np.float64(r.sigma),
        "peak": np.float64(r.peak),
        "har_int": np.array(
            [(h.id, h.n_positions, h.first_seen_ns, h.last_seen_ns) for h in hars], np.int64
        ).reshape(-1, 4),
        "har_area": np.array([h.area_m2 for h in hars]),
        "har_polygon": (
            np.vstack([np.c_[np.full(len(h.polygon), h.id), h.polygon] for h in hars])
            if hars
            else np.zeros((0, 3))
        ),
        "events": np.array([repr((e.t_ns, e.kind, e.har_id, e.other)) for e in events]),
    }


def _engine(path: Path) -> dict[str, np.ndarray]:
    kw: dict[str, Any] = {"regions": P}
    if "method" in inspect.signature(RunConfig).parameters:  # not at a8eb6dd
        kw["method"] = "thesis"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = Engine(RunConfig(**kw)).run([path])
    return dump(res.regions, res.events)


def cases(tmp: Path) -> dict[str, Any]:
    """The golden cases: name -> a function computing its arrays."""
    return {
        "office_positions_bag": lambda: _engine(
            office_bag.write(tmp / "positions.bag", duration=240.0, sensor="positions")
        ),
        "office_laser_bag": lambda: _engine(
            office_bag.write(tmp / "laser.bag", duration=120.0, sensor="laser")
        ),
        "sim_office_60s_seed2": lambda: _engine(
            simulate_recording(tmp / "sim.bag", "bag", 60.0, seed=2).path
        ),
        "sim_positions_600s": lambda: dump(find_regions(simulate_positions(600.0, seed=0).obs, P)),
        "sim_positions_600s_auto": lambda: dump(
            find_regions(simulate_positions(600.0, seed=0).obs, RegionParams(sigma="auto"))
        ),
    }


@pytest.mark.parametrize(
    "name",
    [
        "office_positions_bag",
        "office_laser_bag",
        "sim_office_60s_seed2",
        "sim_positions_600s",
        "sim_positions_600s_auto",
    ],
)
def test_thesis_method_unchanged(tmp_path, name):
    got = cases(tmp_path)[name]()
    with np.load(GOLDEN, allow_pickle=False) as z:
        want = {k.split("/", 1)[1]: z[k] for k in z.files if k.startswith(name + "/")}
    assert set(want) == set(EXACT + CLOSE)
    for key in EXACT:
        assert np.array_equal(got[key], want[key]), key
    for key in CLOSE:
        np.testing.assert_allclose(got[key], want[key], rtol=1e-9, atol=1e-12, err_msg=key)
    assert len(want["t_ns"]) > 300 and len(want["har_int"]) >= 1  # the cases are not empty


if __name__ == "__main__":  # write the golden file with the code on the path
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        arrays = {f"{k}/{f}": v for k, run in cases(Path(d)).items() for f, v in run().items()}
    np.savez_compressed(sys.argv[1], **arrays)
