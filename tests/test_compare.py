"""`ncs compare` and `ncs.compare`: the same points through each scheme, each held to its own guarantees.

The thesis it shows: on the same plant, channel, disturbance and seeds, the scheme that reads the
timing of events (the paper's) sends fewer bits per second than the one that does not (no-timing);
each sits at or below its own rate bound over the run. Every point runs under the scenario's
disturbance and under the worst one. CI-sized (2 gamma values x 2 disturbances x 2 seeds x 10 s or
the pendulum's 5 s); NCS_FULL=1 runs the scenarios' own durations.
"""

from __future__ import annotations

import csv
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import ncs
from ncs.errors import ScenarioError
from ncs.studies.compare import format_rows

from support import ROOT
from support import ncs as run_ncs

FULL = os.environ.get("NCS_FULL") == "1"
GAMMAS = "0.05:0.2:2"


@pytest.mark.parametrize("name", ["scalar", "pendulum"])
def test_timing_needs_fewer_bits_than_no_timing_and_each_holds_its_own_bounds(name: str, tmp_path: Path) -> None:
    """Every point under the scenario's disturbance and under the worst one for each scheme, each row
    naming which, what it stands for and the run's length H (on the scalar plant: the command
    docs/compare.md shows)."""
    sets = [] if FULL or name == "pendulum" else ["--set", "duration=10"]
    done = run_ncs("compare", name, "--set", f"channel.gamma={GAMMAS}", "--seeds", "2", *sets, "--json",
                   "--out", tmp_path, timeout=600)
    out = json.loads(done.stdout)
    rows = out["rows"]
    horizon = 10.0 if sets else ncs.load(name).duration
    assert out["disturbances"] == ["scenario", "worst"] and out["horizon_s"] == horizon
    assert {r["scheme"] for r in rows} == {"timing", "no-timing", "periodic"} and len(rows) == 12
    assert {r["disturbance"] for r in rows} == {"scenario", "worst"} and {r["horizon_s"] for r in rows} == {horizon}
    worst = {r["conditions"] for r in rows if r["disturbance"] == "worst"}
    M = ncs.load(name).plant.disturbance.bound
    assert worst == {f"w adversarial, M = {M:g}; delays adversarial up to gamma"}, worst
    assert all(r["ok"] and r["seeds"] == 2 and r["error"] == "" for r in rows), [r for r in rows if not r["ok"]]
    by = {(r["disturbance"], r["scheme"], r["channel.gamma"]): r for r in rows}
    for under, _, gamma in by:
        timing, blind = by[(under, "timing", gamma)], by[(under, "no-timing", gamma)]
        assert blind["R_s_mean"] > timing["R_s_mean"], (under, gamma)  # what the timing of events is worth
        # bits per packet as sent (no-timing's g is its shortest packet; its sizes vary): R_s/packets, same run length
        assert blind["R_s_mean"] / blind["packets"] > timing["R_s_mean"] / timing["packets"], (under, gamma)
        for r in (timing, blind, by[(under, "periodic", gamma)]):
            assert r["R_s_max"] <= r["bound"]  # each scheme's own bound over the run
        for r in (timing, blind):
            assert r["worst_post_ratio"] <= 1  # eq. nt-rate / uppertrig1234 x g
        assert by[(under, "periodic", gamma)]["worst_post_ratio"] is None  # it has no such bound
        # the worst case pushes the event-triggered schemes to more events; periodic's rate is its schedule's
        if under == "worst":
            assert timing["R_s_mean"] > by[("scenario", "timing", gamma)]["R_s_mean"]
            assert by[(under, "periodic", gamma)]["R_s_mean"] == by[("scenario", "periodic", gamma)]["R_s_mean"]
    # the figure, a panel per disturbance with each scheme's curve and bound and the data-rate line,
    # and its numbers as CSV, each naming its disturbance and the conditions
    assert (tmp_path / "compare.png").stat().st_size > 0
    with open(tmp_path / "compare.csv") as f:
        drawn = list(csv.DictReader(f))
    curves = {row["curve"] for row in drawn}
    assert {f"{s} {part} [{u}]" for s in ("timing", "no-timing", "periodic") for part in ("R_s mean", "bound")
            for u in ("scenario", "worst")} <= curves
    assert "data-rate theorem A/ln 2 [worst]" in curves
    assert {row["note"] for row in drawn if row["curve"] == "timing R_s mean [worst]"} == {f"{w}; H = {horizon:g} s"
                                                                                         for w in worst}


