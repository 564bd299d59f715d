"""A run's state as data: written and read back whole (shared objects shared, live parts given
again), nothing outside harstream looked up on reading; an engine given the state saved at any
checkpoint of a pass, and the messages after it, ends exactly as the pass did."""

from __future__ import annotations

import dataclasses
import io
import json
import math
from collections import deque
from pathlib import Path

import numpy as np
import pytest

from harstream.engine import checkpoint as ck
from harstream.engine.config import build_config
from harstream.engine.store import STATUS_CODE, PositionStore
from harstream.engine.stream import Engine
from harstream.geometry.occupancy import OccupancyMap
from harstream.sim.recording import simulate_recording
from harstream.sources.recording import Recording


def test_a_graph_of_every_kind_comes_back_equal_and_shared():
    grid = OccupancyMap(np.zeros((3, 4), np.int8), 0.05, (1.0, 2.0, 0.5))
    arr = np.arange(6.0).reshape(2, 3)
    rec = np.zeros(2, [("t", "<i8"), ("xy", "<f8", (2,))])
    rec["t"] = [5, 7]
    doc = {
        "a": [arr, arr],
        3: deque([(1, "x"), None], maxlen=5),
        (1, 2): {frozenset({1, 2}), 3},
        "floats": [math.inf, -math.inf, 1.5, np.float32(2.5), np.int64(-4)],
        "nan": math.nan,
        "types": [np.float64, np.dtype("<i4"), rec.dtype],
        "rec": rec,
        "raw": b"\x00\xffabc",
        "path": Path("/tmp/x.bag"),
        "map": grid,
        "again": grid,
    }
    back = ck.loads(ck.dumps(doc))
    assert back["a"][0] is back["a"][1] and np.array_equal(back["a"][0], arr)
    assert back[3] == deque([(1, "x"), None]) and back[3].maxlen == 5
    assert back[(1, 2)] == {frozenset({1, 2}), 3}
    assert back["floats"][:3] == [math.inf, -math.inf, 1.5] and math.isnan(back["nan"])
    assert back["floats"][3] == np.float32(2.5) and back["floats"][3].dtype == np.float32
    assert back["types"] == [np.float64, np.dtype("<i4"), rec.dtype]
    assert np.array_equal(back["rec"], rec) and back["rec"].dtype == rec.dtype
    assert back["raw"] == b"\x00\xffabc" and back["path"] == Path("/tmp/x.bag")
    assert back["map"] is back["again"] and isinstance(back["map"], OccupancyMap)
    assert np.array_equal(back["map"].data, grid.data) and back["map"].origin == grid.origin


def test_what_is_not_data_is_refused_by_name_and_nothing_foreign_is_looked_up():
    with pytest.raises(ck.CheckpointError, match=r"state\['x'\]\[1\]: a fractions.Fraction"):
        from fractions import Fraction

        ck.dumps({"x": [1, Fraction(1, 3)]})
    with pytest.raises(ck.CheckpointError, match="cannot be written as data"):
        ck.dumps({"f": print})  # a live part not named among the externals
    good = ck.dumps({"map": OccupancyMap(np.zeros((1, 1), np.int8), 1.0, (0, 0, 0))})
    with np.load(io.BytesIO(good)) as z:
        arrays = {k: z[k] for k in z.files}
    tree = json.loads(arrays["tree"].tobytes())
    tree["dict"][0][1]["obj"] = "os:system"  # a doctored state naming a function elsewhere
    arrays["tree"] = np.frombuffer(json.dumps(tree).encode(), np.uint8)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    with pytest.raises(ck.CheckpointError, match="it names os:system"):
        ck.loads(buf.getvalue())
    with pytest.raises(ck.CheckpointError, match="not a harstream state"):
        ck.loads(b"PK\x03\x04 not a zip at all")
    with pytest.raises(ck.CheckpointError, match="needs 'sink'"):
        ck.loads(ck.dumps({"s": print}, {"sink": print}))


