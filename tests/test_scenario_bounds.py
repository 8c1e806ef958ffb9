"""Every scenario value is bounded: a hostile or mistyped value is refused with one line naming
its key (exit 2), never a traceback, a run without end or a memory blow-up."""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from ncs.errors import ScenarioError

from support import LINEAR_SCENARIOS, ROOT, SCENARIOS, load, ncs

REFUSED = [  # (--set lines, the key the message names)
    (["channel.gamma=1e6"], "channel.gamma"),
    (["channel.gamma=1e12"], "channel.gamma"),
    (["channel.gamma=1e300"], "channel.gamma"),
    (['plant.disturbance.kind="sine"', "plant.disturbance.frequency=inf"], "plant.disturbance.frequency"),
    (["plant.disturbance.bound=nan"], "plant.disturbance.bound"),
    (["controller.K=[[1e308, -2.04, 20.36, 3.93]]"], "controller.K[0][0]"),
    (["plant.A=[[0, 1, 0, 0], [0, -0.18, 2.67, 0], [0, 0, 0, 1], [0, -0.45, 1e300, 0]]"], "plant.A[3][2]"),
    (["name=" + "[" * 30_000 + "]" * 30_000], "--set name"),
    (['record.mcap="' + "a/" * 2000 + 'x.mcap"'], "record.mcap"),
    (['record.mcap="{seed:>999999999}"'], "record.mcap"),
    (['record.mcap="{name.__class__}"'], "record.mcap"),
    (['record.mcap="{name!r}"'], "record.mcap"),
    (['record.mcap="{run}"'], "record.mcap"),
    (['record.mcap="' + "x" * 300 + '.mcap"'], "record.mcap"),
    (["duration=1e12"], "duration"),
    (["dt=1e-12", "channel.gamma=1e-11"], "duration"),
    (["seed=-1"], "seed"),
]


@pytest.mark.parametrize(("overrides", "key"), REFUSED, ids=[k for _, k in REFUSED])
def test_refused_in_process_naming_the_key(overrides: list[str], key: str) -> None:
    from ncs.plants.model import design_for

    with pytest.raises(ScenarioError, match=key.replace("[", r"\[")) as caught:
        design_for(load("pendulum.toml", *overrides))
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize(("overrides", "key"), REFUSED[:3] + REFUSED[7:11] + REFUSED[14:15],
                         ids=[k for _, k in REFUSED[:3] + REFUSED[7:11] + REFUSED[14:15]])
def test_refused_by_the_cli_with_exit_2(overrides: list[str], key: str) -> None:
    args = [a for o in overrides for a in ("--set", o)]
    done = ncs("sim", SCENARIOS / "pendulum.toml", *args, timeout=60, check=False)
    assert done.returncode == 2, done.stderr
    assert "Traceback" not in done.stderr
    assert key in done.stderr and len(done.stderr.strip().splitlines()) == 1


def test_max_ticks_lets_a_long_run_through_when_meant() -> None:
    assert load("pendulum.toml", "duration=1e7", "max_ticks=3000000000").ticks == 2 * 10**9


def test_deeply_nested_file_and_huge_file_refused(tmp_path: Path) -> None:
    deep = tmp_path / "deep.toml"
    deep.write_text("name = " + "[" * 100_000 + "]" * 100_000 + "\n")
    huge = tmp_path / "huge.toml"
    huge.write_text("# " + "x" * (11 * 2**20) + "\n")
    for file, rule in ((deep, "nested too deeply"), (huge, "larger than 1 MB")):
        with pytest.raises(ScenarioError, match=rule):
            load(str(file))


# ---- the fuzz test: mutations of the shipped linear scenarios -----------------------------------

LINEAR = LINEAR_SCENARIOS
BATCH = 50
PER_MUTATION = 60  # s before a mutation counts as a hang (a 200-tick run takes well under 1 s)
MEMORY = 2 * 2**30  # bytes of address space for each batch


def _leaves(data: Any, path: tuple[str, ...] = ()) -> list[tuple[tuple[str, ...], Any]]:
    if isinstance(data, dict):
        return [leaf for k, v in data.items() for leaf in _leaves(v, (*path, k))]
    return [(path, data)]


