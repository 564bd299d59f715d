"""harstream forecast: every bin from the data's start to the horizon, per HAR, from position
files with a robot or a fixed observer and from recordings; bad input in one line."""

from __future__ import annotations

import json

import numpy as np
import pytest

from harstream.sim.weeks import simulate_weeks
from tests.cli.test_options import _main

NS = 1_000_000_000
MONDAY_S = 1_772_409_600  # 2026-03-02T00:00:00Z


@pytest.fixture(scope="module")
def week(tmp_path_factory):
    path = tmp_path_factory.mktemp("forecast") / "week.csv"
    simulate_weeks(path, 7, 3)
    return path


def test_every_bin_up_to_the_horizon_per_har(week, tmp_path):
    out = tmp_path / "f.json"
    code, so, err = _main(
        ["forecast", str(week), "--train-until", "2026-03-06T00:00:00Z", "--horizon", "3d",
         "--out", str(out)]
    )  # fmt: skip
    assert code == 0, err
    doc = json.loads(out.read_text())
    until = (MONDAY_S + 4 * 86_400) * NS
    assert doc["bin_s"] == 900 and doc["train_until_ns"] == until and doc["hars"]
    lines = so.splitlines()
    assert lines[0].startswith(f"{len(doc['hars'])} HAR(s)") and "fremen" in lines[1]
    end = until + 3 * 86_400 * NS
    for har in doc["hars"]:
        bins = np.array([[np.nan if v is None else v for v in b] for b in har["bins"]])
        starts = bins[:, 0].astype(np.int64)
        assert (np.diff(starts) == 900 * NS).all() and starts[-1] + 900 * NS == end
        p, rate, observed = bins[:, 1], bins[:, 2], bins[:, 3]
        assert ((p >= 0) & (p <= 1)).all() and (rate >= 0).all()
        last = MONDAY_S * NS + 7 * 86_400 * NS
        assert np.isnan(observed[starts >= last]).all()  # no data there: null
        assert (observed[np.isfinite(observed)] > 0).all()  # unwatched bins are null too
        assert len(har["outline"]) >= 3
        row = next(line.split() for line in lines[2:] if line.split()[0] == str(har["id"]))
        x, y = np.mean(har["outline"], axis=0)  # where the HAR is, in the table too
        assert abs(float(row[1]) - x) < 0.3 and abs(float(row[2]) - y) < 0.3, (row, x, y)


def test_a_fixed_observer_watches_every_bin_of_its_span(tmp_path):
    """Positions with no robot: someone at a desk 9:00-17:00 from Monday to Thursday, seen
    every 4 s, and passers-by. Every bin of the span is watched; the desk's fit has it busy at
    10:00 on Wednesday and empty at 3:00."""
    rng = np.random.default_rng(0)
    parts = []
    for day in range(4):
        t = MONDAY_S + day * 86_400 + np.arange(9 * 3600, 17 * 3600, 4.0)
        parts.append(np.column_stack([t, 2 + rng.normal(0, 0.05, (len(t), 2))]))
        for h in rng.uniform(0, 86_400, 40):  # passers-by
            t = MONDAY_S + day * 86_400 + h + np.arange(8.0)
            parts.append(np.column_stack([t, -3 + 1.2 * np.arange(8), np.full(8, 8.0)]))
    rows = np.vstack(parts)
    rows = rows[np.argsort(rows[:, 0])]
    path = tmp_path / "fixed.csv"
    np.savetxt(path, rows, fmt="%.3f", delimiter=",", header="t,x,y", comments="")
    out = tmp_path / "f.json"
    code, _, err = _main(["forecast", str(path), "--horizon", "1d", "--out", str(out)])
    assert code == 0, err
    (har,) = json.loads(out.read_text())["hars"]
    bins = np.array([[np.nan if v is None else v for v in b] for b in har["bins"]])
    inside = (bins[:, 0] >= rows[0, 0] * NS + 900 * NS) & (bins[:, 0] < rows[-1, 0] * NS - 900 * NS)
    assert inside.sum() > 200 and np.allclose(bins[inside, 3], 900.0, rtol=1e-3)
    wednesday = (MONDAY_S + 2 * 86_400) * NS
    at = {int(b[0]): b[1] for b in bins}
    assert at[wednesday + 10 * 3600 * NS] > 0.5 > at[wednesday + 3 * 3600 * NS]


def test_a_recording_is_forecast_on_the_hars_before_train_until(office_75s, tmp_path):
    out = tmp_path / "f.json"
    code, so, err = _main(
        ["forecast", str(office_75s.path), "--train-until", "2026-01-05T09:00:50Z", "--horizon",
         "1h", "--bin", "1h", "--out", str(out)]
    )  # fmt: skip
    assert code == 0, err
    doc = json.loads(out.read_text())
    assert doc["bin_s"] == 3600 and doc["hars"], so
    assert all(h["bins"][0][3] > 0 for h in doc["hars"])  # watched in the recording's hour


@pytest.mark.parametrize(
    ("argv", "code", "says"),
    [
        (["--bin", "20m"], 2, "--bin must be a multiple of 15m"),
        (["--train-until", "2026-03-02T01:00:00+01:00"], 2, "ISO 8601 UTC"),
        (["--train-until", "2020-01-01T00:00:00Z"], 1, "no position before --train-until"),
        (["--config", "{thesis}"], 2, "needs the presence method"),
        (["{bag}"], 2, "not both"),
    ],
)
def test_bad_input_is_one_line(week, tmp_path, argv, code, says):
    thesis = tmp_path / "t.toml"
    thesis.write_text('method = "thesis"\n')
    bag = tmp_path / "x.bag"
    bag.write_bytes(b"")
    words = [w.format(thesis=thesis, bag=bag) for w in argv]
    got, so, err = _main(["forecast", str(week), *words])
    assert got == code and so == "" and err.count("\n") == 1 and says in err, err
