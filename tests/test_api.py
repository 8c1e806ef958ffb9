"""ncs as a notebook uses it: only the names `import ncs` gives, against what the `ncs` command prints.

`ncs.simulate` gives the digest and R_s of `ncs sim --json`; `ncs.up` the same digest; a
recording opened with `ncs.open_recording` the summary of the run that wrote it; every row of
`ncs.sweep(...).to_pandas()` the digest of `ncs.simulate` at its point. Besides: `import ncs`
imports nothing heavy, and each guarantee's rule is written once in the package.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import pytest

import ncs

from support import BROKEN, PENDULUM, ROOT, leftovers, ncs_json, new_run_id, wait_for

SETS = {"duration": 2, "channel.gamma": 0.05}


def test_simulate_gives_the_digest_and_rate_of_ncs_sim() -> None:
    run = ncs.simulate(ncs.load(PENDULUM, SETS))
    printed = ncs_json("sim", PENDULUM, "--set", "duration=2", "--set", "channel.gamma=0.05")
    assert (run.summary.digest, run.summary.R_s) == (printed["digest"], printed["R_s"])
    assert json.loads(json.dumps(run.summary.to_dict())) == printed  # every field, as --json prints it
    assert run.ok and all(c.held for c in run.checks) and run.summary.ticks == 400
    (mode,) = run.summary.modes
    assert mode.kind == "real" and mode.packets == printed["modes"][0]["packets"] > 0
    assert [c.name for c in run.checks] == [c["name"] for c in printed["checks"]]


def test_a_shipped_name_and_overrides_load_as_the_command_does() -> None:
    by_name = ncs.load("pendulum", {"channel.gamma": 0.05, "channel.delay": "max", "seed": 3})
    assert (by_name.channel.gamma, by_name.channel.delay, by_name.seed) == (0.05, "max", 3)
    assert ncs.load("pendulum", ["channel.gamma=0.05", 'channel.delay="max"', "seed=3"]) == by_name
    with pytest.raises(ncs.ScenarioError, match=r"channel\.gama"):
        ncs.load("pendulum", {"channel.gama": 0.05})


def test_up_gives_the_digest_of_simulate() -> None:
    sc = ncs.load(PENDULUM, SETS)
    run_id = new_run_id("api")
    run = ncs.up(sc, run_id=run_id, join_timeout=60)
    assert wait_for(lambda: not leftovers(run_id), 10.0), leftovers(run_id)
    expected = ncs.simulate(sc).summary
    assert run.summary.digest == expected.digest and run.summary.checks == expected.checks
    assert isinstance(run.summary.transport, ncs.Transport) and run.summary.transport.run_id == run_id


def test_open_recording_gives_the_summary_of_the_run(tmp_path) -> None:
    path = tmp_path / "run.mcap"
    run = ncs.simulate(ncs.load(PENDULUM, SETS), record=path, trace=True)
    again = ncs.open_recording(path)
    assert again.summary == run.summary and again.ok and again.recording == path
    table = again.to_pandas()
    assert len(table) == run.summary.ticks and list(table.index) == list(range(run.summary.ticks))
    assert table.equals(run.to_pandas())  # the recording keeps every tick of the trace, to the bit
    assert table["bits1"].astype(bool).sum() == run.summary.packets


def test_a_trace_holds_every_tick_as_arrays() -> None:
    run = ncs.simulate(ncs.load(PENDULUM, SETS), trace=True)
    assert run.trace is not None
    t, x, z = run.trace.t, run.trace.x, run.trace.z
    assert t.shape == (400,) and x.shape == (400, 4) and z.shape == (400, 1)
    assert t[-1] == 399 * 0.005
    assert math.isclose(abs(z).max(), run.summary.modes[0].max_abs_z)
    with pytest.raises(ValueError, match="trace=True"):
        ncs.simulate(ncs.load(PENDULUM, SETS)).to_pandas()


def test_sweep_rows_have_the_digests_of_simulate_at_their_points() -> None:
    sc = ncs.load(PENDULUM, {"duration": 1})
    result = ncs.sweep(sc, {"channel.gamma": [0.02, 0.1]}, seeds=2)
    table = result.to_pandas()
    assert len(table) == 4 and list(table["seed"]) == [1, 2, 1, 2]
    for row in table.itertuples():
        point = ncs.simulate(ncs.load(PENDULUM, {"duration": 1, "channel.gamma": row[1], "seed": row.seed}))
        assert row.digest == point.summary.digest and row.R_s == point.summary.R_s
    assert result.ok and all(c.held for c in result.checks)


def test_theory_gives_the_bounds_ncs_theory_prints() -> None:
    report = ncs.theory(ncs.load(PENDULUM))
    printed = ncs_json("theory", PENDULUM)
    assert report.to_dict() == printed
    (mode,) = report.modes
    assert mode.bound("inftranrate").value == printed["modes"][0]["bounds"][4]["value"]
    assert mode.bound("sufficient R_s (real g)") == mode.bound("inftranrate")  # by its name, or the paper's label
    assert mode.bound("eq. (21)") == mode.bound("inftranrate")  # or its number
    with pytest.raises(KeyError, match=r"has no bound eq\. \(42\); it has .*'sufficient R_s \(real g\)' \(eq\. \(21\)\)"):
        mode.bound("inftranratecomplex")
    run = ncs.simulate(ncs.load(PENDULUM, SETS))
    assert run.summary.modes[0].bound("necessary R_s") == run.summary.modes[0].necessary_rate


def test_import_ncs_loads_nothing_heavy() -> None:
    code = ("import sys, ncs; ncs.__version__; "
            "print(sorted(m for m in ('zenoh', 'fmpy', 'matplotlib', 'pandas', 'ncs.api', 'pydantic') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]" and out.stderr == ""


def test_every_public_name_resolves() -> None:
    assert all(getattr(ncs, name) is not None for name in ncs.__all__)
    with pytest.raises(AttributeError, match="no attribute 'simulat'"):
        ncs.simulat  # noqa: B018


def test_each_guarantee_is_written_once_in_the_package() -> None:
    from ncs.verdict.guarantees import TABLE

    sources = {p: p.read_text() for p in (ROOT / "ncs").rglob("*.py")}
    for g in TABLE:
        quoted = re.compile(re.escape(f'"{g.rule}"'))
        found = [f"{p.relative_to(ROOT)}:{text[:m.start()].count(chr(10)) + 1}"
                 for p, text in sources.items() for m in quoted.finditer(text)]
        assert len(found) == 1, (g.rule, found)
    assert len({g.rule for g in TABLE}) == len(TABLE)


OWN_PLANT = {"name": "own", "duration": 2.0, "seed": 2, "controller": {"K": [[3.0]]}, "channel": {"gamma": 0.05},
             "plant": {"kind": "linear", "A": [[1.5]], "B": [[1.0]], "x0": [0.005], "xhat0": [0.0],
                       "disturbance": {"kind": "uniform", "bound": 0.1}}}


def test_a_plant_of_ones_own_runs_from_a_dict_in_every_runner() -> None:
    """A scenario built in Python (no file): simulate, up (its roles read a file written for the
    run), a sweep and with_overrides agree on every digest."""
    sc = ncs.load(OWN_PLANT)
    assert sc.origin is None and ncs.load(OWN_PLANT, {"channel.gamma": 0.05}) == sc
    digest = ncs.simulate(sc).summary.digest
    run_id = new_run_id("api-own")
    assert ncs.up(sc, run_id=run_id, join_timeout=60).summary.digest == digest
    assert wait_for(lambda: not leftovers(run_id), 10.0), leftovers(run_id)
    rows = ncs.sweep(sc, {"channel.gamma": [0.02, 0.05]}).rows
    assert rows[1]["digest"] == digest
    # each point as `ncs up` in a child process, from the point's validated scenario written as JSON
    assert ncs.sweep(sc, {"channel.gamma": [0.05]}, runner="up").rows[0]["digest"] == digest
    assert rows[0]["digest"] == ncs.simulate(ncs.with_overrides(sc, {"channel.gamma": 0.02})).summary.digest
    with pytest.raises(ncs.ScenarioError, match=r"plant\.xhat0"):
        ncs.simulate(ncs.load(OWN_PLANT, {"plant.x0": [0.05]}))  # |z(0)| above J


@pytest.mark.parametrize("name,sets", [
    ("pendulum", {}),
    ("complex-and-real", {"duration": 3}),
    ("pendulum", {"scheme.kind": "periodic", "scheme.period": 0.11, "scheme.bits": 5, "duration": 2}),
])
def test_a_summary_crosses_json_and_comes_back_the_same(name: str, sets: dict[str, object]) -> None:
    """RunSummary -> JSON -> RunSummary is the identity for every mode kind: non-finite numbers come
    back as floats (a periodic mode's J = inf), delay histograms with int keys, checks typed."""
    from ncs.verdict.report import with_realtime
    from ncs.verdict.summary import RealtimeSummary

    summary = ncs.simulate(ncs.load(name, sets)).summary
    wall = ncs.Check(scope="real time", rule="wall-clock t_c - t_s <= gamma", equation="gammma", violations=1, of=3,
                     unit="packets", detail="longest 0.2 s")
    for s in (summary, with_realtime(summary, RealtimeSummary(lateness_p50=0.0, lateness_p99=1e-3, lateness_max=2e-3,
                                                                lateness_limit=5e-3, packets=3, delay_max=0.2,
                                                                delay_over_gamma=1, checks=(wall,)))):
        back = ncs.RunSummary.from_dict(json.loads(json.dumps(s.to_dict())))
        assert back == s
        assert all(isinstance(b.value, float) for m in back.modes for b in m.theory.values())
    assert not with_realtime(summary, RealtimeSummary(lateness_p50=0.0, lateness_p99=0.0, lateness_max=0.0,
                                                      lateness_limit=5e-3, packets=3, delay_max=0.2,
                                                      delay_over_gamma=1, checks=(wall,))).ok
    kinds = {m.kind for m in summary.modes}
    assert kinds <= {"real", "complex", "periodic"} and all(m.data_rate.value > 0 for m in summary.modes)


def test_each_mode_kinds_rate_labels_name_bounds_it_has() -> None:
    """A sweep's rate columns come from each kind's labels: a renamed bound fails here, not as nan."""
    from ncs.scheme.mode_kinds import KINDS

    for name in ("pendulum", "complex", {"name": "pendulum", "overrides": {"scheme.kind": "periodic",
                                                                           "scheme.period": 0.11, "scheme.bits": 5}}):
        sc = ncs.load(name["name"], name["overrides"]) if isinstance(name, dict) else ncs.load(name)
        for m in ncs.theory(sc).modes:
            labels = [label for label in KINDS[m.kind].rate_labels if label is not None]
            assert labels and all(m.bound(label).unit == "bit/s" for label in labels)


def test_overrides_of_numpy_decimal_fraction_and_bytes_are_taken_where_exact() -> None:
    from decimal import Decimal
    from fractions import Fraction

    import numpy as np

    sc = ncs.load("pendulum", {"channel.gamma": np.float32(0.05), "duration": Decimal("2.5"), "seed": np.int64(3),
                               "dt": Fraction(1, 256), "channel.delay": b"max", "plant.x0": np.array([0.01, 0, 0, 0]),
                               "clock.windows": np.bool_(False), "scheme.rho0": np.float64(0.1)})
    assert sc.channel.gamma == float(np.float32(0.05)) and (sc.duration, sc.seed, sc.dt) == (2.5, 3, 1 / 256)
    assert (sc.channel.delay, sc.plant.x0, sc.clock.windows, sc.scheme.rho0) == ("max", [0.01, 0, 0, 0], False, 0.1)
    for key, value, says in [("channel.gamma", Decimal("0.05"), "no binary floating-point number; give the float 0.05"),
                             ("name", b"\xff", "not UTF-8"), ("duration", 1j, "not a complex")]:
        with pytest.raises(ncs.ScenarioError, match=re.escape(key) + ": .*" + re.escape(says)):
            ncs.load("pendulum", {key: value})


def test_a_recording_path_it_cannot_write_is_a_scenario_error_naming_it(tmp_path) -> None:
    blocked = tmp_path / "a-file"
    blocked.write_text("")
    with pytest.raises(ncs.ScenarioError, match="a-file"):
        ncs.simulate(ncs.load(PENDULUM, SETS), record=blocked / "run.mcap")
    sc = ncs.load(PENDULUM, {**SETS, "record.mcap": str(tmp_path / "{name}-{seed}.mcap")})
    assert ncs.simulate(sc).recording == tmp_path / "pendulum-1.mcap"  # the scenario's own record.mcap


def test_the_recorders_warnings_are_the_monitors_counts_row_by_row(tmp_path) -> None:
    """Each warning on /events names a row of the guarantees table; per row, as many as the run's
    check counts (the recorder hears the run monitor's on_violation, it keeps no monitor of its own)."""
    from mcap.reader import make_reader

    from ncs.record.mcap import EVENTS, WARNING
    from ncs.verdict.guarantees import TABLE

    path = tmp_path / "broken.mcap"
    run = ncs.simulate(ncs.load(PENDULUM, list(BROKEN[1::2])), record=path)  # 5 s: long enough to diverge
    with open(path, "rb") as f:
        warnings = [json.loads(m.data)["message"] for _, _, m in make_reader(f).iter_messages(topics=[EVENTS])
                    if json.loads(m.data)["level"] == WARNING]
    counted = {c.rule: c.violations for c in run.checks if not c.held}
    assert counted and any("diverged" in rule for rule in counted)  # the runaway plant is among them
    for rule, n in counted.items():
        assert sum(f": {rule} broken" in w for w in warnings) == n, rule
    assert all(any(f": {g.rule} broken" in w for g in TABLE) for w in warnings)


@pytest.mark.timeout(180)
def test_a_pool_sweep_from_a_script_without_a_main_guard_says_what_to_do(tmp_path) -> None:
    """Each spawned process imports the script again; its rows fail, saying so, and the table keeps its ok column."""
    script = tmp_path / "unguarded.py"
    script.write_text("import ncs\n"
                      "sc = ncs.load('pendulum', {'duration': 0.5})\n"
                      "table = ncs.sweep(sc, {'channel.gamma': [0.05, 0.1]}, jobs=2).to_pandas()\n"
                      "print(list(table['ok']))\n"
                      "print(table['error'][0])\n")
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=150, cwd=tmp_path,
                          check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    ok, error = done.stdout.splitlines()[:2]
    assert ok == "[False, False]" and 'if __name__ == "__main__":' in error, done.stdout
