"""A fixed observer watches all the time: the rate's bound is the rate (presence.rate). ETH's
hotel: people wait at the tram stop and are found; the pavement's flow is not; a corridor where
nobody stops has no HAR; a seat watched continuously has one."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from harstream.cli import main
from harstream.geometry.polygon import contains
from tests.conftest import shared

# where tracks of biwi_hotel.txt stand still for long (found from the data: the tracks' dwell
# runs; the test checks that they do): the tram stop's two waiting spots
TRAM_STOP = {"west": (-1.1, -6.9), "east": (1.35, -8.75)}


def _hars(tmp_path, path, *more):
    out, pts = tmp_path / "hars.geojson", tmp_path / "points.csv"
    args = ["regions", str(path), "--hars-out", str(out), "--points-out", str(pts), *more]
    assert main(args) == 0
    feats = json.loads(out.read_text())["features"]
    return feats, list(csv.DictReader(pts.open()))


def _inside(feature, xy) -> bool:
    ring = np.asarray(feature["geometry"]["coordinates"][0], np.float64)
    return bool(contains(ring, np.asarray(xy, np.float64).reshape(1, 2))[0])


def test_hotel_tram_stop_is_found_and_the_pavement_flow_is_not(tmp_path, capsys):
    hotel = shared("positions/eth_ucy/biwi_hotel.txt")
    data = np.loadtxt(hotel)
    t, track, xy = data[:, 0] / 25.0, data[:, 1], data[:, 2:4]
    for spot in TRAM_STOP.values():  # several people stood there 20 s or more
        near = np.hypot(*(xy - spot).T) < 0.7
        spans = [np.ptp(t[near & (track == k)]) for k in np.unique(track[near])]
        assert sum(s >= 20.0 for s in spans) >= 3
    feats, rows = _hars(tmp_path, hotel)
    assert "fixed observer" in capsys.readouterr().out
    for name, spot in TRAM_STOP.items():
        at = [f for f in feats if _inside(f, spot)]
        assert len(at) == 1, name
        p = at[0]["properties"]
        assert 0.11 < p["rate"] < 0.15 and p["rate_low"] == pytest.approx(p["rate"]), name
        assert 2.0 < p["area_m2"] < 5.0 and p["observed_s"] == pytest.approx(722.8)
    # the pavement (x 0..4 m) is a flow: no HAR on it beyond the east spot's own outline
    for x in (2.5, 3.0, 3.5):
        for y in np.arange(-9.5, 4.01, 0.5):
            assert not any(_inside(f, (x, y)) for f in feats), (x, y)
    flow = [r for r in rows if float(r["x"]) > 2.5 and r["status"] == "transit"]
    assert len(flow) > 1000 and {r["cluster"] for r in flow} == {"-1"}
    others = [f for f in feats if not any(_inside(f, s) for s in TRAM_STOP.values())]
    # and the others (0.05 and a dwell share of 0.7) are in the waiting area west of it
    assert len(others) <= 3 and all(f["properties"]["centroid"][0] < 0 for f in others)


def _positions(path, rows):
    path.write_text("t,x,y\n" + "\n".join(f"{t:.2f},{x:.4f},{y:.4f}" for t, x, y in rows) + "\n")
    return path


def _walkers(span_s: float, every_s: float = 4.0):
    """People crossing a 12 m corridor at 1.2 m/s in three lanes, one every ``every_s``, all at
    2.5 Hz on one clock (a position stands for the time to the next stamp of the file)."""
    rows = []
    for k, start in enumerate(np.arange(0.0, span_s - 10.0, every_s)):
        lane = 0.5 + (k % 3)
        t = np.arange(start, start + 10.0, 0.4)
        x = 1.2 * (t - start) if k % 2 else 12.0 - 1.2 * (t - start)
        rows += [(a, b, lane) for a, b in zip(t.tolist(), x.tolist(), strict=True)]
    return rows


def test_a_corridor_where_nobody_stops_has_no_har(tmp_path, capsys):
    feats, rows = _hars(tmp_path, _positions(tmp_path / "corridor.csv", _walkers(720.0)))
    assert "fixed observer" in capsys.readouterr().out
    assert feats == [] and {r["status"] for r in rows} == {"transit"}


def test_a_waiting_spot_used_an_eighth_of_the_time_is_found_by_a_fixed_observer(tmp_path):
    """Six stays of 15 s in 12 minutes (12.5 %), as at ETH's tram stop: from looks in an endless
    recording the bound would be about 0.07 (< 0.08); watched all the time, it is the rate."""
    rng = np.random.default_rng(4)
    rows = _walkers(720.0)
    for start in np.arange(30.0, 720.0, 120.0):
        for t in np.arange(start, start + 15.0, 0.4):
            x, y = rng.normal((6.0, 3.6), 0.03)
            rows.append((t, x, y))
    feats, _ = _hars(tmp_path, _positions(tmp_path / "stop.csv", sorted(rows)))
    assert len(feats) == 1 and _inside(feats[0], (6.0, 3.6))
    p = feats[0]["properties"]
    assert 0.1 < p["rate"] < 0.16 and p["rate_low"] == pytest.approx(p["rate"])


def test_a_seat_watched_continuously_is_a_har(tmp_path):
    rng = np.random.default_rng(5)
    rows = _walkers(600.0, every_s=8.0)
    for t in np.arange(100.0, 220.0, 0.4):  # two minutes seated in ten
        x, y = rng.normal((3.0, 4.0), 0.03)
        rows.append((t, x, y))
    feats, _ = _hars(tmp_path, _positions(tmp_path / "seat.csv", sorted(rows)))
    assert len(feats) == 1 and _inside(feats[0], (3.0, 4.0))
    assert 0.15 < feats[0]["properties"]["rate_low"] < 0.25
