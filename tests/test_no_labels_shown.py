"""The paper's LaTeX labels ('gammma', 'Sufi!!221', 'simrespand', 'practicalstb') stay inside the
code: every text a person reads names the paper's equations, lemmas and figures by the numbers the
compiled paper shows (ncs.paper.cite: 'eq. (3)', 'Proposition 1', 'Fig. 6'). This holds the help
of every command, `ncs theory` (text and the keys and values of its JSON), `ncs sim`'s summary and
its JSON, the checks and bounds a Python caller gets, the errors and warnings of a scenario ncs
refuses or designs with a caveat, and the README and docs/ pages to that.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import click
import pytest
from click.testing import CliRunner
from mcap.reader import make_reader

import ncs
from ncs.cli.main import main

from support import ROOT, tex_labels_in

# shipped scenarios that between them have every kind of channel mode ncs designs and every bound
# of the paper it states: a real mode alone, a complex one, a complex and a real, the pendulum
THEORY = [("scalar",), ("complex",), ("complex-and-real",), ("pendulum",),
          ("scalar", "--set", "scheme.kind=no-timing"), ("scalar", "--set", "scheme.kind=no-timing-stamp"),
          ("scalar", "--set", "scheme.kind=periodic", "--set", "scheme.period=0.1", "--set", "scheme.bits=5")]


def _cli(*args: str) -> str:
    """What `ncs ARGS` prints, stdout and stderr together, run in this process."""
    return CliRunner().invoke(main, list(args), catch_exceptions=False).output


def _commands(group: click.Group, path: tuple[str, ...] = ()) -> Iterator[tuple[str, ...]]:
    """Every command line that names a command, groups' subcommands included: ('sim',), ('fmu', 'check')."""
    ctx = click.Context(group)
    for name in group.list_commands(ctx):
        command = group.get_command(ctx, name)
        yield (*path, name)
        if isinstance(command, click.Group):
            yield from _commands(command, (*path, name))


def _json_keys(value: object) -> Iterator[str]:
    if isinstance(value, dict):
        for key, inner in value.items():
            yield str(key)
            yield from _json_keys(inner)
    elif isinstance(value, list):
        for inner in value:
            yield from _json_keys(inner)


def test_the_label_finder_finds_labels() -> None:
    """The finder the tests below rest on: a label in a text is found, a word that contains one, or an
    English word that is a label without its prefix, is not."""
    for shown in ("Fig. comparision1: the bounds", "g by eq. efkfek!!!45hgree", "uppertrig1234 x efkfek",
                  "eq. loweboundonrho012 admits", "must make A - BK Hurwitz (Proposition practicalstb)",
                  "Write PNG figures (Fig. simrespand (a)-(c))", "(assumption eq. gammma)", '{"Sufi!!221": 1}',
                  "the eq. calculation", "Fig. system"):
        assert tex_labels_in(shown), shown
    assert not tex_labels_in("Fig. 3: sufficient R_s (eq. (21)), Lemma 2, the encoder's calculation, the system")


def test_no_label_in_the_help_of_any_command() -> None:
    commands = list(_commands(main))
    assert {("sim",), ("analyze",), ("theory",), ("fmu", "check")} <= set(commands), commands
    for command in [(), *commands]:
        text = _cli(*command, "--help")
        assert "Usage:" in text, (command, text)
        assert not tex_labels_in(text), f"ncs {' '.join(command)} --help shows {tex_labels_in(text)}:\n{text}"


@pytest.mark.parametrize("args", THEORY, ids=" ".join)
def test_no_label_in_ncs_theory(args: tuple[str, ...]) -> None:
    text = _cli("theory", *args)
    assert "mode 1" in text, text
    assert not tex_labels_in(text), f"ncs theory {' '.join(args)} shows {tex_labels_in(text)}:\n{text}"
    printed = _cli("theory", *args, "--json")
    keys = list(_json_keys(json.loads(printed)))
    assert "equation" in keys
    assert not tex_labels_in(printed), f"ncs theory {' '.join(args)} --json shows {tex_labels_in(printed)}"


