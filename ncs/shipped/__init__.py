"""What ncs ships besides its code: the C sources of its FMUs, its scenarios and delay traces, as package data.

The files live in the repository's top-level fmus/, scenarios/ and traces/ folders; ncs/shipped/fmus,
ncs/shipped/scenarios and ncs/shipped/traces are symlinks to them. So a checkout, an editable install and a wheel (into
which setuptools copies the files themselves) all find them here, as folders on disk: gcc reads
the FMU sources by path.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

from ncs.errors import RunError

SCENARIO_SUFFIX = ".toml"


def folder(name: str) -> Path:
    """A shipped folder, "fmus", "scenarios" or "traces", as a path on disk."""
    found = files(__name__) / name
    if not isinstance(found, Path):  # ncs imported from a zip archive: no path for gcc to read
        raise RunError(f"ncs's shipped {name} are inside an archive ({found}), not files on disk; "
                       "install ncs with pip")
    return found


def scenario_names() -> list[str]:
    """The shipped scenarios, each named by its file's stem (`pendulum` for pendulum.toml)."""
    return sorted(p.stem for p in folder("scenarios").glob(f"*{SCENARIO_SUFFIX}"))


def scenario(name: str) -> Path | None:
    """The file of the shipped scenario `name`, or None when ncs ships none of that name."""
    return folder("scenarios") / f"{name}{SCENARIO_SUFFIX}" if name in scenario_names() else None


def description(name: str) -> str:
    """The shipped scenario `name` in one line: the first line of the comment its file opens with
    (every shipped scenario opens with a one-line sentence saying what it is)."""
    path = scenario(name)
    if path is None:
        raise RunError(f"ncs ships no scenario {name!r}")
    first = path.read_text().splitlines()[0] if path.stat().st_size else ""
    return first.removeprefix("#").strip() if first.startswith("#") else ""


def trace_names() -> list[str]:
    """The shipped delay traces, each as a scenario names it: "traces/<file>"."""
    return sorted(f"traces/{p.name}" for p in folder("traces").iterdir() if p.suffix in (".csv", ".txt"))


def trace(name: str) -> Path | None:
    """The file of the shipped delay trace `name` ("traces/<file>"), or None when ncs ships none of that name."""
    folder_name, _, file = name.partition("/")
    if folder_name != "traces" or not file or "/" in file:
        return None
    return folder("traces") / file if name in trace_names() else None
