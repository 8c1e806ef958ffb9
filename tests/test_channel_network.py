"""The channel past the paper's assumptions: delay traces, delays past gamma, packet loss.

What must hold: the paper's channel given in the new terms gives today's runs to the bit; a
lossy or late channel runs to its end, counts what it broke, and `ncs up` gives `ncs sim`'s
digest; the window promises stay sound; the recording carries every broken assumption and
`ncs analyze` counts them again.
"""

from __future__ import annotations

import json
import random
import re
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from ncs import scenario
from ncs.errors import ScenarioError
from ncs.network.loss import GilbertElliott
from ncs.plants.model import design_for
from ncs.record.analysis import analyze
from ncs.record.mcap import Recorder
from ncs.roles.channel import ChannelRole
from ncs.roles.dataflow import INPUTS, ORDER
from ncs.roles.estimator import Estimator
from ncs.roles.frames import ControllerFrame, SensorFrame
from ncs.roles.promises import BLOCKED, SensorPromises
from ncs.roles.sensor import SensorRole
from ncs.runtime.local import simulate
from ncs.runtime.roster import make_role
from ncs.scenario import GilbertLoss
from ncs.scheme.trace import parse_trace

from support import ROOT, SCENARIOS, leftovers, ncs, new_run_id, started, up_args, wait_for

LATE_AND_LOSSY = ['channel.delay="trace"', 'channel.trace="traces/markov-load.txt"', "channel.trace_scale=1.5",
                  "channel.loss=0.2"]
GILBERT = ['channel.loss={kind="gilbert", p=0.1, r=0.4, k=0.99, h=0.3}', 'channel.delay={kind="uniform", max=0.2}']


def _digest(name: str, *sets: str) -> str:
    sc, _ = scenario.load(SCENARIOS / name, list(sets))
    return simulate(design_for(sc)).summary.digest


@pytest.mark.parametrize("name", ["pendulum.toml", "scalar.toml", "two-modes.toml"])
def test_the_papers_channel_in_the_new_terms_gives_todays_digest(name: str, tmp_path: Path) -> None:
    gamma = scenario.load(SCENARIOS / name)[0].channel.gamma
    every_gamma = tmp_path / "gamma.txt"
    every_gamma.write_text(f"{gamma!r}\n" * 7)
    assert _digest(name, 'channel.delay="trace"', f'channel.trace="{every_gamma}"') == _digest(name, 'channel.delay="max"')
    assert _digest(name, f'channel.delay={{kind="uniform", max={gamma!r}}}') == _digest(name)
    today = _digest(name)
    assert _digest(name, "channel.loss=0") == today
    assert _digest(name, 'channel.loss={kind="gilbert", p=0, r=1}') == today


def test_a_trace_is_replayed_in_order_scaled_and_cycled(tmp_path: Path) -> None:
    trace = tmp_path / "t.csv"
    trace.write_text("# a comment\nsent,delay\n1,0.02\n2,0.2\n3,0.011\n")
    sc, _ = scenario.load(SCENARIOS / "scalar.toml", ['channel.delay="trace"', f'channel.trace="{trace}"',
                                                      "channel.trace_scale=0.5"])
    design = design_for(sc)
    # d = floor(0.5 delay / dt) - 1 (the encoded t_s may lie a tick before the packet leaves), at least 1
    assert design.delay_trace == (1, 19, 1)
    summary = simulate(design).summary
    sent = summary.modes[0].delay_ticks
    assert set(sent) <= {1, 19} and sent.get(19, 0) >= 1


@pytest.mark.parametrize(("text", "says"), [
    ("0.01\nsoon\n", "line 2: the line is not a number"),
    ("when,late\n0.1,2\n", "line 1: is neither a delay in seconds nor a CSV header with a column named delay"),
    ("delay,x\n0.1,2\nsoon,3\n", "line 3: its delay column is not a number"),
    ("x,delay\n1,0.1\n2\n", "line 3: has 1 columns, no column 2"),
    ("0.01\n-0.2\n", "line 2: the delay -0.2 must be a finite number > 0"),
    ("# nothing\n", "holds no delay"),
])
def test_a_bad_trace_is_refused_naming_the_line(text: str, says: str) -> None:
    with pytest.raises(ValueError, match=says) as refused:
        parse_trace(text, "t.csv")
    assert not {"soon", "when", "late"} & set(re.findall(r"\w+", str(refused.value)))  # what the file holds stays out


