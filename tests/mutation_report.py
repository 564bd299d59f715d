"""``make mutation``'s score: what mutmut left in ``mutants/``, per module, and every surviving
mutant either argued equivalent below (one line each) or listed as a gap a test must close.

``python -m tests.mutation_report`` exits 1 while an unexplained mutant survives. Killed
includes timeouts (a mutant that makes a test loop is caught) and segfaults.
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MUTANTS = ROOT / "mutants"

_STABLE_INSIDE_LABEL = (
    "argsort kind: the sort only groups equal labels; each group's hull, count, times and "
    "label do not depend on the order inside it"
)
_COUNTS_AS_FLOAT = "a float64 matrix of counts below 2^53 compares and sorts as the int64 one"
_UPPER_STABLE = "numpy takes the sort kind case-insensitively: 'STABLE' is 'stable'"
_FLOAT_INPUT = "the positions are float64 already and cKDTree converts anything else to it"
_RESHAPE = "reshape takes any negative size as 'the rest': -2 is -1"
_D1 = (
    "d[0] == d[1] at the ends of the closest pair (always at min_pts 2); elsewhere the scale "
    "changes by (d1 - d0) / (dn - d0), which moves no knee on any curve tried"
)
_FLAT_D1 = "sorted: d[-1] <= d[1] with d[1] <= d[-1] means d[1] == d[-1]; then d[0] == d[1] too"

EQUIVALENT: dict[str, str] = {
    "harstream.clustering.hars.x_build_hars__mutmut_9": _STABLE_INSIDE_LABEL,
    "harstream.clustering.hars.x_build_hars__mutmut_11": _STABLE_INSIDE_LABEL,
    "harstream.clustering.hars.x_build_hars__mutmut_13": _STABLE_INSIDE_LABEL,
    "harstream.clustering.hars.xǁHarTrackerǁupdate__mutmut_12": _COUNTS_AS_FLOAT,
    "harstream.clustering.hars.xǁHarTrackerǁupdate__mutmut_14": _COUNTS_AS_FLOAT,
    "harstream.clustering.hars.xǁHarTrackerǁupdate__mutmut_39": _UPPER_STABLE,
    "harstream.clustering.eps.x_k_distances__mutmut_3": _FLOAT_INPUT,
    "harstream.clustering.eps.x_k_distances__mutmut_5": _FLOAT_INPUT,
    "harstream.clustering.eps.x_k_distances__mutmut_23": _RESHAPE,
    "harstream.clustering.eps.x_knee_eps__mutmut_9": _FLAT_D1,
    "harstream.clustering.eps.x_knee_eps__mutmut_26": _D1,
}

KILLED = {"killed", "timeout", "segfault", "caught by type check"}


def _status(code: int | None) -> str:
    from mutmut.stats import status_by_exit_code

    return str(status_by_exit_code[code])


def collect() -> dict[str, Counter[str]]:
    """module -> status -> count; survivors are split into 'equivalent' and 'survived'."""
    out: dict[str, Counter[str]] = {}
    for meta in sorted(MUTANTS.rglob("*.py.meta")):
        module = str(meta.relative_to(MUTANTS / "harstream"))[: -len(".py.meta")]
        for name, code in json.loads(meta.read_text())["exit_code_by_key"].items():
            status = _status(code)
            if status == "survived" and name in EQUIVALENT:
                status = "equivalent"
            out.setdefault(module, Counter())[status] += 1
            if status == "survived":
                out[module]["_" + name] += 1
    return out


def main() -> int:
    if not MUTANTS.exists():
        print("no mutants/ folder: run make mutation first")
        return 1
    table = collect()
    total: Counter[str] = Counter()
    print(f"{'module':<24} mutants  killed  equiv  survived  not checked  score")
    for module, c in table.items():
        counts = {k: v for k, v in c.items() if not k.startswith("_")}
        n = sum(counts.values())
        killed = sum(v for k, v in counts.items() if k in KILLED)
        checked = n - counts.get("not checked", 0) - counts.get("no tests", 0)
        score = (killed + counts.get("equivalent", 0)) / checked if checked else float("nan")
        print(
            f"{module:<24} {n:>7} {killed:>7} {counts.get('equivalent', 0):>6} "
            f"{counts.get('survived', 0):>9} {n - checked:>12}  {score:6.1%}"
        )
        total.update(counts)
    gaps = sorted(k[1:] for c in table.values() for k in c if k.startswith("_"))
    n = sum(total.values())
    checked = n - total.get("not checked", 0) - total.get("no tests", 0)
    killed = sum(v for k, v in total.items() if k in KILLED)
    print(
        f"{'all':<24} {n:>7} {killed:>7} {total.get('equivalent', 0):>6} "
        f"{total.get('survived', 0):>9} {n - checked:>12}  "
        f"{(killed + total.get('equivalent', 0)) / max(checked, 1):6.1%}"
    )
    for name in gaps:
        print(f"  survived, unexplained: {name}")
    return 1 if gaps else 0


if __name__ == "__main__":
    sys.exit(main())
