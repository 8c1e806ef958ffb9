"""`ncs analyze`: the run's checks, by name and with their counts, replayed from its recording; histograms; plots."""

from __future__ import annotations

import json

import pytest

from ncs.record import mcap as record
from ncs.record.analysis import analyze, histograms, to_dict

from support import BROKEN, PENDULUM, SCENARIOS, ncs

POST = "mode 1: |z(t_c+)| <= rho0 J (eq. (14))"
DELAY = "mode 1: t_c - t_s <= gamma (eq. (3))"


def _by_name(checks: list[dict]) -> dict[str, dict]:
    named = {c["name"]: c for c in checks}
    assert len(named) == len(checks), "two checks share a name"
    return named


def test_analyze_gives_the_runs_checks_by_name_with_their_counts(pendulum_run):
    summary, path = pendulum_run
    run = _by_name(summary["checks"])
    assert _by_name(analyze(path).summary.to_dict()["checks"]) == run
    assert all(c["ok"] for c in run.values()), [c for c in run.values() if not c["ok"]]
    assert run[POST]["of"] == summary["modes"][0]["receptions"] > 0
    assert run[DELAY]["of"] == summary["delivered"]
    assert run["mode 1: |z| <= J e^(A gamma) + (M/A)(e^(A gamma) - 1) (Lemma 1)"]["of"] == summary["ticks"]


def _count_in_frames(path, design) -> tuple[int, int, int]:
    """(receptions, receptions above rho0 J, ticks with |z| above its bound), read straight from the
    recorded frames: a count of the test's own beside the monitor's."""
    (cm,) = design.channel_modes
    bound = cm.limits().z
    receptions = over = z_over = 0
    for tick in record.read(path)[1]:
        sensor = tick.frames["sensor"]
        receptions += len(sensor.z_post)
        over += sum(abs(z) > cm.rho0 * cm.J for _, z in sensor.z_post)
        z_over += abs(sensor.z[0]) > bound
    return receptions, over, z_over


def test_a_design_that_breaks_its_guarantees_is_counted(tmp_path):
    # too few bits for the worst disturbance and the longest delay: |z(t_c+)| <= rho0 J breaks by
    # orders of magnitude (the run warns), not by a last bit; analyze counts how often
    path = tmp_path / "broken.mcap"
    sim = json.loads(ncs("sim", str(PENDULUM), "--json", *BROKEN, "--record", str(path), "--allow-violations").stdout)
    mode = sim["modes"][0]
    assert mode["max_post_ratio"] > 10 and mode["post_over"] > mode["receptions"] / 2
    a = analyze(path)
    checks = _by_name(a.summary.to_dict()["checks"])
    assert checks == _by_name(sim["checks"])
    receptions, over, z_over = _count_in_frames(path, a.design)
    post = checks[POST]
    assert (post["violations"], post["of"]) == (over, receptions) == (mode["post_over"], mode["receptions"])
    assert not post["ok"]
    z = checks["mode 1: |z| <= J e^(A gamma) + (M/A)(e^(A gamma) - 1) (Lemma 1)"]
    assert z["violations"] == z_over > 0 and z["of"] == sim["ticks"]
    assert checks[DELAY]["ok"] and checks[DELAY]["of"] == sim["delivered"]  # the channel keeps its bound
    assert a.summary.ok is False and a.summary.digest == sim["digest"]


def test_histograms_count_every_packet(pendulum_run):
    summary, path = pendulum_run
    (h,) = histograms(analyze(path))
    assert sum(h["packet_size"].values()) == summary["packets"]
    assert sum(h["delay"]["counts"]) == sum(h["delay_ticks"].values()) == summary["delivered"]
    assert h["delay"]["edges"][-1] == summary["gamma"]


def test_json_has_the_file_summary_guarantees_histograms(pendulum_run):
    _, path = pendulum_run
    d = to_dict(analyze(path))
    assert set(d) == {"file", "summary", "histograms"}  # the checks, with their counts, are the summary's
    json.dumps(d)  # serializable as printed by --json
    assert d["file"]["messages_per_second"] > 0


def test_plots_are_written(pendulum_run, tmp_path):
    _, path = pendulum_run
    out = tmp_path / "plots"
    done = ncs("analyze", str(path), "--plots", str(out))
    names = {"error.png", "mode.png", "states.png", "delays.png", "packet_sizes.png"}
    assert {p.name for p in out.iterdir()} == names
    for p in out.iterdir():
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000
        assert f"wrote {p}" in done.stdout


def test_a_missing_file_is_an_error_for_people(tmp_path):
    done = ncs("analyze", str(tmp_path / "none.mcap"), check=False)
    assert done.returncode == 2 and "cannot open the recording" in done.stderr and "Traceback" not in done.stderr


@pytest.mark.parametrize("name,sets", [
    ("complex.toml", ["duration=20"]),
    ("two-modes.toml", ["duration=20"]),
    ("pendulum.toml", ["scheme.kind=\"periodic\"", "scheme.period=0.11", "scheme.bits=5"]),
])
def test_every_kind_of_run_replays_exactly_and_plots(name, sets, tmp_path):
    """Complex modes, several modes and the periodic baseline record and analyze like the pendulum."""
    path = tmp_path / "run.mcap"
    args = [a for s in sets for a in ("--set", s)]
    run = json.loads(ncs("sim", str(SCENARIOS / name), "--json", *args, "--record", str(path)).stdout)
    a = analyze(path)
    assert json.loads(json.dumps(a.summary.to_dict())) == run  # as printed: JSON keys are strings
    assert _by_name(a.summary.to_dict()["checks"]) == _by_name(run["checks"])
    ncs("analyze", str(path), "--plots", str(tmp_path / "plots"))
    assert len(list((tmp_path / "plots").glob("*.png"))) == 5


@pytest.mark.parametrize("every", [1, 10])
def test_a_trace_changed_since_the_run_names_the_tick_that_differs(tmp_path, every):
    """`ncs analyze` reads the delay trace again from the recorded path: changed, the recording's
    first reception the new delays do not give is named, exit 2, in one line."""
    trace = tmp_path / "trace.csv"
    trace.write_text((SCENARIOS.parent / "traces" / "shifted-gamma.csv").read_text())
    path = tmp_path / "run.mcap"
    ncs("sim", SCENARIOS / "scalar-trace.toml", "--set", f"channel.trace={json.dumps(str(trace))}", "--set",
        "duration=2", "--set", f"record.every={every}", "--record", path, "--allow-violations")
    trace.write_text("delay\n" + "0.2\n" * 1000)  # every delay past gamma: packets arrive 40 ticks later
    done = ncs("analyze", path, check=False)
    assert done.returncode == 2, done.stderr
    (line,) = done.stderr.splitlines()
    assert line.startswith(f"error: {path}: tick ") and " differs from the run " in line, line
    assert f"channel.trace = {trace}) changed since the run" in line, line
