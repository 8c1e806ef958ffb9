"""The lowest version of every dependency pyproject.toml declares, as pip constraints.

pip has no "lowest" resolution: this pins each of ncs's own dependencies at its declared floor
(`name>=X` -> `name==X`; an exact pin stays as it is), and leaves what they depend on to pip.
.ci/run installs ncs with these in a venv of its own and runs the smoke tests marked `floors`
(tests/test_floors.py), so a floor that does not work fails CI.

    python3 tools/floors.py > floors.txt && pip install -c floors.txt -e .
"""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path

PYPROJECT = Path(__file__).resolve().parent.parent / "pyproject.toml"
# a requirement's name, and its lower bound or exact pin: "numpy>=1.26,<3", "mcap==1.6.0"
REQUIREMENT = re.compile(r"^\s*([A-Za-z0-9][A-Za-z0-9._-]*)\s*(?:\[[^\]]*\])?\s*(.*)$")
FLOOR = re.compile(r"(?:>=|==)\s*([^,;\s]+)")


def floors(pyproject: Path = PYPROJECT) -> list[str]:
    """`name==floor` for every dependency of [project] (not the extras: they are for tests and
    notebooks); a dependency without a floor is an error, since its lowest version is untested."""
    dependencies = tomllib.loads(pyproject.read_text())["project"]["dependencies"]
    out = []
    for requirement in dependencies:
        match = REQUIREMENT.match(requirement)
        floor = FLOOR.search(match.group(2)) if match else None
        if match is None or floor is None:
            raise SystemExit(f"{pyproject}: {requirement!r} declares no lowest version (name>=X)")
        out.append(f"{match.group(1)}=={floor.group(1)}")
    return out


if __name__ == "__main__":
    sys.stdout.write("".join(f"{line}\n" for line in floors()))