def _hostile(rng: random.Random, value: Any) -> Any:
    """One mutation of a value: scaled by 10^±k, inf, nan, negated, a huge int, a wrong type,
    deep nesting, a long string or a bad template."""
    number = value if isinstance(value, (int, float)) and not isinstance(value, bool) else rng.random()
    choices = [
        lambda: number * 10.0 ** rng.choice([-300, -12, -6, -3, 3, 6, 12, 300]),
        lambda: rng.choice([float("inf"), float("-inf"), float("nan")]),
        lambda: -number if number else -1.0,
        lambda: rng.choice([2**63, 10**30, -(10**30), 0]),
        lambda: rng.choice(["", "x", True, {"a": 1}, [], [[1.0]]]),
        lambda: [[[[[[[[[[[[[[1.0]]]]]]]]]]]]]],
        lambda: "s" * rng.choice([300, 5000, 10**6]),
        lambda: rng.choice(["{seed:>999999999}", "{name.__class__}", "{0}", "{", "}{", "{name!r}", "a/" * 3000]),
        lambda: [_hostile(rng, v) for v in value] if isinstance(value, list) and value else [number] * 50,
    ]
    return rng.choice(choices)()


def _mutations(count: int, seed: int) -> list[tuple[str, list[str]]]:
    """(scenario, --set lines) pairs; every value is written as JSON, which TOML reads (inf/nan too)."""
    import tomllib

    rng = random.Random(seed)
    out = []
    for _ in range(count):
        name = rng.choice(LINEAR)
        leaves = _leaves(tomllib.loads((SCENARIOS / name).read_text()))
        extra = [(("record", "mcap"), "run.mcap"), (("plant", "disturbance", "frequency"), 1.0), (("max_ticks",), 10)]
        sets = []
        for path, value in rng.sample(leaves + extra, rng.choice([1, 1, 2, 3])):
            v = _hostile(rng, value)
            text = json.dumps(v).replace("Infinity", "inf").replace("NaN", "nan")
            sets.append(f"{'.'.join(path)}={text}")
        out.append((name, sets))
    return out


CHILD = r'''
import json, resource, signal, sys, traceback
resource.setrlimit(resource.RLIMIT_AS, ({memory}, {memory}))
from ncs import scenario
from ncs.errors import ScenarioError
from ncs.plants.model import design_for
from ncs.runtime.local import simulate

class Hang(Exception):
    pass

def alarm(*_):
    raise Hang()

signal.signal(signal.SIGALRM, alarm)
results = []
for name, sets in json.load(sys.stdin):
    signal.alarm({per})
    try:
        sc, _ = scenario.load("{folder}/" + name, sets)
        sc = scenario.load("{folder}/" + name, sets + ["duration=%r" % (200 * sc.dt), "record.mcap=''"])[0]
        design = design_for(sc)
        simulate(design)
        results.append(["ran", ""])
    except ScenarioError as exc:
        results.append(["refused", str(exc).splitlines()[0][:200]])
    except BaseException as exc:
        results.append([type(exc).__name__, traceback.format_exc()[-1500:]])
    finally:
        signal.alarm(0)
print(json.dumps(results))
'''


def _run_batch(batch: list[tuple[str, list[str]]]) -> list[list[str]]:
    code = CHILD.format(memory=MEMORY, per=PER_MUTATION, folder=SCENARIOS)
    done = subprocess.run([sys.executable, "-c", code], input=json.dumps(batch), capture_output=True, text=True,
                          timeout=PER_MUTATION * len(batch) + 60, cwd=ROOT, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    results: list[list[str]] = json.loads(done.stdout)
    return results


def test_fuzzed_scenarios_are_refused_or_run() -> None:
    count = 3000 if os.environ.get("NCS_FUZZ_FULL") == "1" else 300
    mutations = _mutations(count, seed=20261215)
    outcomes: dict[str, int] = {}
    failures = []
    for start in range(0, len(mutations), BATCH):
        batch = mutations[start:start + BATCH]
        for (name, sets), (kind, detail) in zip(batch, _run_batch(batch)):
            outcomes[kind] = outcomes.get(kind, 0) + 1
            if kind not in ("ran", "refused"):
                failures.append(f"{name} {[s[:80] for s in sets]}: {kind}\n{detail}")
    print(f"fuzz outcomes over {count} mutations: {outcomes}")
    assert not failures, f"{len(failures)} mutations crashed or hung:\n" + "\n\n".join(failures[:5])


def test_a_record_option_is_checked_like_record_mcap(tmp_path: Path) -> None:
    # --record never goes through the scenario's validation: the same rule, without formatting it
    done = ncs("sim", "pendulum", "--set", "duration=1", "--record", str(tmp_path / "{seed:>999999999}.mcap"),
               check=False)
    assert done.returncode == 2 and "unknown or malformed placeholder" in done.stderr
    assert "Traceback" not in done.stderr and not list(tmp_path.iterdir())
