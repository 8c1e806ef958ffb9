"""Benchmark: what one MCAP per run costs the Fig. simrespand(d) sweep, in one invocation.

    python tools/bench_sweep_record.py [--gammas 20] [--seeds 10] [--duration 100] [--rounds 3] [--every 10]

Each round runs the sweep (`ncs sweep … -j 2`) without MCAP files, with one MCAP per run of every
tick, and with one of every `--every`th tick (`record.every`, the rest re-simulated by `ncs analyze`),
the order rotated from round to round so a change of the machine's load falls on each alike. It
prints each sweep's wall and CPU time (every process of the command), the machine's load, and at
the end the medians and the ratios to the sweep without files; every digest is checked equal.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_sweep import children_cpu, grid_of, grid_parser  # tools/, on the path when run as a script

ROOT = Path(__file__).resolve().parent.parent


def sweep(grid: list[str], record: list[str], out: Path) -> tuple[float, float, dict[str, str]]:
    """(wall s, CPU s, digest by point) of one sweep."""
    cpu, wall = children_cpu(), time.perf_counter()
    command = [sys.executable, "-m", "ncs", "sweep", *grid, *record, "-j", "2", "--out", str(out), "--json"]
    done = subprocess.run(command, capture_output=True, text=True, cwd=ROOT, check=False)
    wall, cpu = time.perf_counter() - wall, children_cpu() - cpu
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(record) or 'no files'}: exit {done.returncode}\n{done.stderr[-2000:]}")
    rows = json.loads((out / "sweep.json").read_text())["rows"]
    return wall, cpu, {f"{r['channel.gamma']}/{r['seed']}": r["digest"] for r in rows}


def main() -> None:
    parser = grid_parser(__doc__)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--every", type=int, default=10)
    a = parser.parse_args()
    grid = grid_of(a)
    kinds = {"no files": ["--no-record"], "every tick": [], f"every {a.every}th tick": ["--set", f"record.every={a.every}"]}
    print(f"{a.gammas} gamma x {a.seeds} seeds x {a.duration:g} s = {a.gammas * a.seeds} runs of the pendulum, -j 2, "
          f"on {os.cpu_count()} CPUs")
    seen: dict[str, list[tuple[float, float]]] = {k: [] for k in kinds}
    digests: dict[str, str] | None = None
    names = list(kinds)
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(a.rounds):
            for i, kind in enumerate(names[r % len(names):] + names[:r % len(names)]):
                load = os.getloadavg()[0]
                wall, cpu, found = sweep(grid, kinds[kind], Path(tmp) / f"{r}-{i}")
                if digests is not None and found != digests:
                    raise SystemExit(f"{kind}: digests differ from the first sweep's")
                digests = found
                seen[kind].append((wall, cpu))
                print(f"round {r + 1} {kind:<18} wall {wall:6.1f} s, CPU {cpu:6.1f} s (load {load:.2f})", flush=True)
    base_wall = statistics.median(w for w, _ in seen["no files"])
    base_cpu = statistics.median(c for _, c in seen["no files"])
    for kind, values in seen.items():
        wall, cpu = statistics.median(w for w, _ in values), statistics.median(c for _, c in values)
        print(f"{kind:<18} median wall {wall:6.1f} s ({wall / base_wall:.2f}x), CPU {cpu:6.1f} s "
              f"({cpu / base_cpu:.2f}x)")
    print(f"every digest equal ({len(digests or {})} points)")


if __name__ == "__main__":
    main()
