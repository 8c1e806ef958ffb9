"""A guarantee is one row of the table (ncs.verdict.guarantees): a row added to it, and nothing else,
is counted by the monitor at its event, checked in the run's summary, reported in its text, and
summed by row in a sweep's totals."""

from __future__ import annotations

import numpy as np
import pytest

import ncs
from ncs.verdict import guarantees
from ncs.verdict.report import combined, format_summary

from support import PENDULUM

SETS = {"duration": 2.0}

# a row of a test's own: |z| at most J/2 every tick, for the real modes: broken on the way up to every trigger
HALF_J = guarantees.Guarantee(key="half_J", rule="|z| <= J/2", label="", unit="ticks", kinds=frozenset({"real"}),
                              event="tick", limit=lambda m: m.cm.J / 2, measure=lambda m, c: abs(c.z),
                              detail=lambda m, t: f"max |z| {t.worst:.6g}, J/2 {t.limit:.6g}")


def test_a_row_added_to_the_table_is_counted_checked_and_reported(monkeypatch: pytest.MonkeyPatch) -> None:
    plain = ncs.simulate(ncs.load(PENDULUM, SETS))
    monkeypatch.setattr(guarantees, "TABLE", (*guarantees.TABLE, HALF_J))
    run = ncs.simulate(ncs.load(PENDULUM, SETS), trace=True)
    assert run.trace is not None
    (check,) = [c for c in run.summary.checks if c.key == "half_J"]
    (cm,) = run.summary.modes
    over = int(np.sum(np.abs(run.trace.z[:, 0]) > cm.J / 2))  # counted from the trace, apart from the monitor
    assert (check.violations, check.of, check.unit) == (over, run.summary.ticks, "ticks") and 0 < over < check.of
    assert check.name == "mode 1: |z| <= J/2" and check.detail == f"max |z| {cm.max_abs_z:.6g}, J/2 {cm.J / 2:.6g}"
    assert not run.summary.ok and check in run.summary.broken
    assert f"FAIL {over:>6} / {check.of:<6} ticks      mode 1: |z| <= J/2: max |z|" in format_summary(run.summary)
    (total,) = [c for c in combined([run.summary.checks, run.summary.checks]) if c.key == "half_J"]
    assert (total.violations, total.of) == (2 * over, 2 * check.of)
    # the other rows and the run are what they are without it
    assert run.summary.digest == plain.summary.digest
    assert [c for c in run.summary.checks if c.key != "half_J"] == list(plain.summary.checks)


def test_a_row_of_a_kind_no_mode_has_adds_no_check(monkeypatch: pytest.MonkeyPatch) -> None:
    periodic_only = guarantees.Guarantee(key="never", rule="|z| <= 0", label="", unit="ticks",
                                         kinds=frozenset({"periodic"}), event="tick", limit=lambda m: 0.0,
                                         measure=lambda m, c: abs(c.z), detail=lambda m, t: "")
    monkeypatch.setattr(guarantees, "TABLE", (*guarantees.TABLE, periodic_only))
    run = ncs.simulate(ncs.load(PENDULUM, SETS))
    assert run.summary.ok and all(c.key != "never" for c in run.summary.checks)