def test_an_axis_that_names_no_scenario_key_is_refused_before_anything_runs(tmp_path: Path) -> None:
    """`--set gamma=...` (the `channel.` forgotten) ran nothing and said "all hold" with exit 0."""
    done = run_ncs("compare", "pendulum", "--set", "gamma=0.05:0.1:2", "--out", tmp_path / "out", check=False)
    assert done.returncode == 2, done.stdout
    assert "the axis 'gamma' is no scenario key (did you mean 'channel.gamma'?)" in done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "out").exists()
    with pytest.raises(ScenarioError, match=re.escape("did you mean 'channel.gamma'?")):
        ncs.compare(ncs.load("scalar"), {"chanel.gamma": [0.05]})


def test_a_comparison_of_no_runs_is_not_ok(tmp_path: Path) -> None:
    """Every row without a design: nothing ran, so nothing held."""
    c = ncs.compare(ncs.load("scalar", {"duration": 1.0}), {"channel.gamma": [0.3]},
                    schemes=("sign_only_for_compare:SignOnly",), disturbances=("scenario",))
    assert not c.runs and not c.row("sign_only_for_compare:SignOnly", 0.3).designed
    assert not c.ok
    done = subprocess.run([sys.executable, "-m", "ncs", "compare", "scalar", "--set", "channel.gamma=0.3:0.4:2",
                           "--schemes", "own_scheme:SignOnly", "--allow-plugin", "own_scheme", "--out", str(tmp_path)],
                          capture_output=True, text=True,
                          timeout=120, check=False, env={**os.environ, "PYTHONPATH": str(ROOT / "examples")})
    assert done.returncode == 2 and "nothing ran: no scheme has a design at any point" in done.stderr, done.stderr
    assert (tmp_path / "compare.json").exists()  # what it found is written all the same


def test_a_run_above_its_schemes_own_bound_fails_its_row() -> None:
    """A row whose runs all held their checks is still not ok when R_s passes the bound it shows."""
    from ncs.studies.compare import rows

    def run(R_s: float) -> dict[str, object]:
        return {"disturbance": "scenario", "scheme.kind": "periodic", "channel.gamma": 0.05, "seed": 1,
                "error": "", "ok": True, "R_s": R_s, "duration": 5.0, "packets": 53, "g": "1",
                "max_post_ratio": None, "R_s_bound_finite": 10.73, "R_s_sufficient": 10.53, "data_rate": 8.03,
                "lost": 0, "delays_over_gamma": 0, "assumptions_held": True, "label": ""}

    def row(R_s: float):  # type: ignore[no-untyped-def]
        (r,) = rows([run(R_s)], "channel.gamma", [0.05], ["periodic"], {}, lambda u, v: "w uniform",
                    lambda v: 5.0, ("scenario",))
        return r

    assert row(10.6).ok and row(10.6).bound == 10.73 and row(10.6).error == ""
    over = row(10.8)
    assert not over.ok and "R_s 10.8 bit/s above its own bound 10.73" in over.error