@pytest.mark.parametrize("name", ["scalar", "complex-and-real", "pendulum"])
def test_no_label_in_a_run_its_summary_and_its_checks(name: str) -> None:
    sets = ("--set", "duration=1")
    text = _cli("sim", name, *sets)
    assert "digest" in text, text
    assert not tex_labels_in(text), f"ncs sim {name} shows {tex_labels_in(text)}:\n{text}"
    printed = json.loads(_cli("sim", name, *sets, "--json"))
    keys = list(_json_keys(printed))
    assert "theory" in keys and "checks" in keys
    assert not tex_labels_in(json.dumps(printed)), f"ncs sim {name} --json shows {tex_labels_in(json.dumps(printed))}"
    run = ncs.simulate(ncs.load(name, {"duration": 1}))
    equations = [c.equation for c in run.checks] + [b.equation for m in run.summary.modes for b in m.theory.values()]
    assert "eq. (3)" in equations and "Lemma 1" in equations, equations
    shown = [c.name for c in run.checks] + equations + [k for m in run.summary.modes for k in m.theory]
    assert not any(tex_labels_in(s) for s in shown), [s for s in shown if tex_labels_in(s)]


def test_no_label_in_the_warnings_a_recording_holds(tmp_path: Path) -> None:
    """A delay past gamma is a broken assumption of the paper, eq. (3), in the WARNING that
    /events holds for it (what Foxglove's Log panel and `ncs analyze` show), and in the summary."""
    path = tmp_path / "run.mcap"
    text = _cli("sim", "scalar", "--set", 'channel.delay={kind="uniform", max=0.1}', "--set", "duration=3",
                "--record", str(path))
    with path.open("rb") as f:
        warnings = [json.loads(m.data)["message"] for _, _, m in make_reader(f).iter_messages(topics=["/events"])
                    if json.loads(m.data)["level"] == 3]
    assert any("past gamma" in w for w in warnings), warnings
    shown = [text, *warnings]
    assert not any(tex_labels_in(s) for s in shown), [s for s in shown if tex_labels_in(s)]


@pytest.mark.parametrize("name,sets,shown", [
    ("scalar", ("--set", "controller.K=[[0.0]]"), "(Proposition 1)"),
    ("scalar", ("--set", "scheme.J=0.01"), "; Theorem 1"),
    ("pendulum", ("--set", "scheme.disturbance_bound=paper"), "the bounds of Lemma 1 and Lemma 2 are no longer"),
])
def test_no_label_in_the_errors_and_warnings_of_a_scenario(name: str, sets: tuple[str, ...], shown: str) -> None:
    text = _cli("theory", name, *sets)
    assert shown in text, text
    assert not tex_labels_in(text), f"ncs theory {name} {' '.join(sets)} shows {tex_labels_in(text)}:\n{text}"


def test_a_label_given_to_a_bound_or_a_check_is_numbered() -> None:
    """A scheme of one's own may name the paper's equation by its label: what it gives a person is the number."""
    bound = ncs.Bound(name="sufficient packet size (real)", equation="Sufi!!221", value=1.0, unit="bit")
    check = ncs.Check(scope="mode 1", rule="t_c - t_s <= gamma", equation="gammma", violations=0, of=1, unit="packets",
                      detail="")
    assert (bound.equation, bound.to_dict()["equation"]) == ("eq. (20)", "eq. (20)")
    assert (check.equation, check.name, check.to_dict()["equation"]) == ("eq. (3)", "mode 1: t_c - t_s <= gamma (eq. (3))",
                                                                         "eq. (3)")
    assert ncs.Bound(name="mine", equation="my own rule", value=1.0, unit="").equation == "my own rule"


def test_no_label_in_the_readme_or_the_site() -> None:
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    shown = {f"{page.name}:{i}": tex_labels_in(line) for page in pages
             for i, line in enumerate(page.read_text().splitlines(), 1) if tex_labels_in(line)}
    assert not shown, shown
