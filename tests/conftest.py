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
