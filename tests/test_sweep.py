"""`ncs sweep`: axes, the table's shape, one MCAP per run, and the shape of the paper's Fig. simrespand(d)."""

from __future__ import annotations

import csv
import json

import pytest

from ncs.errors import ScenarioError
from ncs.studies import sweep

from support import PENDULUM, ncs


def test_an_axis_has_n_values_ends_included():
    axis = sweep.parse_axis("channel.gamma=0.01:0.2:20")
    assert axis.key == "channel.gamma" and len(axis.values) == 20
    assert axis.values[0] == 0.01 and axis.values[-1] == pytest.approx(0.2)
    assert sweep.parse_axis("duration=10") is None
    with pytest.raises(ScenarioError, match="START:STOP:N"):
        sweep.parse_axis("channel.gamma=0.01:0.2:many")


@pytest.mark.timeout(180)
def test_a_small_sweep_writes_its_table_runs_and_figure(tmp_path):
    out = tmp_path / "sw"
    done = ncs("sweep", str(PENDULUM), "--set", "channel.gamma=0.02:0.1:3", "--set", "duration=2",
               "--seeds", "2", "-j", "2", "--out", str(out))
    rows = list(csv.DictReader(open(out / "sweep.csv")))
    assert len(rows) == 3 * 2
    assert {(float(r["channel.gamma"]), int(r["seed"])) for r in rows} == \
        {(g, s) for g in (0.02, 0.06, 0.1) for s in (1, 2)}
    table = json.loads((out / "sweep.json").read_text())
    assert len(table["points"]) == 3 and all(p["seeds"] == 2 for p in table["points"])
    assert (out / "rate_vs_gamma.png").stat().st_size > 10_000
    mcaps = sorted((out / "runs").iterdir())
    assert len(mcaps) == 6
    # each run's MCAP replays to the row the sweep wrote for it
    row = rows[0]
    analyzed = json.loads(ncs("analyze", row["mcap"], "--json").stdout)["summary"]
    assert analyzed["digest"] == row["digest"] and repr(analyzed["R_s"]) == row["R_s"]
    assert "6 runs in" in done.stdout


def test_an_invalid_grid_point_fails_before_any_run(tmp_path):
    done = ncs("sweep", str(PENDULUM), "--set", "channel.gamma=0.001:0.1:3", "--out", str(tmp_path / "x"),
               check=False)
    assert done.returncode == 2 and "channel.gamma" in done.stderr and not (tmp_path / "x").exists()


@pytest.mark.timeout(300)
def test_pendulum_rate_crosses_the_data_rate_line_and_stays_under_its_bound(tmp_path):
    """Fig. simrespand(d): R_s below A/ln 2 = 8.03 bit/s at small gamma, above it as gamma grows."""
    out = tmp_path / "fig-d"
    ncs("sweep", str(PENDULUM), "--set", "channel.gamma=0.01:0.2:5", "--set", "duration=40", "--seeds", "3",
        "-j", "2", "--no-record", "--out", str(out), timeout=280)
    table = json.loads((out / "sweep.json").read_text())
    points = table["points"]
    data_rate = points[0]["data_rate"]
    assert data_rate == pytest.approx(8.03, abs=0.01)
    assert points[0]["R_s_max"] < data_rate  # gamma = 0.01
    assert points[-1]["R_s_min"] > data_rate  # gamma = 0.2
    means = [p["R_s_mean"] for p in points]
    assert means[-1] > means[0]
    for row in table["rows"]:
        assert row["R_s"] <= row["R_s_bound_finite"] and row["ok"]


@pytest.mark.timeout(180)
def test_a_complex_mode_sweeps_with_its_own_bounds(tmp_path):
    # a complex mode has eq. inftranratecomplex and 2 Re(A)/ln 2, and no necessary bound
    out = tmp_path / "complex"
    ncs("sweep", "complex-rate", "--set", "channel.gamma=0.05:0.1:2", "--set", "duration=2", "--no-record",
        "--out", str(out))
    rows = list(csv.DictReader(open(out / "sweep.csv")))
    assert len(rows) == 2 and all(r["error"] == "" for r in rows)
    assert all(float(r["R_s_sufficient"]) > 0 and float(r["data_rate"]) > 0 for r in rows)
    assert all(r["R_s_necessary_valid"] == "False" for r in rows)
