"""Writes docs/scenario-keys.md, the reference of every scenario key, from the models of ncs/scenario.py.

    python tools/scenario_keys.py           # (re)write docs/scenario-keys.md
    python tools/scenario_keys.py --check   # exit 1 if the file is not what the models give

Everything in the file comes from the models, so it cannot drift from them: the keys and their
tables, each key's type (its allowed words for a choice), its default, what it means (the field's
description, else the comment on or above its line in ncs/scenario.py) and its rule, which is the
message ncs itself gives for a value that breaks it (each key is validated with a few bad values
and every distinct message kept). The rules that tie keys together are the messages the models'
cross-key validators raise, read from their source. tests/test_scenario_keys.py regenerates the
file and compares; a key with no description or comment fails the tool, so a new key arrives
documented.
"""

from __future__ import annotations

import ast
import inspect
import json
import math
import re
import sys
import textwrap
import types
import typing
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ValidationError
from pydantic.fields import FieldInfo

from ncs import scenario
from ncs.paper import cite_all

OUT = Path(__file__).resolve().parent.parent / "docs" / "scenario-keys.md"
# bad values each key is validated with: every message they draw is a rule of that key
PROBES: dict[str, list[Any]] = {
    "number": [math.nan, math.inf, -1.0, 0.0, 0.5, 1.0, 1e13],
    "whole": [-1, 0, 2**63, 10**9 + 1],
    "vector": [[math.nan], [1e13]],
    "matrix": [[[math.nan]], [[1e13]]],
    "text": ["{x}", "x" * 5000, "/".join(["d"] * 300), "a" * 300],
    "choice": [0, 31, 63, "x"],
}
UNDOCUMENTED: list[str] = []  # keys with neither a description nor a comment, filled by _rows
KEPT = {"value_error", "greater_than", "greater_than_equal", "less_than", "less_than_equal"}


def _options(annotation: Any) -> tuple[Any, bool]:
    """The annotation without `| None`, and whether None was allowed."""
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        optional = len(args) < len(typing.get_args(annotation))
        return (args[0] if len(args) == 1 else typing.Union[tuple(args)]), optional  # noqa: UP007 - built at run time
    return annotation, False


def _bare(annotation: Any) -> Any:
    """The type inside Annotated[...]."""
    return typing.get_args(annotation)[0] if typing.get_origin(annotation) is typing.Annotated else annotation


def _type_name(annotation: Any) -> tuple[str, str]:
    """(how a person writes it in TOML, which probes apply)."""
    t = _bare(annotation)
    origin, args = typing.get_origin(t), typing.get_args(t)
    if origin is Literal:
        return " \\| ".join(json.dumps(a) for a in args), ""
    if origin in (typing.Union, types.UnionType):
        words = " or ".join(_type_name(a)[0] for a in args)
        return words, "choice"
    if origin is list:
        inner = _bare(args[0])
        if typing.get_origin(inner) is list:
            return "matrix (rows of numbers)", "matrix"
        return ("list of numbers", "vector") if inner is float else ("list of names", "")
    if origin is dict:
        return "table of name = number", ""
    if isinstance(t, type) and issubclass(t, BaseModel):
        return f"table {{ {', '.join(t.model_fields)} }}", ""
    return {float: ("number", "number"), int: ("whole number", "whole"), bool: ("true or false", ""),
            str: ("text", "text")}[t]


def _default(field: FieldInfo) -> str:
    if field.is_required():
        return "required"
    value = field.get_default(call_default_factory=True)
    if value is None:
        return "unset"
    if isinstance(value, BaseModel):
        return "the table's defaults"
    if isinstance(value, bool):
        return str(value).lower()
    if value == {}:
        return "{}"
    return f"{value:g}" if isinstance(value, float) else json.dumps(value)


def _comments(model: type[BaseModel]) -> dict[str, str]:
    """Each field's comment in the model's source: on its line, else the block just above it."""
    found: dict[str, str] = {}
    above: list[str] = []
    for line in textwrap.dedent(inspect.getsource(model)).splitlines()[1:]:
        stripped = line.strip()
        if stripped.startswith("#"):
            above.append(stripped.lstrip("# "))
            continue
        match = re.match(r"    (\w+): [^#]*?(?:#\s*(.*))?$", line)
        if match and not line.startswith("     "):
            found[match[1]] = match[2] or " ".join(above)
        above = []
    return found


def _rules(model: type[BaseModel], name: str, kind: str) -> list[str]:
    """Every distinct message ncs gives for the bad values of `kind`, validating `name` alone."""
    rules: list[str] = []
    for probe in PROBES.get(kind, []):
        try:
            model.model_validate({name: probe})
        except ValidationError as exc:
            for error in exc.errors():
                if tuple(error["loc"])[:1] == (name,) and error["type"] in KEPT:
                    # what the probe itself was ("(got 5000 characters)") is no part of the rule
                    message = re.sub(r" \(got [^)]*\)", "", error["msg"].removeprefix("Value error, "))
                    if message not in rules:
                        rules.append(message)
    return rules


