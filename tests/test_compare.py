"""`ncs compare` and `ncs.compare`: the same points through each scheme, each held to its own guarantees.

The thesis it shows: on the same plant, channel, disturbance and seeds, the scheme that reads the
timing of events (the paper's) sends fewer bits per second than the one that does not (no-timing);
each sits at or below its own rate bound. CI-sized (4 gamma values x 2 seeds x 3 s); NCS_FULL=1 runs
the scenarios' own durations.
"""

from __future__ import annotations

import csv
import json
import os
import re
from pathlib import Path

import pytest

import ncs
from ncs.errors import ScenarioError
from ncs.studies.compare import format_rows

from support import ncs as run_ncs

FULL = os.environ.get("NCS_FULL") == "1"
GAMMAS = "0.01:0.2:4"


@pytest.mark.parametrize("name", ["scalar", "pendulum"])
def test_timing_needs_fewer_bits_than_no_timing_and_each_holds_its_own_bounds(name: str, tmp_path: Path) -> None:
    sets = [] if FULL or name == "pendulum" else ["--set", "duration=10.0"]
    done = run_ncs("compare", name, "--set", f"channel.gamma={GAMMAS}", *sets, "--seeds", "2", "--json",
                   "--out", tmp_path, timeout=600)
    out = json.loads(done.stdout)
    rows = out["rows"]
    assert {r["scheme"] for r in rows} == {"timing", "no-timing", "periodic"} and len(rows) == 12
    assert all(r["ok"] and r["seeds"] == 2 and r["error"] == "" for r in rows), [r for r in rows if not r["ok"]]
    by = {(r["scheme"], r["channel.gamma"]): r for r in rows}
    for gamma in {r["channel.gamma"] for r in rows}:
        timing, blind = by[("timing", gamma)], by[("no-timing", gamma)]
        assert blind["R_s_mean"] > timing["R_s_mean"], gamma  # what the timing of events is worth
        # bits per packet as sent (no-timing's g is its shortest packet; its sizes vary): R_s/packets, same run length
        assert blind["R_s_mean"] / blind["packets"] > timing["R_s_mean"] / timing["packets"]
        for r in (timing, blind):
            assert r["R_s_max"] <= r["bound"] and r["worst_post_ratio"] <= 1  # eq. nt-rate / uppertrig1234 x g
        assert by[("periodic", gamma)]["worst_post_ratio"] is None  # it has no such bound
    # the figure, with each scheme's curve and bound and the data-rate line, and its numbers as CSV
    assert (tmp_path / "compare.png").stat().st_size > 0
    with open(tmp_path / "compare.csv") as f:
        curves = {row["curve"] for row in csv.DictReader(f)}
    assert {f"{s} {part}" for s in ("timing", "no-timing", "periodic") for part in ("R_s mean", "bound")} <= curves
    assert "data-rate theorem A/ln 2" in curves


def test_the_api_gives_typed_rows_and_a_scheme_without_a_design_is_a_row_saying_so() -> None:
    sc = ncs.load("scalar", {"duration": 2.0})
    # Fig. comparision1's plant at gamma = 0.3: e^(A gamma) - e^(A gamma/2) > rho0, no sign-only design
    c = ncs.compare(sc, {"channel.gamma": [0.02, 0.3]}, schemes=("timing", "sign_only_for_compare:SignOnly"))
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
    c = ncs.compare(sc, {"channel.loss": [0.0, 0.5]}, schemes=("timing", "no-timing"), seeds=2)
    for kind in ("timing", "no-timing"):
        clean, lossy = c.row(kind, 0.0), c.row(kind, 0.5)
        assert clean.ok and clean.lost == 0 and clean.assumptions_held == clean.seeds == 2, clean
        assert lossy.lost > 0 and lossy.assumptions_held < lossy.seeds, lossy
        assert lossy.to_dict()["channel.loss"] == 0.5 and lossy.to_dict()["lost"] == lossy.lost
    header = format_rows(c).splitlines()[1].split()
    assert header[-3:] == ["lost", "late", "held"]
