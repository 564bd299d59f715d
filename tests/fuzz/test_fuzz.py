"""The fuzz suite at a small fixed size (``make fuzz`` runs 500 cases): no mutated input may
end in a traceback, a hang, a memory blow-up or a bad output."""

from __future__ import annotations

import pytest

from tests.fuzz.corpus import SEEDS, build
from tests.fuzz.runner import FAILURES, Case, cases, classify, prepare, run_cases, run_in_process

N_CASES = 60  # six per seed, every command line of each; cases 0..59 of suite seed 0


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    return build(tmp_path_factory.mktemp("fuzz") / "corpus")


@pytest.mark.parametrize("seed", SEEDS, ids=[s.name for s in SEEDS])
def test_every_seed_unmutated_runs_cleanly(corpus, tmp_path, seed):
    """The suite tests something only if its seeds are inputs harstream accepts."""
    for k in range(len(seed.argv)):
        case = Case(seed, SEEDS.index(seed) + k * len(SEEDS), 0)
        argv, what = prepare(case, corpus, tmp_path / "case", pristine=True)
        outcome, detail, err = run_in_process(argv)
        assert (outcome, what) == ("", "none"), detail
        assert classify(int(detail), err, tmp_path / "case" / "out", argv) == ("ok", ""), err


def test_mutated_inputs_end_cleanly(corpus, tmp_path):
    report = run_cases(cases(N_CASES), corpus, tmp_path, jobs=2, timeout_s=120)
    print(report.text(reasons=2))
    assert sum(report.counts.values()) == N_CASES
    assert not report.failures, report.text()
    assert set(report.counts) <= {"ok", "refused"} and not set(report.counts) & set(FAILURES)
    # the mutations reach both ends: some inputs survive, some are refused
    assert report.counts["ok"] >= 10 and report.counts["refused"] >= 10, report.counts
