"""How tight the sufficient rate bound is: measured R_s under three disturbances beside the bounds.

    python tools/tightness.py                       # scalar and pendulum, gamma 0.01 0.05 0.1 0.2, 300 s
    python tools/tightness.py --duration 100 --gamma 0.05 0.1

For each scenario and gamma: R_s measured under the uniform disturbance, the worst constant
corner and the closed-loop adversary (the scenario's uniform delays), then g over the
inter-event bound measured from t_s (ncs.scheme.cycle; Lemma le:mine's for a sign-only packet),
the sufficient bound the run obeys (eq. uppertrig1234 x the integer g sent), the real-g bound (eq. inftranrate)
and the data-rate theorem's A/ln 2. Prints a Markdown table.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ncs import scenario
from ncs.paper import cite
from ncs.plants.model import design_for
from ncs.runtime.local import simulate
from ncs.scheme import cycle

ROOT = Path(__file__).resolve().parent.parent
DISTURBANCES = ("uniform", "worst", "adversarial")


def row(name: str, gamma: float, duration: float) -> list[str]:
    rates: dict[str, float] = {}
    for kind in DISTURBANCES:
        sc, _ = scenario.load(ROOT / "scenarios" / f"{name}.toml",
                              [f"channel.gamma={gamma}", f"duration={duration}", f'plant.disturbance.kind="{kind}"'])
        d = design_for(sc)
        summary = simulate(d).summary
        rates[kind] = summary.R_s
        (mode,) = summary.modes
    theory = mode.theory
    (cm,) = d.channel_modes
    from_t_s = cm.g / cycle.inter_event_from_trigger(cm).value
    return [name, f"{gamma:g}", str(mode.g), *(f"{rates[k]:.2f}" for k in DISTURBANCES), f"{from_t_s:.2f}",
            *(f"{theory[cite(label)].value:.2f}" for label in ("uppertrig1234 x g", "inftranrate", "A/ln2"))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", nargs="+", default=["scalar", "pendulum"], help="shipped scenario names")
    parser.add_argument("--gamma", nargs="+", type=float, default=[0.01, 0.05, 0.1, 0.2])
    parser.add_argument("--duration", type=float, default=300.0, help="s of each run (default 300)")
    args = parser.parse_args()
    header = ["scenario", "gamma (s)", "g", "R_s uniform", "R_s worst constant", "R_s adversarial",
              "g over the cycle from t_s (ncs.scheme.cycle)", "bound the run obeys (eq. (16) x g)",
              "real-g bound (eq. (21))", "A/ln 2"]
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for name in args.scenario:
        for gamma in args.gamma:
            print("| " + " | ".join(row(name, gamma, args.duration)) + " |", flush=True)


if __name__ == "__main__":
    main()
