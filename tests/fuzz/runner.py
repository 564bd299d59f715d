"""Run fuzz cases in worker processes and sort each into an outcome.

A case is a number: it picks a seed, one of the seed's command lines and (with the suite's
seed) the mutation, so ``python -m tests.fuzz --replay NAME:CASE`` reproduces it. Workers are
spawned processes that import harstream once and call ``harstream.cli.main`` in-process; the
parent kills a worker whose case runs past the time limit (``hang``) or past the memory limit
(``memory``) and starts a new one.

Outcomes: ``ok`` (exit 0, every JSON output strict, no ``.partial`` left), ``refused`` (a
non-zero exit whose last stderr line is ``harstream CMD: error: ...``), and the failures:
``traceback`` (an exception escaped), ``unclear`` (non-zero exit without that line),
``bad-output``, ``hang``, ``memory``, ``crash`` (the worker died).
"""

from __future__ import annotations

import contextlib
import io
import json
import multiprocessing as mp
import re
import shutil
import time
import traceback
from collections import Counter
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tests.fuzz.corpus import BY_NAME, SEEDS, VALID_BAG, Seed
from tests.fuzz.mutate import mutate

FAILURES = ("traceback", "unclear", "bad-output", "hang", "memory", "crash")
ERROR_LINE = re.compile(r"^harstream(?: [\w-]+)?: error: \S")
TEXT_SUFFIXES = (".csv", ".txt", ".toml")
RECYCLE = 200  # cases per worker: every in-process run keeps ~3 MB of Rerun's native memory