def test_a_run_reads_only_the_delays_it_can_draw(tmp_path: Path) -> None:
    """One delay a packet, one packet a channel mode a tick: a run of 10 ticks and one mode reads the
    first 10 delays of a trace of 100,000, and a line past them is never looked at."""
    trace = tmp_path / "long.txt"
    trace.write_text("".join(f"0.0{1 + i % 9}\n" for i in range(100_000)) + "not read\n")
    sc, _ = scenario.load(SCENARIOS / "scalar.toml", ['channel.delay="trace"', f"channel.trace={json.dumps(str(trace))}",
                                                      "duration=0.05"])
    design = design_for(sc)
    assert sc.ticks == 10 and len(design.channel_modes) == 1
    assert design.delay_trace == tuple(max(1, sc.delay_ticks(0.01 * (1 + i % 9))) for i in range(10))


SECRET = "root:$6$Zq1-never-shown-9f:19000:0:99999:7:::"  # the first line of a file such as /etc/shadow


@pytest.mark.parametrize("text", [f"{SECRET}\n0.01\n", f"delay\n{SECRET}\n"], ids=["first-line", "in-column"])
def test_a_trace_that_is_some_other_file_is_named_by_line_never_shown(tmp_path: Path, text: str) -> None:
    """channel.trace may name any file the user can read: the error, and a sweep's tables, say which
    line of it is wrong and why, and nothing of what it holds."""
    secret = tmp_path / "shadow"
    secret.write_text(text)
    trace = ['channel.delay="trace"', f"channel.trace={json.dumps(str(secret))}", "duration=0.5"]
    done = ncs("sim", SCENARIOS / "scalar.toml", *(a for s in trace for a in ("--set", s)), check=False)
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    (line,) = done.stderr.splitlines()
    assert f"{secret}, line " in line and "never-shown" not in line, line
    out = tmp_path / "sweep"
    swept = ncs("sweep", SCENARIOS / "scalar.toml", "--set", "channel.gamma=0.04:0.05:2", *(a for s in trace for a in
                ("--set", s)), "--out", out, "--no-record", check=False)
    assert swept.returncode != 0 and "Traceback" not in swept.stderr, swept.stderr
    tables = [out / "sweep.json", out / "sweep.csv"]
    for seen in (swept.stdout, swept.stderr, *(f.read_text() for f in tables if f.exists())):
        assert "never-shown" not in seen, seen
    assert f"{secret}, line " in (out / "sweep.json").read_text()  # the row says which file and line


def test_a_missing_trace_names_the_key_without_a_traceback(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"channel\.trace = .*cannot read the trace.*traces/shifted-gamma\.csv"):
        design_for(scenario.load(SCENARIOS / "scalar.toml", ['channel.delay="trace"',
                                                             f'channel.trace="{tmp_path / "none.csv"}"'])[0])
    done = ncs("sim", "scalar", "--set", 'channel.delay="trace"', check=False)
    assert done.returncode == 2 and "Traceback" not in done.stderr and 'needs trace = "<file>"' in done.stderr


def test_gilbert_elliott_loses_at_its_stationary_rate_in_bursts() -> None:
    loss = GilbertLoss(kind="gilbert", p=0.05, r=0.25, k=1.0, h=0.0)
    chain = GilbertElliott(loss, random.Random(7))
    lost = [chain() for _ in range(200_000)]
    assert sum(lost) / len(lost) == pytest.approx(loss.rate, rel=0.03)  # p / (p + r) = 1/6
    bursts = [n for n in map(len, "".join("x" if x else " " for x in lost).split()) if n]
    assert sum(bursts) / len(bursts) == pytest.approx(1 / loss.r, rel=0.05)  # a bad state lasts 1/r packets


