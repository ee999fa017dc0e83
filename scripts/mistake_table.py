"""Print a lab's mistake-catalogue table: catalogued / caught / named (for reports).

    python scripts/mistake_table.py 00 [01 ...] [--seed 0]

In-process, as ``labkit.check`` (public cases) and the judge's comparison (hidden cases
from ``--seed``) see each catalogued mistake; ``tests/test_mistakes.py`` also runs them
through the real judge.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from labkit.exercises import get_lab  # noqa: E402
from labkit.grading.catalogue import evaluate, table  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("labs", nargs="+", metavar="NN")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    for number in args.labs:
        lab = get_lab(number)
        print(f"## Lab {lab.number}: {lab.title}\n")
        print(table(evaluate(lab, seed=args.seed)))
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
