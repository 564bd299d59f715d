"""Following recordings as they are written: a file copied over in parts gives exactly the
messages of the finished file, whatever the cuts; folders are picked up in name order."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from harstream.sim.recording import simulate_recording
from harstream.sources import follow
from harstream.sources.follow import Followed, Follower, discover, ros1_index_pos
from harstream.sources.recording import Recording


@pytest.fixture(scope="module")
def recordings(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("follow")
    bag = simulate_recording(tmp / "office.bag", "bag", 20.0, seed=4).path
    ros2 = simulate_recording(tmp / "office2", "mcap", 20.0, seed=4).path
    (mcap,) = ros2.glob("*.mcap")  # a ROS2 bag's storage file: a plain MCAP file
    return {"bag": bag, "mcap": mcap}


def _whole(path):
    with Recording([path]) as rec:
        return sorted((m.t_ns, m.topic) for m in rec.messages())


@pytest.mark.parametrize("batch", [None, 7])
@pytest.mark.parametrize("fmt", ["bag", "mcap"])
def test_a_file_growing_in_random_parts_gives_every_message_once(
    recordings, fmt, batch, tmp_path, monkeypatch
):
    """Also when a poll gives out at most ``batch`` messages (a chunk read in parts)."""
    if batch is not None:
        monkeypatch.setattr(follow, "BATCH", batch)
    data = recordings[fmt].read_bytes()
    rng = np.random.default_rng(7)
    cuts = [*sorted(rng.choice(np.arange(1, len(data)), 6, replace=False).tolist()), len(data)]
    growing = tmp_path / recordings[fmt].name
    growing.write_bytes(data[:0])
    f = None
    got = []
    done_before_end = False
    for a, b in zip([0, *cuts[:-1]], cuts, strict=True):
        with growing.open("ab") as fh:
            fh.write(data[a:b])
        if f is None and b >= 16:
            f = Followed(growing)
        while f is not None:  # poll until this part is given out
            new = [(t, topic) for t, topic, _ in f.poll(later_exists=False)]
            got += new
            done_before_end |= f.done and b < len(data)
            if not new or f.done:
                break
    assert f is not None and f.done and not done_before_end  # done once complete, not before
    assert sorted(got) == _whole(recordings[fmt])


def test_a_bag_is_complete_once_its_index_is_written(recordings, tmp_path):
    bag = recordings["bag"]
    index = ros1_index_pos(bag)
    assert 0 < index < bag.stat().st_size
    cut = tmp_path / "cut.bag"
    cut.write_bytes(bag.read_bytes()[:index])  # every chunk, no index yet
    f = Followed(cut)
    f.poll(later_exists=False)
    assert not f.done  # still being written, as far as anyone can tell
    f.poll(later_exists=True)
    assert f.done  # a later file exists and this one stopped growing: a recorder that died


def test_a_folder_is_read_file_after_file_in_name_order(recordings, tmp_path):
    watched = tmp_path / "watched"
    watched.mkdir()
    shutil.copy(recordings["mcap"], watched / "b.mcap")
    shutil.copy(recordings["bag"], watched / "a.bag")
    (watched / "notes.txt").write_text("not a recording")
    (watched / ".hidden.bag").write_bytes(b"")
    assert [p.name for p in discover([watched])] == ["a.bag", "b.mcap"]
    follow = Follower([watched], poll_s=0.05, idle_exit_s=0.3)
    assert follow.prime()
    got = [(m.t_ns, m.topic) for m in follow.messages()]
    assert [f.path.name for f in follow.files] == ["a.bag", "b.mcap"]
    n_bag = len(_whole(recordings["bag"]))
    assert sorted(got[:n_bag]) == _whole(recordings["bag"])  # the first file whole, first
    assert sorted(got[n_bag:]) == _whole(recordings["mcap"])
    assert all(i["done"] for i in follow.inputs())
    first = follow.files[0]  # done and given out: its scan and typestore let go (a watch
    assert first.scan is None and first.dec is None  # of weeks takes up thousands of files)
    assert follow.inputs()[0]["bytes_read"] == recordings["bag"].stat().st_size


def test_the_stream_ends_when_asked(recordings, tmp_path):
    shutil.copy(recordings["bag"], tmp_path / "a.bag")
    asked = {"n": 0}

    def stop():
        asked["n"] += 1
        return asked["n"] > 50

    follow = Follower([tmp_path], poll_s=0.01, idle_exit_s=None, stop=stop)
    assert follow.prime()
    n = sum(1 for _ in follow.messages())
    assert 0 < n < len(_whole(recordings["bag"]))  # stopped part-way, without idle-exit


def test_a_file_that_is_no_recording_is_skipped_and_the_watch_goes_on(recordings, tmp_path):
    (tmp_path / "a.bag").write_bytes(b"this is not a bag, whatever its name says")
    shutil.copy(recordings["bag"], tmp_path / "b.bag")
    (tmp_path / "c.mcap").write_bytes(b"\x89MC")  # just created: too short to tell yet
    follow = Follower([tmp_path], poll_s=0.05, idle_exit_s=0.3)
    with pytest.warns(UserWarning, match="a.bag: not a ROS1 bag or MCAP file; skipped"):
        assert follow.prime()
        got = sorted((m.t_ns, m.topic) for m in follow.messages())
    assert got == _whole(recordings["bag"])
    assert [f.path.name for f in follow.files] == ["a.bag", "b.bag"]  # c.mcap never grew


def test_a_ros2_bag_folder_is_read_once_its_metadata_is_written(recordings, tmp_path):
    ros2 = recordings["mcap"].parent
    watched = tmp_path / "watched"
    watched.mkdir()
    shutil.copytree(ros2, watched / "run1")
    (watched / "run1" / "metadata.yaml").rename(tmp_path / "metadata.yaml")  # still recording
    assert discover([watched]) == []  # a folder without metadata.yaml is not a bag (yet)
    (tmp_path / "metadata.yaml").rename(watched / "run1" / "metadata.yaml")
    follow = Follower([watched], poll_s=0.05, idle_exit_s=0.3)
    assert follow.prime()
    got = sorted((m.t_ns, m.topic) for m in follow.messages())
    assert got == _whole(ros2)


@pytest.mark.parametrize("stop_at", [0.3, 0.7])  # inside the bag; inside the MCAP file
def test_a_follower_resumed_from_its_state_gives_the_rest_and_reads_no_done_file(
    recordings, tmp_path, monkeypatch, stop_at
):
    monkeypatch.setattr(follow, "BATCH", 50)  # what is read runs ahead of what is given out
    watched = tmp_path / "watched"
    watched.mkdir()
    shutil.copy(recordings["bag"], watched / "a.bag")
    shutil.copy(recordings["mcap"], watched / "b.mcap")
    first = Follower([watched], poll_s=0.05, idle_exit_s=0.3)
    assert first.prime()
    everything = [(m.t_ns, m.topic, m.msgtype) for m in first.messages()]
    k = int(stop_at * len(everything))
    before = Follower([watched], poll_s=0.05, idle_exit_s=0.3)
    assert before.prime()
    stream = before.messages()
    head = [(m.t_ns, m.topic, m.msgtype) for _, m in zip(range(k), stream, strict=False)]
    state = before.state()
    assert [f["done"] for f in state["files"]] == ([True, False] if stop_at > 0.5 else [False])
    if stop_at > 0.5:  # a file done is not read again: it may even be gone
        (watched / "a.bag").write_bytes(b"rotated away")
    after = Follower([watched], poll_s=0.05, idle_exit_s=0.3)
    after.resume(state)
    rest = [(m.t_ns, m.topic, m.msgtype) for m in after.messages()]
    assert head + rest == everything
    assert [f.path.name for f in after.files] == ["a.bag", "b.mcap"]
    assert after.start_ns == first.start_ns and after.end_ns == first.end_ns
    assert {t.topic: t.count for t in after.topics} == {t.topic: t.count for t in first.topics}
