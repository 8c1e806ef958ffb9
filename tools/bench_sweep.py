"""Benchmark: the Fig. simrespand(d) sweep with today's local pool (`-j 2`) and on a Dask
LocalCluster (`--cluster local:2`), in one invocation: wall and CPU of each, and the cluster's
overhead per task. Both give the same digests (checked here too).

Wall is the whole command (start-up included) and the sweep's own wall (from the first task
submitted to the last row in); CPU is every process of the command (the pool's or the cluster's
worker processes are its children and are waited for).

    python tools/bench_sweep.py [--gammas 20] [--seeds 10] [--duration 100]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run(label: str, args: list[str], out: Path) -> dict[str, float | dict[str, str]]:
    cpu, wall = children_cpu(), time.perf_counter()
    command = [sys.executable, "-m", "ncs", "sweep", *args, "--out", str(out), "--no-record", "--json"]
    done = subprocess.run(command, capture_output=True, text=True, cwd=ROOT, check=False)
    wall, cpu = time.perf_counter() - wall, children_cpu() - cpu
    if done.returncode != 0:
        raise SystemExit(f"{label}: exit {done.returncode}\n{done.stderr[-2000:]}")
    table = json.loads((out / "sweep.json").read_text())
    return {"wall": wall, "cpu": cpu, "sweep_wall": float(table["wall_seconds"]),
            "runs_cpu": sum(float(r["cpu_seconds"]) for r in table["rows"]),
            "digests": {f"{r['channel.gamma']}/{r['seed']}": r["digest"] for r in table["rows"]}}


def grid_parser(doc: str) -> argparse.ArgumentParser:
    """The Fig. (d) sweep's grid as options (tools/bench_sweep_record.py takes the same)."""
    parser = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--gammas", type=int, default=20)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--duration", type=float, default=100.0)
    return parser


def grid_of(a: argparse.Namespace) -> list[str]:
    """`ncs sweep`'s arguments for the grid of `grid_parser`'s options."""
    return ["scenarios/pendulum.toml", "--set", f"channel.gamma=0.01:0.2:{a.gammas}", "--set",
            f"duration={a.duration:g}", "--seeds", str(a.seeds)]


def main() -> None:
    a = grid_parser(__doc__).parse_args()
    grid = grid_of(a)
    tasks = a.gammas * a.seeds
    with tempfile.TemporaryDirectory() as tmp:
        pool = run("pool", [*grid, "-j", "2"], Path(tmp) / "pool")
        cluster = run("cluster", [*grid, "--cluster", "local:2"], Path(tmp) / "cluster")
    same = pool["digests"] == cluster["digests"]
    print(f"{a.gammas} gamma x {a.seeds} seeds x {a.duration:g} s = {tasks} runs, pendulum, no MCAP files")
    for label, r in (("-j 2 (process pool)", pool), ("--cluster local:2", cluster)):
        print(f"  {label:22} wall {r['wall']:6.1f} s (sweep {r['sweep_wall']:6.1f} s), CPU {r['cpu']:6.1f} s "
              f"(in the runs {r['runs_cpu']:6.1f} s)")
    per_wall = (float(cluster["sweep_wall"]) - float(pool["sweep_wall"])) / tasks * 2  # two workers in parallel
    per_cpu = (float(cluster["cpu"]) - float(cluster["runs_cpu"]) - float(pool["cpu"]) + float(pool["runs_cpu"])) / tasks
    print(f"  cluster overhead per task: {per_wall * 1e3:+.0f} ms of worker wall, {per_cpu * 1e3:+.0f} ms of CPU "
          f"outside the runs; start-up {float(cluster['wall']) - float(cluster['sweep_wall']):.1f} s "
          f"against {float(pool['wall']) - float(pool['sweep_wall']):.1f} s")
    print(f"  digests equal: {same}")


if __name__ == "__main__":
    main()
