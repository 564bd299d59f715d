"""Shared fixtures: the real data in ../shared/data (skipped with a reason when absent)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
# make mutation runs the tests from a copy of the checkout (mutants/): it says where the data is
SHARED = Path(os.environ.get("HARSTREAM_SHARED_DATA", ROOT.parent / "shared" / "data"))
POSITIONS = SHARED / "positions"


def shared(relative: str) -> Path:
    """A file under ../shared/data, or skip the test saying what is missing."""
    path = SHARED / relative
    if not path.exists():
        pytest.skip(f"needs ../shared/data/{relative} (real data, not in this checkout)")
    return path


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


def office_like(rng: np.random.Generator, n: int) -> np.ndarray:
    """Clusters of people (desks) plus a sparse background, metres."""
    centres = rng.uniform(0, 20, (6, 2))
    k = int(0.8 * n)
    clustered = centres[rng.integers(0, 6, k)] + rng.normal(0, 0.4, (k, 2))
    return np.concatenate([clustered, rng.uniform(0, 20, (n - k, 2))])


# Recordings made once per test session (per xdist worker): a fixture that writes next to one
# of these writes in a tmp folder of its own, never beside the recording.


@pytest.fixture(scope="session")
def office_75s(tmp_path_factory):
    """The simulated office, 75 s, seed 2, laser + camera (the SimResult)."""
    from harstream.sim.recording import simulate_recording

    return simulate_recording(tmp_path_factory.mktemp("office75") / "office.bag", "bag", 75.0, 2)


@pytest.fixture(scope="session")
def office_75s_run(office_75s, tmp_path_factory):
    """``harstream run`` of ``office_75s`` with the defaults but a HAR update every 20 s:
    its outputs by name (rrd, hars, positions, summary) and what it printed."""
    from tests.engine.test_stream import run_cli

    tmp = tmp_path_factory.mktemp("office75run")
    return run_cli(tmp, office_75s.path, "--recluster-every", "20")


@pytest.fixture(scope="session")
def short_sim(tmp_path_factory):
    """20 s of the simulated office with every sensor (laser, RGB-D camera, people positions)
    and its truth file: a recording for the options of every command."""
    from harstream.sim.recording import simulate_recording

    return simulate_recording(
        tmp_path_factory.mktemp("short") / "short.bag",
        "bag",
        20.0,
        3,
        sensors=("laser", "camera", "people"),
    )


@pytest.fixture(scope="session")
def positions_bag(tmp_path_factory):
    """30 s of an independent office recording (rosbags' own writer) with people as
    PositionMeasurementArray, TF and a map."""
    from tests.engine import office_bag

    return office_bag.write(tmp_path_factory.mktemp("positions") / "office.bag", duration=30.0)


@pytest.fixture(scope="session")
def free_map(tmp_path_factory):
    """A map_server map, all free, 40 x 30 m from (-5, -5): MAP.yaml."""
    import cv2

    folder = tmp_path_factory.mktemp("map")
    cv2.imwrite(str(folder / "map.pgm"), np.full((300, 400), 254, np.uint8))
    (folder / "map.yaml").write_text(
        "image: map.pgm\nresolution: 0.1\norigin: [-5.0, -5.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    return folder / "map.yaml"
