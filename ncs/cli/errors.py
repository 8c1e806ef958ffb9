"""How every `ncs` command ends: one line for a person, and an exit code.

0 the run completed and every guarantee held; 1 the run failed; 2 a user's mistake; 3 the run
completed but broke a guarantee or its plant diverged (0 with --allow-violations); 130 Ctrl-C.
"""

from __future__ import annotations

import re
import sys
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from typing import Any, NoReturn

import click

from ncs.errors import FAILED, INTERRUPTED, OK, USAGE, VIOLATED, RunError, ScenarioError

__all__ = ["FAILED", "INTERRUPTED", "OK", "USAGE", "VIOLATED", "fail", "finish", "located", "reported"]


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


_EVERY = re.compile(r" (at|for) every( delivered)? \w+")  # "N of M receptions" says it already


def _what_broke(broken: Iterable[dict[str, Any]]) -> str:
    """'mode 1 broke A in 3 of 70 receptions and B; ...' from checks (or guarantees, which count)."""
    by_label: dict[str, list[str]] = {}
    for c in broken:
        label, sep, rule = c["name"].partition(": ")
        if not sep:
            label, rule = "the run", c["name"]
        rule = _EVERY.sub("", rule)
        if "violations" in c:
            rule += f" in {c['violations']} of {c['of']} {c['unit']}"
        by_label.setdefault(label, []).append(rule)
    return "; ".join(f"{label} broke {' and '.join(rules)}" for label, rules in by_label.items())


def finish(broken: list[dict[str, Any]], allowed: bool, runs: tuple[int, int] | None = None) -> None:
    """After the summary is printed: exit VIOLATED, saying what broke, unless `allowed` or nothing did.
    `runs` = (runs that broke something, runs) for a sweep."""
    if not broken:
        return
    where = f"in {runs[0]} of {runs[1]} runs, " if runs else ""
    if allowed:
        click.echo(f"ncs: {where}{_what_broke(broken)}; accepted (--allow-violations)", err=True)
        return
    click.echo(f"ncs: {where}{_what_broke(broken)}; exit {VIOLATED} (--allow-violations to accept)", err=True)
    sys.exit(VIOLATED)
