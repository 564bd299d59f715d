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
_UPPER_STABLE = "numpy takes the sort kind case-insensitively: 'STABLE' is 'stable'"
_INT_INPUT = "without the float64 cast, int input compares and wraps the same way"
_NO_PICKLE = "np.load's allow_pickle is False by default (and None is falsy)"
_NEGATIVE = "reshape takes any negative size as 'the rest': -2 is -1"
_SHAPE_KEPT = "reshape(None) keeps the (P, 2) shape: indexing with it marks the same legs"
_BOOL_NONE = "None assigned into a bool array is False"
_FLOAT_FLAGS = "float 0/1 flags test and set like bools"
_INT_FILL = "np.full / np.zeros of an int fill without a dtype: the same values, compared alike"
_ARC = "an arc of 34 or more sectors plus one each side covers all 36 sectors either way"
_BEST = "any arc replaces the initial best; a tie at 36 sectors is the whole disc either way"
_FALSY = "endpoint=None is falsy: the same rays"
_SKIPPED = "a cell pushed while owned is popped and skipped: the same flood"
_SAME_ROWS = "rebuilding the index from unchanged rows gives the same index"
_SPARE_ROWS = "the copy holds the spare (empty) rows too; they are never read before reuse"
_STRICT = "the zipped sequences always have the same length"

EQUIVALENT: dict[str, str] = {
    "harstream.clustering.hars.x_build_hars__mutmut_9": _STABLE_INSIDE_LABEL,
    "harstream.clustering.hars.x_build_hars__mutmut_11": _STABLE_INSIDE_LABEL,
    "harstream.clustering.hars.x_build_hars__mutmut_13": _STABLE_INSIDE_LABEL,
    "harstream.density.filter.x_density_filter__mutmut_5": _INT_INPUT,
    "harstream.density.filter.x_density_filter__mutmut_7": _INT_INPUT,
    "harstream.density.state.x_load_state__mutmut_2": _NO_PICKLE,
    "harstream.density.state.x_load_state__mutmut_4": _NO_PICKLE,
    "harstream.density.grid.xǁGridDensityǁ_keep_rows__mutmut_9": _STRICT,
    "harstream.density.grid.xǁGridDensityǁ_keep_rows__mutmut_12": _STRICT,
    "harstream.presence.fov.xǁFieldOfViewǁadd__mutmut_3": _INT_INPUT,
    "harstream.presence.fov.xǁFieldOfViewǁadd__mutmut_5": _INT_INPUT,
    "harstream.presence.fov.xǁFieldOfViewǁsectors__mutmut_6": _BEST,
    "harstream.presence.fov.xǁFieldOfViewǁsectors__mutmut_28": _ARC,
    "harstream.presence.fov.xǁFieldOfViewǁsectors__mutmut_30": _ARC,
    "harstream.presence.fov.x_rays_in_view__mutmut_6": _FALSY,
    "harstream.perception.legs.x_split_legs__mutmut_18": _NEGATIVE,
    "harstream.perception.legs.x_split_pairs__mutmut_6": _BOOL_NONE,
    "harstream.perception.legs.x_split_pairs__mutmut_7": _SHAPE_KEPT,
    "harstream.perception.legs.x_split_pairs__mutmut_9": _NEGATIVE,
    "harstream.perception.legs.x_pair_indices__mutmut_25": _FLOAT_FLAGS,
    "harstream.perception.legs.x_pair_indices__mutmut_27": _FLOAT_FLAGS,
    "harstream.perception.legs.x_pair_indices__mutmut_35": _UPPER_STABLE,
    "harstream.presence.regions.x__watershed__mutmut_9": _INT_FILL,
    "harstream.presence.regions.x__watershed__mutmut_12": _INT_FILL,
    "harstream.presence.regions.x__watershed__mutmut_35": _SKIPPED,
    "harstream.presence.regions.x__watershed__mutmut_36": _SKIPPED,
    "harstream.presence.regions.x_regions__mutmut_9": _INT_FILL,
    "harstream.presence.regions.x_regions__mutmut_11": _INT_FILL,
    "harstream.presence.tiles.xǁTileGridǁ_rebase__mutmut_13": _SAME_ROWS,
    "harstream.presence.tiles.xǁTileGridǁcopy__mutmut_10": _SPARE_ROWS,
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
