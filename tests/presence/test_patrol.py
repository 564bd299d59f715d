"""A robot that never stops: a desk's sitter is seen a few seconds per pass, and that is
evidence of someone staying, not of someone passing (issue 27)."""

from __future__ import annotations

import json
import math

import numpy as np

from harstream.cli import main

HZ = 10.0
SPEED = 0.8  # m/s: the robot's patrol speed
LEG = 20.0  # metres of corridor per pass


def _patrol_csv(path, passes: int = 20, seen_s: float = 4.0, walkers: bool = True):
    """A robot driving up and down a 20 m corridor (y = 0) at 0.8 m/s; a sitter at (0, 2)
    reported (with a new id each pass, 8 cm noise) only while the robot is within
    ``seen_s`` / 2 seconds of driving of x = 0; people walking the corridor at 1.2 m/s (y =
    -1.5) reported while within 4 m of the robot; robot-only rows (no one: NaN) otherwise."""
    rng = np.random.default_rng(7)
    period = LEG / SPEED
    t = np.arange(0.0, passes * period, 1 / HZ)
    phase = (t % (2 * period)) / period  # 0..2: out and back
    rx = np.where(phase < 1, -LEG / 2 + LEG * phase, LEG / 2 - LEG * (phase - 1))
    rows = ["t,x,y,robot_x,robot_y,id"]
    half = seen_s / 2 * SPEED
    for tk, x in zip(t.tolist(), rx.tolist(), strict=True):
        seen = []
        if abs(x) <= half:
            pid = 1 + int(tk // period)
            seen.append((rng.normal(0.0, 0.08), 2.0 + rng.normal(0.0, 0.08), pid))
        if walkers:
            # a walker every 30 s, from x = -12 to 12 at 1.2 m/s
            for w in range(int(tk // 30) - 1, int(tk // 30) + 1):
                wx = -12 + 1.2 * (tk - 30 * w)
                if w >= 0 and -12 <= wx <= 12 and abs(wx - x) < 4:
                    seen.append((wx + rng.normal(0, 0.08), -1.5 + rng.normal(0, 0.08), 1000 + w))
        if not seen:
            rows.append(f"{tk:.2f},nan,nan,{x:.3f},0.0,")
        for px, py, pid in seen:
            rows.append(f"{tk:.2f},{px:.3f},{py:.3f},{x:.3f},0.0,{pid}")
    path.write_text("\n".join(rows) + "\n")
    return path


def _hars(tmp_path, csv):
    out = tmp_path / "hars.geojson"
    assert main(["regions", str(csv), "--hars-out", str(out)]) == 0
    return [f["properties"] for f in json.loads(out.read_text())["features"]]


def test_a_desk_seen_four_seconds_per_pass_of_a_robot_that_never_stops_is_found(tmp_path):
    hars = _hars(tmp_path, _patrol_csv(tmp_path / "patrol.csv"))
    assert len(hars) == 1, hars  # the desk, and nothing on the walkers' line
    x, y = hars[0]["centroid"]
    assert math.hypot(x, y - 2.0) < 0.4


def test_the_same_glimpses_with_the_sitter_walking_off_are_not_a_place(tmp_path):
    """The same patrol, but what the robot sees at (0, 2) each pass is someone walking by at
    1.2 m/s: motion seen, transit, no HAR."""
    csv = tmp_path / "walk.csv"
    _patrol_csv(csv, walkers=False)
    lines = csv.read_text().splitlines()
    out = [lines[0]]
    for line in lines[1:]:
        t, x, y, rx, ry, pid = line.split(",")
        if x != "nan":
            x = f"{float(x) + 1.2 * (float(t) % 25.0 - 12.5):.3f}"
        out.append(",".join([t, x, y, rx, ry, pid]))
    csv.write_text("\n".join(out) + "\n")
    assert _hars(tmp_path, csv) == []


def test_someone_stopping_where_people_mostly_walk_makes_no_place(tmp_path):
    """A fixed camera on a corridor (people walking through at 1.2 m/s, one every 6 s) where
    one person stops for 60 s of the 10 minutes, beside a seat used half the time: the seat is
    a HAR, the stop is not (people there were mostly seen walking: a passage)."""
    rng = np.random.default_rng(5)
    rows = ["t,x,y,id"]
    for tk in np.arange(0.0, 600.0, 0.2).tolist():
        for w in range(int(tk // 6) - 4, int(tk // 6) + 1):
            wx = -2 + 1.2 * (tk - 6 * w)
            if w >= 0 and wx <= 12:
                rows.append(
                    f"{tk:.1f},{wx + rng.normal(0, 0.05):.3f},{rng.normal(0, 0.05):.3f},{w}"
                )
        if 200 <= tk < 260:
            rows.append(f"{tk:.1f},{5 + rng.normal(0, 0.05):.3f},{rng.normal(0, 0.05):.3f},9000")
        if (tk // 60) % 2 == 0:
            sx, sy = 5 + rng.normal(0, 0.05), 3 + rng.normal(0, 0.05)
            rows.append(f"{tk:.1f},{sx:.3f},{sy:.3f},{9001 + int(tk // 60)}")
    csv = tmp_path / "corridor.csv"
    csv.write_text("\n".join(rows) + "\n")
    hars = _hars(tmp_path, csv)
    assert len(hars) == 1, hars
    x, y = hars[0]["centroid"]
    assert math.hypot(x - 5, y - 3) < 0.4
