"""The large bad-input corpus: >= 1000 seeded mutations of the shipped scenarios, each validated
in-process the way `cosim run` starts, sorted into the outcome rows of issue 14.

    .venv/bin/python bench/bench_bad_input_corpus.py [--cases 1200] [--seed 1] [--guard 60]

Prints the outcome table, the outcomes per mutation category and every case that did not end
as `rejected` or `valid` (with the case's source scenario and its first message). Exit code 1
if any case ended as a traceback, a hang, an unlocated or leaking message, or was accepted
although known to be invalid.
"""

from __future__ import annotations

import argparse
import collections
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

import corpus_lib  # noqa: E402

FAILING = ("traceback", "hang", "unlocated", "leaked", "accepted")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=1200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--guard", type=int, default=60, help="seconds before a case is a hang")
    args = ap.parse_args()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="corpus-") as root:
        outcomes = corpus_lib.run(args.seed, args.cases, Path(root), args.guard)
    wall = time.perf_counter() - t0
    per_case = wall / len(outcomes) * 1e3
    print(f"{len(outcomes)} cases, seed {args.seed}, {wall:.0f} s ({per_case:.0f} ms per case)")
    print()
    print(corpus_lib.table(outcomes))
    print()
    by_category: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    for o in outcomes:
        by_category[o.case.category][o.row] += 1
    print("| category | " + " | ".join(corpus_lib.ROWS) + " |")
    print("|---|" + "---:|" * len(corpus_lib.ROWS))
    for category in sorted(by_category):
        counts = by_category[category]
        print(f"| {category} | " + " | ".join(str(counts[r]) for r in corpus_lib.ROWS) + " |")
    odd = [o for o in outcomes if o.row not in ("rejected", "valid")]
    if odd:
        print()
    for o in odd:
        print(f"{o.row}: {o.case.category} ({o.case.notes}) {o.detail[:200]}")
    return 1 if any(o.row in FAILING for o in outcomes) else 0


if __name__ == "__main__":
    sys.exit(main())
