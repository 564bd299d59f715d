"""Random floors: valid geometry, deterministic by seed, people and patrol on them, the truth."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from harstream.geometry.polygon import contains
from harstream.sim.activity import simulate_activity
from harstream.sim.layout import MIN_SEAT_GAP, random_layout
from harstream.sim.recording import PEOPLE_TOPIC, simulate_recording
from harstream.sim.truth import layout_places, place_truth
from harstream.sim.world import SITTING


@pytest.mark.parametrize("seed", range(12))
def test_floors_are_sound(seed):
    lay = random_layout(seed)
    assert [r.kind for r in lay.rooms].count("kitchen") == 1
    seats = [d.seat for d in lay.desks] + list(lay.kitchen_seats)
    seats += [lay.counter] if lay.counter else []
    for k, d in enumerate(lay.desks):
        room = lay.room_of(d.seat)
        assert room is not None and room.name == d.room and room.kind == "office"
        others = [s for s in seats if s != d.seat]
        assert min(math.dist(d.seat, s) for s in others) >= MIN_SEAT_GAP - 1e-9, k
    occ = lay.occupancy()
    assert occ.lookup(np.array([[r.door_x, r.inner_y] for r in lay.rooms])).max() == 0  # free
    assert occ.lookup(np.array([[lay.width / 2, lay.corridor_y]]))[0] == 0
    places = layout_places(lay)
    assert places[-1].kind == "passing" and all(p.kind == "har" for p in places[:-1])


def test_the_corridor_groups_are_marked_where_they_stood():
    from harstream.sim.recording import simulate_floor
    from harstream.sim.world import STANDING

    floor = simulate_floor("random", 1200.0, 1, regime="heavy-traffic")
    groups = [p for p in floor.places if p.kind == "gathering"]
    members = [p for p in floor.world.people if p.kind == "group"]
    assert groups and len(members) >= 2 * len(groups)
    assert floor.places[-1].kind == "passing"  # the corridor after them: a HAR there is theirs
    for p in members:  # everyone who stood in a group stood inside a marked gathering
        at = p.xy[p.state == STANDING]
        assert any(contains(g.polygon, at).all() for g in groups)


def test_deterministic_by_seed_and_different_between_seeds():
    a, b, c = random_layout(3), random_layout(3), random_layout(4)
    assert np.array_equal(a.office.walls, b.office.walls) and a.desks == b.desks
    assert a.desks != c.desks


def test_people_sit_at_their_desks_and_the_robot_visits_rooms():
    lay = random_layout(5)
    world = simulate_activity(lay, 900.0, 5, traffic="heavy")
    workers = [p for p in world.people if p.kind == "worker"]
    assert len(workers) == len(lay.desks)
    for p, desk in zip(workers, lay.desks, strict=True):
        sitting = p.state == SITTING
        if sitting.any():
            d = np.hypot(*(p.xy[sitting] - desk.seat).T)
            assert np.mean(d < 0.1) > 0.5  # mostly at their own seat
    assert sum(p.kind == "passer" for p in world.people) > 900 / 5 / 2  # heavy: every ~5 s
    inside = [lay.room_of(tuple(xy)) is not None for xy in world.robot[::100, :2]]
    assert 0.2 < np.mean(inside) < 0.95  # in rooms and in the corridor
    truth = place_truth(world, lay.office, layout_places(lay))
    assert any(t.get("must_find") for t in truth)
    for t in truth:
        if t["kind"] == "har":
            assert 0.0 <= t["true_rate"] <= 1.0 and t["occupied_s"] <= t["observed_s"]


def test_random_recording_with_people_topic(tmp_path):
    sim = simulate_recording(
        tmp_path / "w.bag", "bag", 60.0, 2, layout="random", sensors=("laser", "people")
    )
    truth = json.loads(sim.truth.read_text())
    assert truth["layout"] == "random" and truth["places"] and "camera" not in truth["topics"]
    with AnyReader([sim.path]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts[PEOPLE_TOPIC] == 600 and counts["/scan"] == 600
        assert "/camera/rgb/image_raw/compressed" not in counts
        con = next(c for c in reader.connections if c.topic == PEOPLE_TOPIC)
        n = 0
        for _, _, raw in reader.messages(connections=[con]):
            msg = reader.deserialize(raw, con.msgtype)
            n += len(msg.people)
            assert msg.header.frame_id == "base_link"
        assert n > 0
    corridor = next(p for p in truth["places"] if p["kind"] == "passing")
    assert contains(np.array(corridor["polygon"]), np.array([[1.0, random_layout(2).corridor_y]]))[
        0
    ]
