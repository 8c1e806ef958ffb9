"""Schemes as plug-ins (ncs.scheme.schemes): `scheme.kind` picks the paper's, a baseline, or a user's
`ncs.Scheme` loaded from a module of its own, and every reader treats them alike."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import ncs
from ncs.errors import ScenarioError
from ncs.scheme import design
from ncs.verdict import guarantees

from support import ROOT, leftovers, ncs_command, ncs_json, new_run_id

SHORT = {"duration": 2.0, "channel.gamma": 0.01}


def test_event_is_the_paper_scheme_under_its_former_name() -> None:
    """A recording made before the schemes had names says kind = "event": the same design and digest."""
    old = ncs.load("scalar", {**SHORT, "scheme.kind": "event"})
    assert old.scheme.kind == "timing"
    assert ncs.simulate(old).summary.digest == ncs.simulate(ncs.load("scalar", SHORT)).summary.digest


@pytest.mark.parametrize(("kind", "message"), [
    ("sampling", 'scheme.kind = \'sampling\': must be one of "timing", "no-timing", "no-timing-stamp", "periodic" or '
                 '"module:Class"'),
    ("no_such_module_here:Mine", "cannot import module 'no_such_module_here'"),
    ("json:JSONDecoder", "module 'json' has no class 'JSONDecoder' that subclasses ncs.Scheme"),
])
def test_a_scheme_that_cannot_be_had_is_named(kind: str, message: str) -> None:
    with pytest.raises(ScenarioError) as caught:  # allowed, so what is wrong with it is what is said
        design.build(ncs.load("scalar", {"scheme.kind": kind}, plugins=[kind.partition(":")[0] or "unused"]))
    assert message in str(caught.value)


def test_each_kind_is_held_to_its_rows_of_the_one_table() -> None:
    sets = {"scheme.period": 0.1, "scheme.bits": 4}
    for kind, extra, rows in [("timing", {}, "real"), ("no-timing", {}, "no-timing"),
                              ("no-timing-stamp", {}, "no-timing-stamp"), ("periodic", sets, "periodic")]:
        run = ncs.simulate(ncs.load("scalar", {**SHORT, "scheme.kind": kind, **extra}))
        expected = [g.rule for g in guarantees.for_kind(rows)] + [guarantees.DIVERGED.rule]
        assert [c.rule for c in run.checks] == expected, kind
        assert run.ok, [c.name for c in run.checks if not c.held]


@pytest.fixture
def user_scheme(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> str:
    """The worked example's scheme as a module in a folder of its own, on PYTHONPATH (as a user puts it)."""
    folder = tmp_path / "mine"
    folder.mkdir()
    shutil.copy(ROOT / "examples" / "own_scheme.py", folder / "tmp_sign_only.py")
    monkeypatch.syspath_prepend(str(folder))
    monkeypatch.setenv("PYTHONPATH", str(folder))
    monkeypatch.setenv("NCS_ALLOW_PLUGINS", "tmp_sign_only")  # its code may run (ncs.plugins)
    yield "tmp_sign_only:SignOnly"
    sys.modules.pop("tmp_sign_only", None)


def test_a_user_scheme_runs_in_sim_and_up_alike_and_is_recorded_and_analyzed(user_scheme: str, tmp_path: Path) -> None:
    sc = ncs.load("scalar", {**SHORT, "scheme.kind": user_scheme})
    sim = ncs.simulate(sc, record=tmp_path / "sim.mcap")
    assert sim.ok and sim.summary.packets > 0
    assert {m.kind for m in sim.summary.modes} == {"sign-only"} and sim.summary.modes[0].g == 1
    assert sim.summary.modes[0].sufficient_rate is not None  # its own theory, beside R_s
    run_id = new_run_id("scheme")
    up = ncs.up(sc, run_id=run_id, record=tmp_path / "up.mcap", join_timeout=60)
    assert not leftovers(run_id)
    assert up.ok and up.summary.digest == sim.summary.digest
    for path in ("sim.mcap", "up.mcap"):
        replayed = ncs.open_recording(tmp_path / path)
        assert replayed.ok and replayed.summary.digest == sim.summary.digest
        assert [c.name for c in replayed.checks] == [c.name for c in sim.checks]
    analyzed = ncs_json("analyze", tmp_path / "up.mcap")  # a process of its own: the module from PYTHONPATH
    assert analyzed["summary"]["digest"] == sim.summary.digest and analyzed["summary"]["ok"]


# a fresh process reads a summary from JSON and prints what its first mode knows of its rate bounds
READ_SUMMARY = """import json, sys
from ncs.scheme.mode_kinds import KINDS
from ncs.verdict.summary import RunSummary
m = RunSummary.from_dict(json.loads(open(sys.argv[1]).read())["summary"]).modes[0]
print(json.dumps([m.kind in KINDS, m.sufficient_rate.value, m.data_rate.value, m.necessary_rate]))
"""


def test_a_user_schemes_summary_reads_back_where_the_scheme_is_not_imported(user_scheme: str, tmp_path: Path) -> None:
    """The summary carries its kind's rate labels, so its rate bounds read back in a process that has
    not imported (and may not import) the scheme; the recording itself is refused there, naming the plug-in."""
    sim = ncs.simulate(ncs.load("scalar", {**SHORT, "scheme.kind": user_scheme}), record=tmp_path / "sim.mcap")
    (tmp_path / "summary.json").write_text(json.dumps(ncs_json("analyze", tmp_path / "sim.mcap")))  # the plug-in allowed
    bare = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NCS_ALLOW_PLUGINS")}
    read = subprocess.run([sys.executable, "-c", READ_SUMMARY, str(tmp_path / "summary.json")], check=False, env=bare,
                          capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert read.returncode == 0, read.stderr
    m = sim.summary.modes[0]
    assert m.sufficient_rate is not None
    assert json.loads(read.stdout) == [False, m.sufficient_rate.value, m.data_rate.value, None]
    refused = subprocess.run(ncs_command("analyze", tmp_path / "sim.mcap"), check=False, env=bare,
                             capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert refused.returncode == 2 and "tmp_sign_only" in refused.stderr and "Traceback" not in refused.stderr
