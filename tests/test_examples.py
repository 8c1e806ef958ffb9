"""Every notebook of examples/ (Jupytext percent-format scripts) runs as a script too (`python
examples/NAME.py`, CI-sized unless NCS_FULL=1), in a folder of its own, and writes the files it
promises; each asserts what it shows (every guarantee held, the recording's summary is the run's).
tests/test_notebooks.py runs them as notebooks."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from support import EXAMPLE_TIMEOUT as TIMEOUT
from support import EXAMPLES


def test_the_examples_are_there():
    assert {p.stem for p in EXAMPLES} >= {"rate_against_gamma", "what_timing_is_worth", "own_plant", "own_scheme", "recording"}


@pytest.mark.parametrize("example", EXAMPLES, ids=lambda p: p.name)
def test_an_example_runs_and_writes_what_it_says(example: Path, tmp_path: Path):
    done = subprocess.run([sys.executable, str(example)], cwd=tmp_path, capture_output=True, text=True,
                          timeout=TIMEOUT, check=False, env=dict(os.environ, MPLBACKEND="Agg"))
    assert done.returncode == 0, f"{example.name} exited {done.returncode}:\n{done.stdout[-2000:]}\n{done.stderr[-3000:]}"
    # its first cell's "Writes A and B into the working folder" names the files
    says = re.search(r"Writes (.+?) into the working folder", example.read_text(), re.DOTALL)
    assert says, f"{example.name}: its first cell says what it writes"
    promised = re.findall(r"(\w[\w-]*\.(?:png|csv|mcap|toml))", says.group(1))
    for name in promised:
        assert (tmp_path / name).stat().st_size > 0, f"{example.name} did not write {name}"
