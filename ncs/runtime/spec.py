"""The run spec: what `ncs up` hands each role it starts, instead of a scenario file to read.

The launcher validates the scenario once (an FMU plant's A and B, linearized once, are part of
it) and writes it, with the text it was read from (the recording keeps that), to a file only
this user can read (0600) in the run's own folder (0700); each local role reads that file. Every
role of a run then runs the scenario the launcher validated, byte for byte, even when the file
is changed or moved while they start, and no role parses TOML. A remote role (`ncs role …
--connect`) reads its own scenario file; the launcher refuses it unless its scenario's hash is
the launcher's (`ncs.runtime.launcher`, the ready handshake).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from ncs.errors import RunError
from ncs.files import open_regular, write_private
from ncs.runtime.roster import scenario_hash
from ncs.scenario import Scenario

FILE = "spec.json"


@dataclass(frozen=True)
class RunSpec:
    scenario: Scenario  # validated, with every --set applied
    text: str  # the scenario file's text, as the launcher read it

    @property
    def hash(self) -> str:
        return scenario_hash(self.scenario)

    def write(self, folder: str | Path) -> Path:
        """The spec's file in `folder`, created 0600; its path."""
        path = Path(folder) / FILE
        # the scenario as its own JSON text: Scenario.model_validate_json reads back the same model
        write_private(path, json.dumps({"scenario": self.scenario.model_dump_json(), "text": self.text}))
        return path

    @classmethod
    def read(cls, path: str | Path) -> RunSpec:
        try:
            with open_regular(path) as file:
                data = json.loads(file.read())
            return cls(Scenario.model_validate_json(data["scenario"]), str(data["text"]))
        except (OSError, ValueError, KeyError, TypeError) as exc:  # pydantic's ValidationError is a ValueError
            raise RunError(f"run spec {path}: cannot read it ({exc}); is its `ncs up` still running?") from None