@pytest.mark.parametrize("sets", [LATE_AND_LOSSY, GILBERT], ids=["trace+loss", "gilbert+past-gamma"])
def test_promises_and_the_sensors_estimate_hold_on_a_bad_channel(sets: list[str]) -> None:
    sc, _ = scenario.load(SCENARIOS / "scalar.toml", [*sets, "duration=8"])
    design = design_for(sc)
    roles = {n: make_role(n, design) for n in ORDER}
    sensor, channel = roles["sensor"], roles["channel"]
    assert isinstance(sensor, SensorRole) and isinstance(channel, ChannelRole)
    promises = SensorPromises(design, sensor)
    controller_xhat = Estimator(design)
    last: dict[str, object] = {}
    quiet: list[tuple[int, int]] = []
    for k in range(sc.ticks):
        for n in ORDER:
            last[n] = roles[n].step(k, {src: None if k < lag else last[src] for src, lag in INPUTS[n].items()})
        frame, ctrl = last["sensor"], last["controller"]
        assert isinstance(frame, SensorFrame) and isinstance(ctrl, ControllerFrame)
        if k > 0:  # the sensor's x^ (at t_k, before jumps at t_k) is the controller's of t_(k-1)+, one tick on
            assert sensor.estimate == controller_xhat.xhat, f"tick {k}"
        controller_xhat.xhat = ctrl.xhat
        controller_xhat.advance()
        promises.check(k, frame)
        assert not any(made < k <= through for made, through in quiet if frame.packets), f"packet at tick {k}"
        quiet = [(m, t) for m, t in quiet if t > k] + [(k, channel.quiet_through(promises.promise(k), BLOCKED))]
    summary = simulate(design).summary
    mode = summary.modes[0]
    assert mode.lost + mode.delays_over_gamma > 0 and mode.retransmissions > 0


def _up_json(name: str, sets: list[str], timeout: float = 120) -> tuple[int, dict[str, object], str]:
    run_id = new_run_id("net")
    args = up_args(run_id, "--json", *[a for s in sets for a in ("--set", s)], scenario=SCENARIOS / name)
    with started(args) as proc:
        out, err = proc.communicate(timeout=timeout)
    assert wait_for(lambda: not leftovers(run_id), 5.0), leftovers(run_id)
    return proc.returncode, json.loads(out), err


@pytest.mark.parametrize(("name", "sets"), [("scalar.toml", [*LATE_AND_LOSSY, "duration=6"]),
                                            ("pendulum.toml", [*GILBERT, "duration=3"])],
                         ids=["scalar-trace+loss", "pendulum-gilbert+past-gamma"])
def test_up_gives_sims_digest_and_counts_on_a_bad_channel(name: str, sets: list[str]) -> None:
    code, up, err = _up_json(name, sets)
    assert "Traceback" not in err
    sc, _ = scenario.load(SCENARIOS / name, sets)
    sim = simulate(design_for(sc)).summary
    assert up["digest"] == sim.digest
    assert code == (3 if sim.broken_while_assumed else 0)
    modes = up["modes"]
    assert isinstance(modes, list)
    assert [(m["lost"], m["delays_over_gamma"], m["retransmissions"]) for m in modes] == \
        [(m.lost, m.delays_over_gamma, m.retransmissions) for m in sim.modes]
    assert sum(m["lost"] for m in modes) > 0 and up["assumptions_broken_at"] is not None
    if name == "scalar.toml":
        assert sum(m["delays_over_gamma"] for m in modes) > 0