def _raised(model: type[BaseModel]) -> list[str]:
    """The messages of the `raise ValueError(...)` in the model's validators, from their source:
    the rules that tie several keys together. An f-string's fields are shown as {expression}."""
    messages = []
    for info in model.__pydantic_decorators__.model_validators.values():
        tree = ast.parse(textwrap.dedent(inspect.getsource(info.func)))
        for node in ast.walk(tree):
            if (isinstance(node, ast.Raise) and isinstance(node.exc, ast.Call)
                    and getattr(node.exc.func, "id", "") == "ValueError" and node.exc.args):
                messages.append(_text(node.exc.args[0]))
    return messages


def _text(node: ast.expr) -> str:
    if isinstance(node, ast.Constant):
        return str(node.value)
    if isinstance(node, ast.JoinedStr):
        return "".join(_field(v) for v in node.values)
    return ast.unparse(node)


def _field(node: ast.expr) -> str:
    """One part of an f-string: its text, a choice of two words ("A or B"), or {expression}."""
    if isinstance(node, ast.Constant):
        return str(node.value)
    value = node.value if isinstance(node, ast.FormattedValue) else node
    if isinstance(value, ast.IfExp) and isinstance(value.body, ast.Constant) and isinstance(value.orelse, ast.Constant):
        return f"{value.body.value} or {value.orelse.value}"
    return "{" + ast.unparse(value).replace("self.", "") + "}"


def _rows(model: type[BaseModel], prefix: str) -> Iterator[tuple[str, list[str]] | str]:
    """A table per model: its rows, then each sub-table's. Yields ('[table]', rows) pairs."""
    comments = _comments(model)
    rows, subtables = [], []
    for name, field in model.model_fields.items():
        annotation, optional = _options(field.annotation)
        key = f"{prefix}{name}"
        meaning = field.description or comments.get(name, "")
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            # the table's own docstring: inspect.getdoc would fall back on pydantic's BaseModel's
            meaning = meaning or inspect.cleandoc(annotation.__dict__.get("__doc__") or "").split("\n")[0]
            subtables.append((key, annotation))
            kind_text = f"table [{key}]" + (" (optional)" if optional else "")
            rows.append(f"| `{key}` | {kind_text} | {_default(field)} | {_cell(meaning)} | see below |")
            continue
        if not meaning:
            UNDOCUMENTED.append(key)
        # a key that is a word or a number, or else a table of its own (channel.delay, channel.loss)
        subtables += [(key, a) for a in typing.get_args(annotation) if isinstance(a, type) and issubclass(a, BaseModel)]
        type_text, kind = _type_name(annotation)
        rules = _rules(model, name, kind)
        rows.append(f"| `{key}` | {type_text} | {_default(field)} | {_cell(meaning)} | "
                    f"{_cell('; '.join(rules)) or '—'} |")
    yield (f"[{prefix.rstrip('.')}]" if prefix else "top level", rows)
    across = _raised(model)
    if across:
        yield "\n".join([f"Rules across the keys of {prefix.rstrip('.') or 'the top level'} (the message names the key):",
                         "", *(f"- `{m}`" for m in across)])
    for key, sub in subtables:
        yield from _rows(sub, f"{key}.")


def _cell(text: str) -> str:
    """A table cell: the paper cited by its numbers, as a reader finds them."""
    return cite_all(text).replace("|", "\\|").replace("\n", " ")


def reference() -> str:
    none = scenario.Disturbance()
    lines = [
        "# Scenario keys",
        "",
        "Every key a scenario file may set, with its default and its rule. Written by",
        "`python tools/scenario_keys.py` from the models in `ncs/scenario.py` (do not edit by hand;",
        "`tests/test_scenario_keys.py` fails when this file and the models differ). A key given with",
        "`--set KEY=VALUE` follows the same rules. The rule column is what ncs answers, one line",
        "naming the key (exit 2), to a value that breaks it; a key not in a table is refused with",
        "the keys allowed there. The rules that need the plant's modes (J above the paper's bound,",
        "|z(0)| < J) are checked when the design is made (`ncs/scheme/design.py`), with the same kind",
        "of message.",
        "",
        "**A key left out takes its default, and some defaults mean \"nothing\".** Without a",
        f"`[plant.disturbance]` table the disturbance is `kind = {json.dumps(none.kind)}` with",
        f"`bound = {none.bound:g}`: M = {none.bound:g}, no disturbance at all, and J and g are designed for",
        "M = 0. Give `plant.disturbance.bound` (the paper's M) for a disturbed plant.",
        "",
    ]
    for item in _rows(scenario.Scenario, ""):
        if isinstance(item, str):
            lines += [item, ""]
            continue
        title, rows = item
        lines += [f"## {title}", "", "| key | type | default | meaning | rule |", "|---|---|---|---|---|", *rows, ""]
    if UNDOCUMENTED:
        raise SystemExit(f"{', '.join(UNDOCUMENTED)}: no description or comment in ncs/scenario.py; "
                         "write what each key means beside it")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    text = reference()
    if "--check" in argv:
        if OUT.read_text() != text:
            print(f"{OUT} differs from the models: run python tools/scenario_keys.py", file=sys.stderr)
            return 1
        return 0
    OUT.write_text(text)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
