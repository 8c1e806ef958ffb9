"""How every `ncs` command ends: one line for a person, and an exit code.

0 the run completed and every guarantee held, or broke one only after the channel broke an
assumption of the paper (a packet lost, a delay past gamma); 1 the run failed; 2 a user's mistake; 3
the run completed but broke a guarantee or its plant diverged while every assumption held (0 with
--allow-violations); 4 `ncs analyze`
of a recording that holds less than the whole run; 130 Ctrl-C, and 128 + the signal's number for
the other signals that stop a run as Ctrl-C does (ncs.cli.signals).
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from typing import TYPE_CHECKING, NoReturn

import click

from ncs.errors import FAILED, INCOMPLETE, INTERRUPTED, OK, USAGE, VIOLATED, RunError, ScenarioError

if TYPE_CHECKING:
    from ncs.verdict.report import Check  # the cli imports the report lazily: `ncs --help` stays fast
    from ncs.verdict.summary import LoopsSummary

__all__ = ["FAILED", "INCOMPLETE", "INTERRUPTED", "OK", "USAGE", "VIOLATED", "fail", "finish", "located", "reported"]


def fail(message: str, code: int = USAGE) -> NoReturn:
    click.echo(f"error: {message}", err=True)
    sys.exit(code)


def located(path: str, exc: ScenarioError) -> str:
    """Rules checked after loading (those that need the plant's modes) name the file too."""
    text = str(exc)
    return text if text.startswith(path) else f"{path}: {text}"


@contextmanager
def reported(scenario_file: str) -> Iterator[None]:
    """Loading and running a scenario: its mistake ends in one line naming the file (exit USAGE),
    a run that fails in its reason (exit FAILED)."""
    try:
        yield
    except ScenarioError as exc:
        fail(located(scenario_file, exc))
    except RunError as exc:
        fail(str(exc), FAILED)


def _what_broke(broken: Iterable[Check]) -> str:
    """'mode 1 broke A in 3 of 70 receptions (its detail) and B in 1 of 1 run (...); plant broke ...',
    from the checks' counts and details."""
    by_scope: dict[str, list[str]] = {}
    for c in broken:
        rule = c.name.removeprefix(f"{c.scope}: ")
        by_scope.setdefault(c.scope, []).append(f"{rule} in {c.violations} of {c.of} {c.unit} ({c.detail}; "
                                                f"{c.assumption_note})")
    return "; ".join(f"{scope} broke {' and '.join(rules)}" for scope, rules in by_scope.items())


def finish_loops(summary: LoopsSummary, allowed: bool) -> None:
    """`finish` of a run of many loops, naming the loops that broke a guarantee (their summary lists them)."""
    bad = [str(n) for n, r in enumerate(summary.loops) if not r.ok]
    finish(summary.broken, allowed, what=f"guarantees broke in loop {', '.join(bad)} of {len(summary.loops)} "
                                         "(see the summary)")


def finish(broken: list[Check], allowed: bool, runs: tuple[int, int] | None = None, what: str = "") -> None:
    """After the summary is printed: exit VIOLATED, saying what broke, unless `allowed`, nothing broke,
    or every violation came only after a channel assumption broke (loss, a delay past gamma: what a
    study of such a channel sets out to see; `broken_while_assumed`, the one rule), which is said and
    exits 0. `runs` = (runs that broke something, runs) for a sweep, whose checks are summed over its runs;
    `what` says what broke instead of the checks one by one (many loops: the summary lists them)."""
    if not broken:
        return
    from ncs.verdict.summary import broken_while_assumed  # lazily, as the report (see above)

    where = f"in {runs[0]} of {runs[1]} runs, " if runs else ""
    what = what or _what_broke(broken)
    if not broken_while_assumed(broken):
        click.echo(f"ncs: {where}{what}; every violation came after a channel assumption broke "
                   f"(a packet lost or a delay past gamma): exit {OK}", err=True)
        return
    if allowed:
        click.echo(f"ncs: {where}{what}; accepted (--allow-violations)", err=True)
        return
    click.echo(f"ncs: {where}{what}; exit {VIOLATED} (--allow-violations to accept)", err=True)
    sys.exit(VIOLATED)
