"""`ncs analyze`: guarantees with violation counts that agree with the run's checks; histograms; plots."""

from __future__ import annotations

import json

import pytest

from ncs.record.analysis import analyze, histograms, to_dict

from support import BROKEN, PENDULUM, SCENARIOS, ncs


def test_violation_counts_agree_with_the_runs_own_checks(pendulum_run):
    summary, path = pendulum_run
    a = analyze(path)
    assert [g["ok"] for g in a.guarantees] == [c["ok"] for c in summary["checks"]]
    by_name = {g["name"].split(" (")[0]: g for g in a.guarantees}
    post = next(g for n, g in by_name.items() if "rho0 J" in n)
    assert post["of"] == summary["modes"][0]["receptions"]


def test_a_design_that_breaks_its_guarantees_is_counted(tmp_path):
    # too few bits for the worst disturbance and the longest delay: |z(t_c+)| <= rho0 J breaks by
    # orders of magnitude (the run warns), not by a last bit; analyze counts how often
    path = tmp_path / "broken.mcap"
    sim = json.loads(ncs("sim", str(PENDULUM), "--json", *BROKEN, "--record", str(path), "--allow-violations").stdout)
    mode = sim["modes"][0]
    assert mode["max_post_ratio"] > 10 and mode["post_over"] > mode["receptions"] / 2
    a = analyze(path)
    post = next(g for g in a.guarantees if "rho0 J" in g["name"])
    assert post["violations"] == mode["post_over"] and post["of"] == mode["receptions"] and not post["ok"]
    assert a.summary["ok"] is False and a.summary["digest"] == sim["digest"]


def test_histograms_count_every_packet(pendulum_run):
    summary, path = pendulum_run
    (h,) = histograms(analyze(path))
    assert sum(h["packet_size"].values()) == summary["packets"]
    assert sum(h["delay"]["counts"]) == sum(h["delay_ticks"].values()) == summary["delivered"]
    assert h["delay"]["edges"][-1] == summary["gamma"]


def test_json_has_the_file_summary_guarantees_histograms(pendulum_run):
    _, path = pendulum_run
    d = to_dict(analyze(path))
    assert set(d) == {"file", "summary", "guarantees", "histograms"}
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
    assert json.loads(json.dumps(a.summary)) == run  # as printed: JSON keys are strings
    assert [g["ok"] for g in a.guarantees] == [c["ok"] for c in run["checks"]]
    ncs("analyze", str(path), "--plots", str(tmp_path / "plots"))
    assert len(list((tmp_path / "plots").glob("*.png"))) == 5
