"""The JSON Schemas of every recorded topic use JSON Schema draft 2020-12's keywords only, so a
strict validator takes them: checked here keyword by keyword, and by ajv itself in strict mode
(ajv-cli, which npx fetches from npm's registry on first use and keeps in npm's cache; CI's
machine has node, so there it runs: it is skipped, saying why, only where node is missing)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader

from ncs import scenario
from ncs.record import mcap as record

from support import SCENARIOS

# draft 2020-12's vocabularies (core, applicator, unevaluated, validation, meta-data, format-annotation, content)
KEYWORDS = {
    "$schema", "$id", "$ref", "$anchor", "$dynamicRef", "$dynamicAnchor", "$vocabulary", "$comment", "$defs",
    "prefixItems", "items", "contains", "additionalProperties", "properties", "patternProperties",
    "dependentSchemas", "propertyNames", "if", "then", "else", "allOf", "anyOf", "oneOf", "not",
    "unevaluatedItems", "unevaluatedProperties",
    "type", "const", "enum", "multipleOf", "maximum", "exclusiveMaximum", "minimum", "exclusiveMinimum",
    "maxLength", "minLength", "pattern", "maxItems", "minItems", "uniqueItems", "maxContains", "minContains",
    "maxProperties", "minProperties", "required", "dependentRequired",
    "title", "description", "default", "deprecated", "readOnly", "writeOnly", "examples",
    "format", "contentEncoding", "contentMediaType", "contentSchema",
}
_SCHEMA = {"items", "contains", "additionalProperties", "propertyNames", "if", "then", "else", "not",
           "unevaluatedItems", "unevaluatedProperties", "contentSchema"}  # keywords whose value is a schema
_SCHEMAS = {"prefixItems", "allOf", "anyOf", "oneOf"}  # a list of schemas
_NAMED = {"properties", "patternProperties", "$defs", "dependentSchemas"}  # schemas by name
AJV = ["npx", "--yes", "ajv-cli@5.0.0", "compile", "--spec=draft2020", "--strict=true"]


def unknown_keywords(schema: Any, where: str = "#") -> list[str]:
    """Where `schema` uses a keyword draft 2020-12 does not define (a JSON pointer each)."""
    if isinstance(schema, bool):
        return []
    assert isinstance(schema, dict), where
    found = [f"{where}/{k}" for k in schema if k not in KEYWORDS]
    for key, value in schema.items():
        if key in _SCHEMA:
            found += unknown_keywords(value, f"{where}/{key}")
        elif key in _SCHEMAS:
            found += [bad for i, s in enumerate(value) for bad in unknown_keywords(s, f"{where}/{key}/{i}")]
        elif key in _NAMED:
            found += [bad for name, s in value.items() for bad in unknown_keywords(s, f"{where}/{key}/{name}")]
    return found


@pytest.fixture(scope="module")
def schemas(pendulum_run) -> dict[str, dict[str, Any]]:
    """Every schema a recording writes, by name: a pendulum recording's as written in the file, every
    shipped scenario's (its names and units), a realtime run's /clock/wall and a shared network's."""
    _, path = pendulum_run
    found: dict[str, dict[str, Any]] = {}
    with open(path, "rb") as f:
        for s in make_reader(f).get_summary().schemas.values():
            found[f"pendulum.mcap {s.name}"] = json.loads(s.data)
    for file in sorted(SCENARIOS.glob("*.toml")):
        sc, _ = scenario.load(file, [])
        for topic, schema in record.topic_schemas(sc, record.fields_for(sc)).items():
            found[f"{file.stem} {topic}"] = schema
    found[record.WALL] = record.WALL_SCHEMA
    found.update(record.NETWORK_SCHEMAS)
    return found


def test_every_keyword_of_every_schema_is_json_schemas(schemas):
    assert len(schemas) > 60
    assert {name: bad for name, s in schemas.items() if (bad := unknown_keywords(s))} == {}


def test_the_keyword_check_finds_a_keyword_of_ncss_own():
    # the keyword the schemas once carried: a strict validator refuses it
    assert unknown_keywords({"type": "object", "properties": {"t": {"type": "number", "unit": "s"}}}) == \
        ["#/properties/t/unit"]


def _ajv(*files: str) -> subprocess.CompletedProcess[str]:
    """ajv in strict mode compiling `files` (-s FILE each)."""
    if shutil.which("node") is None or shutil.which("npx") is None:
        pytest.skip("node (with npx) is not installed: ajv, the strict validator, cannot run; the keyword "
                    "check above still holds every schema to draft 2020-12")
    return subprocess.run([*AJV, *(a for f in files for a in ("-s", f))], check=False, capture_output=True,
                          text=True, timeout=300, stdin=subprocess.DEVNULL)


def test_ajv_in_strict_mode_compiles_every_schema(schemas, tmp_path: Path):
    files = []
    for i, schema in enumerate(sorted({json.dumps(s, sort_keys=True) for s in schemas.values()})):
        files.append(str(tmp_path / f"{i}.json"))
        Path(files[-1]).write_text(schema)
    done = _ajv(*files)
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.count(" is valid") == len(files) > 15


def test_ajv_in_strict_mode_refuses_a_keyword_of_ncss_own(tmp_path: Path):
    bad = tmp_path / "unit.json"
    bad.write_text(json.dumps({"type": "object", "properties": {"t": {"type": "number", "unit": "s"}}}))
    done = _ajv(str(bad))
    assert done.returncode != 0 and 'unknown keyword: "unit"' in done.stdout + done.stderr