def test_a_store_saved_cuts_off_what_was_spilled_after_it(tmp_path):
    from harstream.observation import Observations

    store = PositionStore(spill=True, keep=4, path=tmp_path / "rows.bin")
    rng = np.random.default_rng(1)
    saved = None
    for b in range(12):
        k = 5
        obs = Observations(
            np.arange(k, dtype=np.int64) + 10 * b,
            rng.normal(size=(k, 2)),
            np.array(["laser"] * k),
            rng.normal(size=(k, 2)),
            rng.random(k),
        )
        first = store.n
        store.append(obs, 1, np.zeros(k, np.int8))
        store.decide(first + np.arange(k), np.array(["dwell"] * k), np.arange(k))
        store.spill_upto(store.n)
        if b == 5:
            saved = ck.dumps(store)
            expect = [c.copy() for c in store._all("t_ns", "xy", "decision", "track")]
    assert saved is not None and store.base > 0
    back = ck.loads(saved)
    assert back.base < store.base and back.n < store.n  # the later rows are not its own
    for got, want in zip(back._all("t_ns", "xy", "decision", "track"), expect, strict=True):
        assert np.array_equal(got, want)
    size = (tmp_path / "rows.bin").stat().st_size
    assert size == back.base * 59  # 59 bytes a row: the rest cut off
    assert set(back.names().tolist()) == {"dwell"} and STATUS_CODE["dwell"] > 0


@pytest.fixture(scope="module")
def office(tmp_path_factory):
    """Two minutes of the office with every sensor."""
    tmp = tmp_path_factory.mktemp("ckpt")
    return simulate_recording(
        tmp / "office.bag", "bag", 120.0, 3, sensors=("laser", "camera", "people")
    ).path


class _Counting:
    """A recording's messages, counted as given (the place a watch saves), after ``skip``."""

    def __init__(self, rec, skip=0):
        self.rec, self.skip, self.given = rec, skip, 0
        self.topics, self.start_ns, self.end_ns = rec.topics, rec.start_ns, rec.end_ns

    def messages(self, topics):
        for i, m in enumerate(self.rec.messages(topics)):
            if i >= self.skip:
                self.given = i + 1
                yield m


def _outcome(r):
    hars = [(h.id, h.area_m2, h.n_positions, tuple(h.centroid)) for h in r.regions.hars]
    events = [(e.t_ns, e.kind, e.har_id, e.other) for e in r.events]
    stats = dataclasses.asdict(r.stats)
    stats.pop("seconds")
    return hars, events, stats, r.regions.status.tolist(), r.regions.obs.xy.tolist()


@pytest.mark.parametrize(
    "sources", [["positions"], ["laser", "camera"]], ids=["positions", "laser+camera"]
)
def test_a_pass_resumed_from_any_checkpoint_ends_as_the_whole_pass(office, tmp_path, sources):
    cfg = build_config({"sources": sources, "recluster_every": 10.0})
    saved: list[tuple[int, bytes]] = []
    source: list[_Counting] = []

    def save(engine, at_end):
        saved.append((source[0].given, ck.dumps(engine.state(), engine.externals())))

    spill = tmp_path / "positions.bin"
    engine = Engine(cfg, checkpoint=save, spill_to=spill)
    engine.store.keep = 16  # spill early: the resumed stores cut the file back
    with Recording([office]) as rec:
        source.append(_Counting(rec))
        whole = _outcome(engine.run_source(source[0]))
    assert len(saved) >= 5 and engine.store.base > 0
    assert whole[0], "the pass should find HARs"
    for given, data in [saved[1], saved[len(saved) // 2], saved[-1]]:
        again = Engine(cfg, spill_to=spill)
        state = ck.loads(data, again.externals())
        with Recording([office]) as rec:
            got = _outcome(again.run_source(_Counting(rec, given), resume=state))
        assert got == whole, f"resumed after {given} messages"


def test_a_state_folder_moved_is_read_back_from_where_it_is_now(office, tmp_path):
    """The position file a state names is the one the engine reading it is given."""
    import shutil

    cfg = build_config({"sources": ["positions"], "recluster_every": 10.0})
    saved: list[tuple[int, bytes]] = []
    source: list[_Counting] = []
    old = tmp_path / "old"
    old.mkdir()
    engine = Engine(
        cfg,
        checkpoint=lambda e, _: saved.append((source[0].given, ck.dumps(e.state(), e.externals()))),
        spill_to=old / "positions.bin",
    )
    engine.store.keep = 16
    with Recording([office]) as rec:
        source.append(_Counting(rec))
        whole = _outcome(engine.run_source(source[0]))
    given, data = saved[len(saved) // 2]
    shutil.move(old, tmp_path / "new")
    again = Engine(cfg, spill_to=tmp_path / "new" / "positions.bin")
    state = ck.loads(data, again.externals())
    assert state["store"].base > 0 and state["store"].path == tmp_path / "new" / "positions.bin"
    with Recording([office]) as rec:
        assert _outcome(again.run_source(_Counting(rec, given), resume=state)) == whole
