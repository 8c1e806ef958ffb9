"""The comparison table of docs/compare.md: R_s of each scheme under the scenario's disturbance and the worst one.

    python tools/compare_table.py                                  # scalar and pendulum, 4 gammas, 3 seeds, 20 s
    python tools/compare_table.py --duration 100 --seeds 5 -j 2
    python tools/compare_table.py --scenario pendulum --gamma 0.05:0.2:4

Runs `ncs.compare` on each shipped scenario over channel.gamma (the same as `ncs compare SCENARIO
--set channel.gamma=START:STOP:N --set duration=H --seeds N`), under both disturbances of ncs
compare: the scenario's own (uniform w, uniform delays) and the worst ncs has against each scheme
(ncs.studies.compare.worst_case: the closed-loop adversary and the adversarial channel). Prints the
conditions, then a Markdown table: mean R_s over the seeds with the bits per packet as sent in
brackets (R_s x H / packets: no-timing's packets vary in size; periodic's bits, period and the
floor (D + 1) dt of its period), the data-rate line, whether every seed of no-timing sends more
than every seed of timing, and which of timing and periodic sends less. The whole-run stamp
(no-timing-stamp) is labelled with the H it covers. Every number comes from the runs it makes; it
exits 1 if a run broke a guarantee.
"""

from __future__ import annotations

import argparse
import sys

import ncs
from ncs.studies import compare
from ncs.studies.sweep import parse_axis

SCHEMES = ("timing", "no-timing", "no-timing-stamp", "periodic")


def _cell(c: compare.Comparison, row: compare.CompareRow) -> str:
    """Mean R_s [bits per packet as sent]; periodic's [R every T s; its floor]."""
    if not row.seeds:
        return "-"
    if row.scheme != "periodic":  # a run too short for a packet has no bits per packet
        sent = f"{row.R_s_mean * row.horizon_s / row.packets:.3g}" if row.packets else "no packet"
        return f"{row.R_s_mean:.3g} [{sent}]"
    period = next(r["scheme.period"] for r in c.runs if r[compare.KIND] == "periodic" and r[c.key] == row.value
                  and r[compare.DISTURBANCE] == row.disturbance and not r["error"])
    return f"{row.R_s_mean:.3g} [{row.bits_per_packet} every {period:g} s; {row.label}]"


def _above(c: compare.Comparison, value: float, under: str) -> str:
    """Whether no-timing sends more than timing here for every seed ("yes"), on the mean only
    ("seeds overlap"), or not at all ("no")."""
    timing, blind = c.row("timing", value, under), c.row("no-timing", value, under)
    return ("yes" if blind.R_s_min > timing.R_s_max else "seeds overlap" if blind.R_s_mean > timing.R_s_mean
            else f"no ({blind.R_s_mean - timing.R_s_mean:+.3g})")


def _header(c: compare.Comparison, kind: str) -> str:
    """The scheme's name, with its label when one holds for the whole table (the stamp's H)."""
    labels = {r.label for r in c.rows if r.scheme == kind}
    return f"{kind} ({labels.pop()})" if kind != "periodic" and len(labels) == 1 and "" not in labels else kind


def _fewer(c: compare.Comparison, value: float, under: str) -> str:
    """Which of the paper's scheme and periodic sampling needs fewer bits at this point."""
    timing, periodic = c.row("timing", value, under).R_s_mean, c.row("periodic", value, under).R_s_mean
    return "timing" if timing < periodic else "periodic" if periodic < timing else "equal"


def table(comparisons: list[compare.Comparison]) -> list[str]:
    header = ["plant", "disturbance", "γ (s)", *(_header(comparisons[0], k) for k in SCHEMES), "A/ln 2",
              "no-timing above timing, every seed", "fewer bits: timing or periodic"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for c in comparisons:
        for under in c.disturbances:
            for v in c.values:
                cells = [_cell(c, c.row(k, v, under)) for k in SCHEMES]
                lines.append(f"| {c.scenario} | {under} | {v:.3g} | " + " | ".join(cells)
                             + f" | {c.row('timing', v, under).data_rate:.4g} | {_above(c, v, under)} | "
                               f"{_fewer(c, v, under)} |")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", nargs="+", default=["scalar", "pendulum"], help="shipped scenario names")
    parser.add_argument("--gamma", default="0.01:0.2:4", help="START:STOP:N of channel.gamma (default 0.01:0.2:4)")
    parser.add_argument("--duration", type=float, default=20.0, help="H, s of each run (default 20)")
    parser.add_argument("--seeds", type=int, default=3, help="runs per point (default 3)")
    parser.add_argument("-j", "--jobs", type=int, default=1, help="worker processes (default 1)")
    args = parser.parse_args()
    axis = parse_axis(f"channel.gamma={args.gamma}")
    if axis is None:
        parser.error(f"--gamma {args.gamma!r}: give START:STOP:N")
    comparisons = [ncs.compare(ncs.load(name, {"duration": args.duration}), {axis.key: list(axis.values)},
                               schemes=SCHEMES, seeds=args.seeds, jobs=args.jobs) for name in args.scenario]
    seeds = ", ".join(str(ncs.load(name).seed + i) for name in args.scenario[:1] for i in range(args.seeds))
    print(f"`python tools/compare_table.py --scenario {' '.join(args.scenario)} --gamma {args.gamma} "
          f"--duration {args.duration:g} --seeds {args.seeds}`: runs of H = {args.duration:g} s, seeds {seeds}; "
          "R_s in bit/s, mean over the seeds, bits per packet as sent in brackets; conditions:")
    print()
    for c in comparisons:
        for under in c.disturbances:
            print(f"- {c.scenario}, {under}: {c.row('timing', c.values[0], under).conditions}")
    print()
    print("\n".join(table(comparisons)))
    broken = [(c.scenario, r.disturbance, r.scheme, r.value) for c in comparisons for r in c.rows
              if r.designed and not r.ok]
    print()
    print(f"every run of every scheme held its own guarantees ({sum(len(c.runs) for c in comparisons)} runs)"
          if not broken else f"NOT ok: {broken}")
    sys.exit(1 if broken else 0)


if __name__ == "__main__":
    main()
