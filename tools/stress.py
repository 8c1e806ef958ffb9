"""The guarantee search (ncs.studies.stress): random admissible designs against the adversaries.

    python tools/stress.py                  # CI-sized: 600 designs, short runs (about 2 minutes on one core)
    python tools/stress.py --full           # 3000 designs, long runs, three adversary pairs
    python tools/stress.py --seed 7 --out stress-violations

Prints, per guarantee, how many times it was checked and broken; each run that broke one is
written to --out as a scenario file (`ncs sim FILE` reruns it). Exits 1 if anything broke.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

from ncs.studies import stress


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seed", type=int, default=1, help="the generator's seed (default 1)")
    parser.add_argument("--full", action="store_true", help="3000 designs, long runs, three adversary pairs")
    parser.add_argument("--designs", type=int, help="number of designs (default: 600, or 5000 with --full)")
    parser.add_argument("--out", type=Path, default=Path("stress-violations"),
                        help="where scenarios that broke a guarantee are written (default stress-violations/)")
    args = parser.parse_args()
    budget = stress.FULL if args.full else stress.CI
    if args.designs is not None:
        budget = dataclasses.replace(budget, designs=args.designs)
    start = time.perf_counter()

    def progress(done: int) -> None:
        if done % 50 == 0 or done == budget.designs:
            print(f"  {done}/{budget.designs} designs, {time.perf_counter() - start:.0f} s", file=sys.stderr)

    report = stress.run(args.seed, budget, args.out, progress)
    print(stress.format_report(report))
    print(f"{time.perf_counter() - start:.1f} s", file=sys.stderr)
    return 1 if report.violations else 0


if __name__ == "__main__":
    sys.exit(main())
