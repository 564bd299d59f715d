"""``make mutation``'s score: what mutmut left in ``mutants/``, per module, and every surviving
mutant either argued equivalent below (one line each) or listed as a gap a test must close.

``python -m tests.mutation_report`` exits 1 while an unexplained mutant survives. Killed
includes timeouts (a mutant that makes a test loop is caught) and segfaults.
"""

from __future__ import annotations

import difflib
import functools
import json
import re
import sys
from collections import Counter
from pathlib import Path

from tests.mutation_equivalent import EQUIVALENT

ROOT = Path(__file__).resolve().parents[1]
MUTANTS = ROOT / "mutants"

# A surviving mutant is explained by one line: either a pattern below that is equivalent
# wherever it occurs, or an entry of EQUIVALENT keyed by its function and its mutated line (so
# that an entry survives mutmut renumbering the mutants of a function that changed elsewhere).
PATTERNS: list[tuple[str, str, str]] = [
    # (regex on the original line, the mutated line made from it by re.sub, argument)
    (r"strict=True", "strict=False", "the zipped sequences always have the same length"),
    (r"strict=True", "strict=None", "the zipped sequences always have the same length"),
    (r", strict=True\)", ", )", "the zipped sequences always have the same length"),
    (r'"stable"', '"STABLE"', "numpy takes the sort kind case-insensitively"),
    (r"\.astype\(np\.float64\)", ".astype(None)", "astype(None) is astype(float64)"),
]
CONVERSION = (
    "np.asarray / np.array without its dtype: what reaches it is already of that dtype (arrays "
    "harstream built, or lists of Python numbers of that kind), so it is the same array"
)
_INT_FULL = re.compile(r"np\.full\(.*?, [+-]?\d+(, np\.int64\))")
_CONVERT = re.compile(r"np\.(asarray|array)\(")
_DTYPE = re.compile(r",\s*(dtype=)?(np\.(float64|int64|float32)|bool)\s*(?=\))")


KILLED = {"killed", "timeout", "segfault", "caught by type check"}


def _status(code: int | None) -> str:
    from mutmut.stats import status_by_exit_code

    return str(status_by_exit_code[code])


@functools.cache
def _functions(module_file: Path) -> dict[str, list[str]]:
    """Every function of a mutated module file by name (``x_f__mutmut_3``), its lines."""
    out: dict[str, list[str]] = {}
    name, indent = None, 0
    for line in module_file.read_text().splitlines():
        m = re.match(r"(\s*)def (x\S*?__mutmut_(?:orig|\d+))\(", line)
        if m:
            name, indent = m.group(2), len(m.group(1))
            out[name] = []
        elif (
            name
            and line.strip()
            and len(line) - len(line.lstrip()) <= indent
            and not line.lstrip().startswith(")")  # a signature's closing line
        ):
            name = None
        if name:
            out[name].append(line)
    return out


def mutated_line(module_file: Path, name: str) -> tuple[str, str]:
    """(original, mutated) text of the lines a mutant changed, each stripped and joined."""
    short = name.rsplit(".", 1)[1]
    funcs = _functions(module_file)
    orig = funcs[short.rsplit("__mutmut_", 1)[0] + "__mutmut_orig"][1:]
    mut = funcs[short][1:]
    old, new = [], []
    for d in difflib.ndiff(orig, mut):
        if d.startswith("- "):
            old.append(d[2:].strip())
        elif d.startswith("+ "):
            new.append(d[2:].strip())
    return " ".join(old), " ".join(new)


def explain(module_file: Path, name: str) -> str | None:
    """Why a surviving mutant is equivalent, or None."""
    old, new = mutated_line(module_file, name)
    function = name.rsplit("__mutmut_", 1)[0].removeprefix("harstream.")
    if (function, new) in EQUIVALENT:
        return EQUIVALENT[(function, new)]
    for m in _INT_FULL.finditer(old):
        for cut in (", None)", ", )"):
            if old[: m.start(1)] + cut + old[m.end(1) :] == new:
                return "np.full with an integer fill and no dtype is int64"
    for pattern, replacement, why in PATTERNS:
        for m in re.finditer(pattern, old):
            if old[: m.start()] + replacement + old[m.end() :] == new:
                return why
    if _reshape_minus_two(old, new):
        return "reshape takes any negative size as 'the rest': -2 is -1"
    if _CONVERT.search(old) and _DTYPE.search(old):
        for m in _DTYPE.finditer(old):
            for cut in ("", ", None", ", dtype=None"):
                if old[: m.start()] + cut + old[m.end() :] in (new, new.replace(", )", ")")):
                    return CONVERSION
    return None


def _reshape_minus_two(old: str, new: str) -> bool:
    """new is old with a -1 inside a reshape( ... ) call made -2."""
    for m in re.finditer(r"reshape\(", old):
        depth, k = 1, m.end()
        while k < len(old) and depth:
            depth += {"(": 1, ")": -1}.get(old[k], 0)
            k += 1
        for a in re.finditer(r"(?<![\w.])-1(?![\w.])", old[m.end() : k]):
            at = m.end() + a.start()
            if old[:at] + "-2" + old[at + 2 :] == new:
                return True
    return False


def collect() -> dict[str, Counter[str]]:
    """module -> status -> count; survivors are split into 'equivalent' and 'survived'."""
    out: dict[str, Counter[str]] = {}
    for meta in sorted(MUTANTS.rglob("*.py.meta")):
        module = str(meta.relative_to(MUTANTS / "harstream"))[: -len(".py.meta")]
        source = meta.with_suffix("")
        for name, code in json.loads(meta.read_text())["exit_code_by_key"].items():
            status = _status(code)
            if status == "survived" and explain(source, name) is not None:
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
