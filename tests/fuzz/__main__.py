"""``python -m tests.fuzz [--cases N] [--seed S] [--jobs J] [--replay NAME:CASE ...]``: run the
fuzz suite and print the counts per outcome; exit 1 when any case failed."""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from tests.fuzz.runner import cases, parse_case, prepare, run_cases, run_in_process

ROOT = Path(__file__).resolve().parents[2]


def main() -> int:
    p = argparse.ArgumentParser(prog="python -m tests.fuzz", description=__doc__)
    p.add_argument("--cases", type=int, default=500)
    p.add_argument("--start", type=int, default=0, help="first case number")
    p.add_argument("--seed", type=int, default=0, help="the suite's seed (mutations)")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--timeout", type=float, default=60.0, help="seconds a case may take")
    p.add_argument("--corpus", type=Path, default=ROOT / "recordings" / "fuzz-corpus")
    p.add_argument("--reasons", type=int, default=3, help="commonest refusals shown per seed")
    p.add_argument("--replay", nargs="+", metavar="NAME:CASE", help="run these cases here")
    a = p.parse_args()
    from tests.fuzz.corpus import build

    corpus = build(a.corpus)
    with tempfile.TemporaryDirectory(prefix="harstream-fuzz-") as tmp:
        if a.replay:
            for text in a.replay:
                case = parse_case(text, a.seed)
                argv, what = prepare(case, corpus, Path(tmp) / "replay")
                print(f"{case.name}: {what}\n  harstream {' '.join(argv)}")
                outcome, detail, err = run_in_process(argv)
                print(f"  -> {outcome or 'exit'} {detail}\n{err}")
            return 0
        report = run_cases(
            cases(a.cases, a.seed, a.start), corpus, Path(tmp), a.jobs, a.timeout, progress=True
        )
    print(report.text(a.reasons))
    return 1 if report.failures else 0


if __name__ == "__main__":
    sys.exit(main())
