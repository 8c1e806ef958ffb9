"""Helpers for the FMU tests: the repository's scenarios, and the ncs command run in-process."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from click.testing import CliRunner, Result

from ncs.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


def ncs(*args: str) -> Result:
    """`ncs ARGS...` in this process; the result's exit_code, stdout and stderr are kept apart."""
    return CliRunner().invoke(main, list(args))


def ncs_json(*args: str) -> dict[str, Any]:
    result = ncs(*args, "--json")
    assert result.exit_code == 0, result.stderr
    return json.loads(result.stdout)
