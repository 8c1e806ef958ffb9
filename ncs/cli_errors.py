"""How every `ncs` command ends on an error: one line for a person, and an exit code."""

from __future__ import annotations

import sys
from typing import NoReturn

import click

from ncs.errors import ScenarioError

USAGE = 2  # a user's mistake: a bad scenario, file or option
FAILED = 1  # the run itself failed: a role died, a stall


def fail(message: str, code: int = USAGE) -> NoReturn:
    click.echo(f"error: {message}", err=True)
    sys.exit(code)


def located(path: str, exc: ScenarioError) -> str:
    """Rules checked after loading (those that need the plant's modes) name the file too."""
    text = str(exc)
    return text if text.startswith(path) else f"{path}: {text}"