@dataclass(frozen=True)
class Case:
    seed: Seed
    number: int
    suite_seed: int

    @property
    def name(self) -> str:
        return f"{self.seed.name}:{self.number}"

    def argv(self) -> tuple[str, ...]:
        return self.seed.argv[(self.number // len(SEEDS)) % len(self.seed.argv)]


def cases(n: int, suite_seed: int = 0, start: int = 0) -> list[Case]:
    """``n`` cases, round-robin over the seeds and their command lines."""
    return [Case(SEEDS[i % len(SEEDS)], i, suite_seed) for i in range(start, start + n)]


def parse_case(text: str, suite_seed: int) -> Case:
    name, _, number = text.rpartition(":")
    return Case(BY_NAME[name], int(number), suite_seed)


def prepare(case: Case, corpus: Path, work: Path, pristine: bool = False) -> tuple[list[str], str]:
    """Copy the case's seed into ``work``, mutate its target (unless ``pristine``); the argv
    and the mutation."""
    if work.exists():
        shutil.rmtree(work)
    work.mkdir(parents=True)
    top = case.seed.target.split("/")[0]
    src = corpus / top
    if src.is_dir():
        shutil.copytree(src, work / top)
    else:
        shutil.copy(src, work / top)
    target = work / case.seed.target
    rng = np.random.default_rng([case.suite_seed, SEEDS.index(case.seed), case.number])
    what = "none"
    if not pristine:
        data, what = mutate(target.read_bytes(), rng, target.suffix in TEXT_SUFFIXES)
        target.write_bytes(data)
    (work / "out").mkdir()
    fill = {"input": str(work / case.seed.input), "out": str(work / "out")}
    fill["bag"] = str(corpus / VALID_BAG)
    return [a.format(**fill) for a in case.argv()], what


def _strict(text: str) -> None:
    def refuse(name: str) -> None:
        raise ValueError(f"{name} in JSON")

    json.loads(text, parse_constant=refuse)


def classify(rc: int, err: str, out_dir: Path, argv: list[str]) -> tuple[str, str]:
    """The outcome of a finished case and a detail line."""
    lines = [line for line in err.splitlines() if line.strip()]
    if rc == 0:
        for f in sorted(out_dir.iterdir()):
            if f.name.endswith(".partial"):
                return "bad-output", f"{f.name} left after exit 0"
            if f.suffix in (".json", ".geojson"):
                try:
                    _strict(f.read_text())
                except ValueError as e:
                    return "bad-output", f"{f.name}: {e}"
        if argv[0] == "run" and not (out_dir / "run.rrd").is_file():
            return "bad-output", "exit 0 without the .rrd"
        return "ok", ""
    if "Traceback" not in err and lines and ERROR_LINE.match(lines[-1]):
        return "refused", lines[-1][:200]
    return "unclear", f"exit {rc}: {(lines[-1] if lines else '(no stderr)')[:200]}"


def run_in_process(argv: list[str]) -> tuple[str, str, str]:
    """(outcome or '', detail, stderr) of ``harstream argv`` in this process; outcome '' means
    it exited (the detail is then its exit code) and still has to be classified."""
    from harstream.cli import main

    err = io.StringIO()
    try:
        with redirect_stdout(io.StringIO()), redirect_stderr(err):
            rc = main(argv)
    except SystemExit as e:
        rc = e.code if isinstance(e.code, int) else 1
    except MemoryError:
        return "memory", "MemoryError", err.getvalue()
    except Exception as e:  # the point of the suite: nothing may escape main
        frames = [f for f in traceback.extract_tb(e.__traceback__) if "harstream" in f.filename]
        at = f"{Path(frames[-1].filename).name}:{frames[-1].lineno}" if frames else "?"
        return "traceback", f"{type(e).__name__} at {at}: {str(e)[:160]}", err.getvalue()
    return "", str(rc), err.getvalue()


def _serve(conn: Any, corpus: str, work: str) -> None:
    import harstream.cli  # noqa: F401  (imported once, before the first case)

    while True:
        msg = conn.recv()
        if msg is None:
            return
        case = parse_case(msg["case"], msg["suite_seed"])
        argv, what = prepare(case, Path(corpus), Path(work))
        outcome, detail, err = run_in_process(argv)
        if not outcome:
            outcome, detail = classify(int(detail), err, Path(work) / "out", argv)
        conn.send({"outcome": outcome, "detail": detail, "mutation": what, "argv": argv[0]})


def _rss(pid: int) -> int:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


class _Worker:
    def __init__(self, corpus: Path, work: Path) -> None:
        ctx = mp.get_context("spawn")
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_serve, args=(child, str(corpus), str(work)), daemon=True)
        self.proc.start()
        self.done = 0

    def stop(self, graceful: bool = False) -> None:
        if graceful and self.proc.is_alive():
            with contextlib.suppress(OSError):
                self.conn.send(None)
            self.proc.join(10)
        if self.proc.is_alive():
            self.proc.kill()
        self.proc.join(5)


@dataclass
class Report:
    counts: Counter[str] = field(default_factory=Counter)
    by_seed: dict[str, Counter[str]] = field(default_factory=dict)
    failures: list[dict[str, Any]] = field(default_factory=list)
    reasons: dict[str, Counter[str]] = field(default_factory=dict)
    seconds: float = 0.0

    def add(self, case: Case, result: dict[str, Any]) -> None:
        self.counts[result["outcome"]] += 1
        self.by_seed.setdefault(case.seed.name, Counter())[result["outcome"]] += 1
        if result["outcome"] in FAILURES:
            self.failures.append({"case": case.name, **result})
        if result["outcome"] == "refused":  # the reason, without its paths and numbers
            reason = re.sub(r"\S*/\S*|\d[\d.,e+-]*", "_", result["detail"].split(": error: ")[-1])
            self.reasons.setdefault(case.seed.name, Counter())[reason[:90]] += 1

    def text(self, reasons: int = 0) -> str:
        """Counts per outcome and per seed, each failure, and the ``reasons`` commonest
        refusals of each seed."""
        total = sum(self.counts.values())
        head = ", ".join(f"{k} {v}" for k, v in sorted(self.counts.items()))
        rows = [f"{total} cases in {self.seconds:.0f} s: {head}"]
        for name, c in self.by_seed.items():
            rows.append(f"  {name:<16} " + ", ".join(f"{k} {v}" for k, v in sorted(c.items())))
            for reason, k in self.reasons.get(name, Counter()).most_common(reasons):
                rows.append(f"      {k:>4} x {reason}")
        rows += [
            f"  FAIL {f['case']} ({f['argv']}; {f['mutation']}): {f['outcome']} {f['detail']}"
            for f in self.failures
        ]
        return "\n".join(rows)


def run_cases(
    todo: list[Case],
    corpus: Path,
    work: Path,
    jobs: int = 2,
    timeout_s: float = 60.0,
    memory_bytes: int = 3 << 30,
    progress: bool = False,
) -> Report:
    """Run ``todo`` on ``jobs`` workers; the report of every outcome."""
    report = Report()
    t0 = time.monotonic()
    queue = list(reversed(todo))
    workers: list[_Worker | None] = [None] * jobs
    busy: dict[int, tuple[Case, float]] = {}
    try:
        while queue or busy:
            for i in range(jobs):
                if i not in busy and queue:
                    w = workers[i] or _Worker(corpus, work / f"w{i}")
                    workers[i] = w
                    case = queue.pop()
                    w.conn.send({"case": case.name, "suite_seed": case.suite_seed})
                    busy[i] = (case, time.monotonic())
            time.sleep(0.01)
            for i, (case, started) in list(busy.items()):
                w = workers[i]
                assert w is not None
                result = None
                if w.conn.poll():
                    try:
                        result = w.conn.recv()
                    except EOFError:
                        result = None
                    if result is None:
                        result = {"outcome": "crash", "detail": f"exit {w.proc.exitcode}"}
                elif not w.proc.is_alive():
                    result = {"outcome": "crash", "detail": f"exit {w.proc.exitcode}"}
                elif time.monotonic() - started > timeout_s:
                    result = {"outcome": "hang", "detail": f"> {timeout_s:.0f} s"}
                elif _rss(w.proc.pid or 0) > memory_bytes:
                    result = {"outcome": "memory", "detail": f"> {memory_bytes >> 20} MiB"}
                if result is None:
                    continue
                w.done += 1
                failed = result["outcome"] in ("crash", "hang", "memory")
                if failed or w.done >= RECYCLE:
                    w.stop(graceful=not failed)
                    workers[i] = None
                    result.setdefault("mutation", "?")
                    result.setdefault("argv", case.argv()[0])
                report.add(case, result)
                del busy[i]
                if progress:
                    done = sum(report.counts.values())
                    print(f"\r{done}/{len(todo)} {dict(report.counts)}", end="", flush=True)
    finally:
        for w in workers:
            if w is not None:
                w.stop(graceful=True)
    if progress:
        print()
    report.seconds = time.monotonic() - t0
    return report