def test_the_periodic_bound_counts_the_sample_at_t0() -> None:
    """`ncs compare scalar --set duration=5` showed periodic R_s 10.6 above its bound R/T = 10.53 with
    "ok yes": a run of H = 5 s samples at 0, T, ..., one sample more than H/T; the bound over the run,
    R (1/T + 1/H), is the one shown and the one the run is held to."""
    c = ncs.compare(ncs.load("scalar", {"duration": 5.0}), schemes=("periodic",), disturbances=("scenario",))
    (r,) = c.rows
    (run,) = c.runs
    assert r.R_s_max > run["R_s_sufficient"]  # above R/T: the start-up sample
    assert r.ok and r.R_s_max <= r.bound == pytest.approx(run["R_s_sufficient"] + int(r.bits_per_packet) / 5.0)
    assert any(ch.rule == "R_s <= R (1/T_p + 1/T)" and ch.held and ch.of == 1 for ch in c.checks)


def test_the_api_gives_typed_rows_and_a_scheme_without_a_design_is_a_row_saying_so() -> None:
    sc = ncs.load("scalar", {"duration": 2.0})
    # Fig. comparision1's plant at gamma = 0.3: e^(A gamma) - e^(A gamma/2) > rho0, no sign-only design
    c = ncs.compare(sc, {"channel.gamma": [0.02, 0.3]}, schemes=("timing", "sign_only_for_compare:SignOnly"),
                    disturbances=("scenario",))
    assert isinstance(c, ncs.Comparison) and [r.value for r in c.rows] == [0.02, 0.3, 0.02, 0.3]
    assert all(isinstance(r, ncs.CompareRow) for r in c.rows)
    assert c.row("timing", 0.02).ok and c.row("sign_only_for_compare:SignOnly", 0.02).ok
    missing = c.row("sign_only_for_compare:SignOnly", 0.3)
    assert not missing.designed and not missing.ok and "too long for the sign bit alone" in missing.error
    assert c.ok  # a point a scheme has no design for is not a failed run
    assert c.row("sign_only_for_compare:SignOnly", 0.02).bits_per_packet == "1"


@pytest.fixture(autouse=True)
def _sign_only_module(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """examples/own_scheme.py as an importable module of its own name."""
    from support import ROOT

    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("NCS_ALLOW_PLUGINS", "sign_only_for_compare")  # its code may run (ncs.plugins)
    (tmp_path / "sign_only_for_compare.py").write_text((ROOT / "examples" / "own_scheme.py").read_text())


def test_a_scheme_name_that_names_no_scheme_is_the_commands_error() -> None:
    with pytest.raises(ScenarioError, match=re.escape("--schemes bogus: scheme.kind = 'bogus': must be one of")):
        ncs.compare(ncs.load("scalar"), schemes=("timing", "bogus"))
    done = run_ncs("compare", "scalar", "--schemes", "timing,timing", check=False)
    assert done.returncode == 2 and "name each scheme once" in done.stderr


def test_a_comparison_over_packet_loss_counts_what_the_channel_broke() -> None:
    """channel.loss as the axis (issue: channels worse than the paper assumes): no loss, every
    assumption holds and every scheme holds its guarantees; at half the packets lost, each row says
    how many it lost and that the assumptions broke, and the table shows it."""
    sc = ncs.load("scalar", {"duration": 5.0})
    c = ncs.compare(sc, {"channel.loss": [0.0, 0.5]}, schemes=("timing", "no-timing"), seeds=2,
                    disturbances=("scenario",))
    for kind in ("timing", "no-timing"):
        clean, lossy = c.row(kind, 0.0), c.row(kind, 0.5)
        assert clean.ok and clean.lost == 0 and clean.assumptions_held == clean.seeds == 2, clean
        assert lossy.lost > 0 and lossy.assumptions_held < lossy.seeds, lossy
        assert lossy.to_dict()["channel.loss"] == 0.5 and lossy.to_dict()["lost"] == lossy.lost
    lines = format_rows(c).splitlines()
    assert "  scenario: w uniform, M = 0.4; delays uniform up to gamma, loss 0.5" in lines
    header = next(line for line in lines if line.startswith("disturbance")).split()
    assert header[-3:] == ["lost", "late", "held"]