def test_the_recording_warns_of_every_broken_assumption_and_analyze_counts_them(tmp_path: Path) -> None:
    sc, text = scenario.load(SCENARIOS / "scalar.toml", [*LATE_AND_LOSSY, "duration=6"])
    design = design_for(sc)
    path = tmp_path / "run.mcap"
    with Recorder(path, design, text) as rec:
        run = simulate(design, [rec.observe], rec.violation).summary
    with path.open("rb") as f:
        events = [json.loads(m.data) for _, _, m in make_reader(f).iter_messages(topics=["/events"])]
    warnings = [e for e in events if e["name"] == "channel" and e["level"] == 3]  # WARNING
    mode = run.modes[0]
    assert len(warnings) == mode.lost + mode.delays_over_gamma > 0 and mode.delays_over_gamma > 0
    assert min(w["line"] for w in warnings) * sc.dt == run.assumptions_broken_at  # a log line's tick
    assert sum("was lost" in w["message"] for w in warnings) == mode.lost
    replayed = analyze(path).summary
    assert replayed.digest == run.digest and replayed.modes == run.modes and replayed.checks == run.checks
    assert replayed.assumptions_broken_at == run.assumptions_broken_at
    assert run.broken and not run.broken_while_assumed  # the guarantees broke only after the channel did


def test_a_lossy_run_says_its_violations_came_only_after_an_assumption_broke_and_exits_0() -> None:
    done = ncs("sim", "scalar", "--set", "channel.loss=0.2", check=False)
    assert done.returncode == 0 and "Traceback" not in done.stderr
    assert "only after an assumption broke" in done.stderr
    assert "channel assumptions BROKEN from t = " in done.stdout


@pytest.mark.parametrize(("kind", "sets"), [("timing", []), ("no-timing", []),
                                            ("periodic", ["scheme.period=0.1", "scheme.bits=4"])])
def test_every_scheme_gives_up_a_lost_packet_and_goes_on(kind: str, sets: list[str]) -> None:
    """The policy is the sensor's, through each scheme's trigger: a lost packet is given up D + 1
    ticks after it left, so no mode waits for ever, and each scheme keeps sending to the end."""
    sc, _ = scenario.load(SCENARIOS / "scalar.toml", [f'scheme.kind="{kind}"', *sets, "channel.loss=0.3",
                                                      "duration=6"])
    result = simulate(design_for(sc))
    run, mode = result.summary, result.summary.modes[0]
    assert mode.lost > 0 and run.delivered == mode.packets - mode.lost
    if kind != "periodic":
        # |z| grows past J while the mode waits (M < A J), so every give-up is followed at once by a
        # retransmission: a mode stuck waiting would send none after its first loss (the last loss may
        # come too close to the end for its give-up)
        assert mode.lost - 1 <= mode.retransmissions <= mode.lost and mode.retransmissions > 0
    else:  # the periodic baseline samples on its schedule: its next sample is no retransmission
        last_sent = result.monitor.stats[0].last_t_s  # a mode stuck waiting would stop sending at its first loss
        assert last_sent is not None and last_sent > sc.duration - 1.0
        assert mode.retransmissions == 0


def test_the_shipped_traces_are_what_their_generator_writes() -> None:
    """Each shipped trace is a seeded draw from the model its header names: rebuilt, it is the same file."""
    done = subprocess.run([sys.executable, str(ROOT / "tools" / "make_traces.py"), "--check"], capture_output=True,
                          text=True, timeout=60, check=False)
    assert done.returncode == 0, done.stderr
    for name in ("traces/shifted-gamma.csv", "traces/markov-load.txt"):
        delays = parse_trace((ROOT / name).read_text(), name)
        assert len(delays) == 1000 and 0.03 < sum(d > 0.05 for d in delays) / len(delays) < 0.1  # a tail past 0.05 s


@pytest.mark.parametrize(("name", "sets", "count"), [
    ("scalar", ['channel.delay="trace"', 'channel.trace="traces/markov-load.txt"'], "delays_over_gamma"),
    ("pendulum", ["channel.loss=0.2"], "lost"),
], ids=["trace-past-gamma", "loss-0.2"])
def test_each_alone_completes_and_counts_in_json(name: str, sets: list[str], count: str) -> None:
    done = ncs("sim", name, *[a for s in sets for a in ("--set", s)], "--json", check=False)
    assert done.returncode in (0, 3) and "Traceback" not in done.stderr
    summary = json.loads(done.stdout)
    assert sum(m[count] for m in summary["modes"]) > 0 and summary["assumptions_broken_at"] is not None
    assert all({"lost", "delays_over_gamma", "retransmissions"} <= set(m) for m in summary["modes"])
