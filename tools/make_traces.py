"""Writes the delay traces ncs ships (traces/), each drawn from a published delay model with fixed parameters.

    python tools/make_traces.py           # (re)write traces/*.csv
    python tools/make_traces.py --check   # exit 1 if a file is not what this script writes

Nothing is downloaded: each trace is a seeded draw from the model named in its header (and in
traces/README.md), so it can be rebuilt bit for bit. The parameters are chosen for the shipped
scenarios' gamma (0.05 s): most delays below it, a tail past it. They are not fitted to a link.
"""

from __future__ import annotations

import random
import sys
from collections.abc import Callable
from pathlib import Path

FOLDER = Path(__file__).resolve().parent.parent / "traces"
COUNT = 1000  # delays per trace: cycled by the channel once used up

# shifted gamma (Mukherjee 1994): d = SHIFT + Gamma(shape, scale)
SHIFT, SHAPE, SCALE = 0.010, 2.0, 0.008  # s, 1, s: mean 26 ms, P(d > 50 ms) = 6 e^-5 = 0.04
# Markov-modulated (Nilsson, Bernhardsson and Wittenmark 1998): a chain of network load states stepped per
# packet, each state its own delay law, uniform on an interval here
STATES = {"low": (0.005, 0.020), "medium": (0.015, 0.040), "high": (0.040, 0.120)}  # s
TRANSITIONS = {"low": {"low": 0.90, "medium": 0.10},
               "medium": {"low": 0.10, "medium": 0.80, "high": 0.10},
               "high": {"medium": 0.30, "high": 0.70}}


def shifted_gamma(rng: random.Random) -> list[float]:
    return [SHIFT + rng.gammavariate(SHAPE, SCALE) for _ in range(COUNT)]


def markov_load(rng: random.Random) -> list[float]:
    state, out = "low", []
    for _ in range(COUNT):
        lo, hi = STATES[state]
        out.append(rng.uniform(lo, hi))
        nxt = TRANSITIONS[state]
        state = rng.choices(list(nxt), weights=list(nxt.values()))[0]
    return out


TRACES: dict[str, tuple[str, Callable[[random.Random], list[float]], bool]] = {
    "shifted-gamma.csv": (
        f"shifted-gamma one-way delay, Mukherjee (1994), 'On the dynamics and significance of low frequency "
        f"components of Internet load', Internetworking: Research and Experience 5(4): d = {SHIFT} s + "
        f"Gamma(shape {SHAPE}, scale {SCALE} s), {COUNT} draws, random.Random(1)", shifted_gamma, True),
    "markov-load.txt": (
        "Markov-modulated delay, Nilsson, Bernhardsson and Wittenmark (1998), 'Stochastic analysis and control "
        "of real-time systems with random time delays', Automatica 34(1): a load chain stepped per packet, "
        f"states (s, uniform) {STATES}, transitions {TRANSITIONS}, from low, {COUNT} draws, random.Random(2)",
        markov_load, False),
}


def text(name: str) -> str:
    """A trace file: its provenance as # lines, then a `delay` CSV column or one delay a line."""
    about, draw, csv = TRACES[name]
    seed = 1 + list(TRACES).index(name)
    delays = draw(random.Random(seed))
    header = ["# written by tools/make_traces.py; delays in seconds", f"# model: {about}"]
    return "\n".join([*header, *(["delay"] if csv else []), *(f"{d:.6f}" for d in delays)]) + "\n"


def main(argv: list[str]) -> int:
    check = "--check" in argv
    stale = []
    for name in TRACES:
        path = FOLDER / name
        want = text(name)
        if check:
            if not path.exists() or path.read_text() != want:
                stale.append(name)
        else:
            path.write_text(want)
    if stale:
        print(f"traces not as tools/make_traces.py writes them: {', '.join(stale)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
