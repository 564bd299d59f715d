"""State files (.npz with JSON metadata, never a pickle) and their decay."""

from __future__ import annotations

import json

import numpy as np
import pytest

from harstream.density.state import decay_factor, load_state, save_state
from harstream.errors import DensityError


def test_a_state_round_trips_with_its_metadata(tmp_path):
    path = tmp_path / "s.npz"
    save_state(path, "harstream.grid/1", {"sigma": 0.5}, a=np.arange(3), b=np.ones((2, 2)))
    meta, (a, b) = load_state(path, "harstream.grid/1", "grid", ("a", "b"))
    assert meta == {"format": "harstream.grid/1", "sigma": 0.5}
    assert a.tolist() == [0, 1, 2] and b.shape == (2, 2)


def test_another_format_is_named_in_one_line(tmp_path):
    path = tmp_path / "s.npz"
    save_state(path, "harstream.presence/1", {})
    with pytest.raises(DensityError, match=r"unknown grid format 'harstream.presence/1'$"):
        load_state(path, "harstream.grid/1", "grid", ())
    np.savez(path, meta=np.array(json.dumps([1, 2])))  # metadata that is no table
    with pytest.raises(DensityError, match=r"unknown grid format None$"):
        load_state(path, "harstream.grid/1", "grid", ())


def test_a_pickle_in_a_state_file_is_never_loaded(tmp_path):
    path = tmp_path / "s.npz"
    np.savez(path, meta=np.array(json.dumps({"format": "f"})), a=np.array([{"x": 1}], object))
    with pytest.raises(DensityError, match="not a harstream grid"):
        load_state(path, "f", "grid", ("a",))


def test_decay_halves_per_half_life():
    assert decay_factor(10, 0, 10) == 0.5 and decay_factor(30, 10, 10) == 0.25
    assert decay_factor(None, 0, 10) == decay_factor(10, None, 10) == decay_factor(10, 0, None) == 1
