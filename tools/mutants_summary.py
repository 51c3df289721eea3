"""Per-module table of the last `make mutants` run, read from mutmut's meta files in mutants/.

mutmut itself prints totals only. Usage: python tools/mutants_summary.py [--survivors] [MUTANTS_DIR]
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

from mutmut.stats import status_by_exit_code

COLUMNS = ("killed", "survived", "timeout", "suspicious", "no tests")


def main(argv: list[str]) -> int:
    survivors = "--survivors" in argv
    args = [a for a in argv if a != "--survivors"]
    root = Path(args[0] if args else "mutants")
    metas = sorted(root.glob("src/**/*.py.meta"))
    if not metas:
        print(f"no mutmut results under {root}/; run `make mutants` first", file=sys.stderr)
        return 1
    rows, total, survived = [], Counter(), []
    for meta in metas:
        codes = json.loads(meta.read_text(encoding="utf-8"))["exit_code_by_key"]
        count = Counter(status_by_exit_code[code] for code in codes.values())
        rows.append((str(meta.relative_to(root / "src"))[: -len(".meta")], len(codes), count))
        total.update(count)
        survived += sorted(name for name, code in codes.items() if status_by_exit_code[code] == "survived")
    rows.append(("total", sum(total.values()), total))
    width = max(len(r[0]) for r in rows)
    print(f"{'module':<{width}} {'mutants':>7} " + " ".join(f"{c:>10}" for c in COLUMNS) + f" {'other':>6} {'score':>6}")
    for name, n, count in rows:
        other = n - sum(count[c] for c in COLUMNS)
        tested = n - count["no tests"]
        score = f"{100.0 * (count['killed'] + count['timeout']) / tested:5.1f}%" if tested else "    -"
        print(f"{name:<{width}} {n:>7} " + " ".join(f"{count[c]:>10}" for c in COLUMNS) + f" {other:>6} {score:>6}")
    print("score: (killed + timeout) / (mutants - no tests); other: not checked, segfault, skipped, ...")
    if survivors:
        print("\nsurvivors (`mutmut show NAME` for the diff):")
        print("\n".join(f"  {name}" for name in survived))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
