"""A scenario and a recording are data (ncs.plugins): a "module:Class" in one imports its module only
when it is an installed plug-in or the user allowed it by name, never from the current folder implicitly; and a kind of
mode is held to rows of the guarantee table, or refused as its class is made (ncs.scheme.mode_kinds).

Each code-running case is a module whose import writes a marker file: the marker must not appear."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import types
from pathlib import Path
from typing import Any, ClassVar

import pytest

import ncs
from ncs.errors import ScenarioError
from ncs.record import mcap as record
from ncs.scheme.mode_kinds import RealMode

from support import ROOT, SCENARIOS, SIGN_ONLY_CLASSES, leftovers, ncs_command, new_run_id

SIGN_ONLY = (ROOT / "examples" / "own_scheme.py").read_text()
SETS = ["channel.gamma=0.01", "duration=1"]  # the sign bit's gamma


def _marker_module(folder: Path, name: str, marker: Path, source: str = SIGN_ONLY) -> Path:
    """`folder/name.py`: the worked example's scheme, whose import first writes `marker`."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.py"
    future = "from __future__ import annotations\n"
    head, _, body = source.partition(future)
    path.write_text(f"{head}{future}from pathlib import Path\nPath({str(marker)!r}).write_text('imported')\n{body}")
    return path


def _scenario(folder: Path, kind: str) -> Path:
    """A copy of the scalar scenario whose scheme.kind is `kind`."""
    path = folder / "named.toml"
    path.write_text((SCENARIOS / "scalar.toml").read_text().replace("[scheme]\n", f'[scheme]\nkind = "{kind}"\n'))
    return path


def _run(args: list[str], cwd: Path, **env: str) -> subprocess.CompletedProcess[str]:
    clean = {k: v for k, v in os.environ.items() if k not in ("NCS_ALLOW_PLUGINS", "PYTHONPATH")}
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=240, check=False,
                          env={**clean, **env})


def _sets(kind: str) -> list[str]:
    return [a for s in [f'scheme.kind="{kind}"', *SETS] for a in ("--set", s)]


def _refused(done: subprocess.CompletedProcess[str], module: str) -> None:
    """Exit 2, one line that names the key, the module and how to allow it, no traceback."""
    assert done.returncode == 2, (done.returncode, done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    assert "scheme.kind" in lines[0] and f"module {module!r}" in lines[0], lines[0]
    assert f"--allow-plugin {module}" in lines[0] and "nothing of it was imported" in lines[0], lines[0]


# ---- 1. loading runs no code unless the user said so ----------------------------------------------

@pytest.mark.parametrize("how", ["python -m ncs", "python -c", "PYTHONPATH with an empty entry"])
def test_a_module_in_the_current_folder_named_by_a_scenario_is_not_imported(how: str, tmp_path: Path) -> None:
    marker = tmp_path / "marker"
    _marker_module(tmp_path, "tmp_here_scheme", marker)
    args = ["sim", "scalar", *_sets("tmp_here_scheme:SignOnly")]
    if how == "python -m ncs":
        done = _run(ncs_command(*args), tmp_path)
    elif how == "python -c":
        done = _run([sys.executable, "-c", "import sys; from ncs.cli.main import entry; sys.argv[1:] = "
                     f"{args!r}; entry()"], tmp_path)
    else:
        done = _run([str(Path(sys.executable).parent / "ncs"), *args], tmp_path, PYTHONPATH=f"{os.pathsep}/nowhere")
    _refused(done, "tmp_here_scheme")
    assert not marker.exists()


@pytest.mark.parametrize("command", ["sim", "up"])
@pytest.mark.timeout(300)
def test_a_module_allowed_by_name_is_imported_from_the_current_folder_by_every_role(command: str,
                                                                                   tmp_path: Path) -> None:
    """A notebook's or a script's own scheme beside it: naming it is the user's word, and the roles of
    `ncs up` (which start with the current folder off sys.path) are given the folder it came from."""
    marker = tmp_path / "marker"
    _marker_module(tmp_path, "tmp_here_scheme", marker)
    args = [command, "scalar", *_sets("tmp_here_scheme:SignOnly"), "--allow-plugin", "tmp_here_scheme", "--json"]
    if command == "up":
        args += ["--run-id", (run_id := new_run_id("here")), "--join-timeout", "60"]
    done = _run(ncs_command(*args), tmp_path)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["ok"] and marker.exists() and {m["kind"] for m in summary["modes"]} == {"sign-only"}
    if command == "up":
        assert summary["digest"] == json.loads(_run(ncs_command("sim", *args[1:-4]), tmp_path).stdout)["digest"]
        assert not leftovers(run_id)


def test_an_installed_module_named_by_a_scenario_file_is_not_imported(tmp_path: Path) -> None:
    """venv.__main__ makes a virtualenv in the current folder when imported: the console script refuses it."""
    scenario = _scenario(tmp_path, "venv.__main__:X")
    done = _run([str(Path(sys.executable).parent / "ncs"), "sim", str(scenario), "--set", "duration=1"], tmp_path)
    _refused(done, "venv.__main__")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["named.toml"]


def test_ncs_load_refuses_what_it_was_not_allowed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    marker = tmp_path / "marker"
    _marker_module(tmp_path / "site", "tmp_lib_scheme", marker)
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    sc = ncs.load("scalar", {"scheme.kind": "tmp_lib_scheme:SignOnly", "channel.gamma": 0.01, "duration": 1.0})
    with pytest.raises(ScenarioError, match=r"plugins=\[\"tmp_lib_scheme\"\]"):
        ncs.simulate(sc)
    assert not marker.exists()


def _rewritten(source: Path, target: Path, old: str, new: str) -> None:
    """A copy of a recording with `old` replaced by `new` in its scenario, and its metadata's SHA-256
    (ncs.check) recomputed, as anyone can: the file reads as whole and unaltered."""
    from mcap.records import Channel, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader
    from mcap.writer import Writer

    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    written: dict[str, dict[str, str]] = {}
    with open(source, "rb") as src, open(target, "wb") as dst:
        writer = Writer(dst)
        writer.start(profile="", library="rewriter")
        for r in StreamReader(src).records:
            if isinstance(r, Schema):
                schemas[r.id] = writer.register_schema(r.name, r.encoding, r.data)
            elif isinstance(r, Channel):
                channels[r.id] = writer.register_channel(r.topic, r.message_encoding, schemas.get(r.schema_id, 0),
                                                         r.metadata)
            elif isinstance(r, Message):
                writer.add_message(channels[r.channel_id], r.log_time, r.data, r.publish_time, r.sequence)
            elif isinstance(r, Metadata):
                data = dict(r.metadata)
                if r.name == "ncs.scenario":
                    data = {k: v.replace(old, new) for k, v in data.items()}
                if r.name == record.CHECK:
                    names = json.loads(data["of"])
                    data["sha256"] = record._metadata_hash({n: written[n] for n in names})
                written[r.name] = data
                writer.add_metadata(r.name, data)
        writer.finish()


def test_a_rewritten_recording_runs_no_code_and_says_what_it_did_not_import(tmp_path: Path,
                                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    site, marker = tmp_path / "site", tmp_path / "marker"
    _marker_module(site, "tmp_rec_scheme", tmp_path / "made-while-recording", SIGN_ONLY)
    _marker_module(site, "tmp_evil_scheme", marker)
    monkeypatch.syspath_prepend(str(site))
    sc = ncs.load("scalar", {"scheme.kind": "tmp_rec_scheme:SignOnly", "channel.gamma": 0.01, "duration": 1.0},
                  plugins=["tmp_rec_scheme"])
    honest = ncs.simulate(sc, record=tmp_path / "honest.mcap")
    _rewritten(tmp_path / "honest.mcap", tmp_path / "rewritten.mcap", "tmp_rec_scheme", "tmp_evil_scheme")
    monkeypatch.delenv("NCS_ALLOW_PLUGINS")
    with pytest.raises(ScenarioError, match="tmp_evil_scheme"):
        ncs.open_recording(tmp_path / "rewritten.mcap")
    done = _run(ncs_command("analyze", tmp_path / "rewritten.mcap"), tmp_path, PYTHONPATH=str(site))
    assert not marker.exists()
    assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
    assert f"ticks; complete: {honest.planned} ticks" in done.stdout, done.stdout  # what it can say without it
    assert "not replayed: no guarantee was checked, since module 'tmp_evil_scheme' was not imported" in done.stdout
    assert "--allow-plugin tmp_evil_scheme" in done.stderr and len(done.stderr.strip().splitlines()) == 1
    as_json = json.loads(_run(ncs_command("analyze", "--json", tmp_path / "rewritten.mcap"), tmp_path,
                              PYTHONPATH=str(site)).stdout)
    assert as_json["not_imported"] == ["tmp_evil_scheme"] and as_json["summary"] is None
    assert as_json["file"]["ticks"] == honest.planned and not marker.exists()
    allowed = _run(ncs_command("analyze", "--json", "--allow-plugin", "tmp_evil_scheme", tmp_path / "rewritten.mcap"),
                   tmp_path, PYTHONPATH=str(site))
    assert allowed.returncode == 0, allowed.stderr
    assert json.loads(allowed.stdout)["summary"]["digest"] == honest.summary.digest and marker.exists()


# ---- the routes by which a user allows a plug-in, in ncs sim and in ncs up -----------------------

def _entry_point_site(site: Path, marker: Path) -> None:
    """A distribution installed in `site` that registers its module as an ncs scheme."""
    _marker_module(site, "tmp_ep_scheme", marker)
    info = site / "tmp_ep_scheme-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: tmp-ep-scheme\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[ncs.schemes]\nsign-only = tmp_ep_scheme:SignOnly\n")


@pytest.mark.parametrize("route", ["--allow-plugin", "NCS_ALLOW_PLUGINS", "entry point"])
@pytest.mark.parametrize("command", ["sim", "up"])
@pytest.mark.timeout(300)
def test_a_plugin_allowed_or_installed_runs_in_sim_and_in_the_roles_of_up(route: str, command: str,
                                                                         tmp_path: Path) -> None:
    site, marker, work = tmp_path / "site", tmp_path / "marker", tmp_path / "work"
    work.mkdir()
    module = "tmp_ep_scheme" if route == "entry point" else "tmp_allowed_scheme"
    if route == "entry point":
        _entry_point_site(site, marker)
    else:
        _marker_module(site, module, marker)
    args = [command, "scalar", *_sets(f"{module}:SignOnly"), "--json"]
    if command == "up":
        args += ["--run-id", (run_id := new_run_id("plugin")), "--join-timeout", "60"]
    env = {"PYTHONPATH": str(site)}
    if route == "--allow-plugin":
        args += ["--allow-plugin", module]
    elif route == "NCS_ALLOW_PLUGINS":
        env["NCS_ALLOW_PLUGINS"] = f"json,{module}"
    done = _run(ncs_command(*args), work, **env)
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["ok"] and summary["packets"] > 0 and marker.exists()
    assert {m["kind"] for m in summary["modes"]} == {"sign-only"}
    if command == "up":
        assert not leftovers(run_id)


@pytest.mark.timeout(300)
def test_the_plugins_argument_allows_a_module_to_ncs_simulate_and_the_roles_of_ncs_up(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    site, marker = tmp_path / "site", tmp_path / "marker"
    _marker_module(site, "tmp_py_scheme", marker)
    monkeypatch.syspath_prepend(str(site))
    monkeypatch.setenv("PYTHONPATH", str(site))
    sc = ncs.load("scalar", {"scheme.kind": "tmp_py_scheme:SignOnly", "channel.gamma": 0.01, "duration": 1.0},
                  plugins=["tmp_py_scheme"])
    sim = ncs.simulate(sc)
    assert sim.ok and marker.exists()
    run_id = new_run_id("plugins-arg")
    up = ncs.up(sc, run_id=run_id, join_timeout=60)  # the roles import it too: else none could design
    assert up.ok and up.summary.digest == sim.summary.digest
    assert not leftovers(run_id)


def test_a_bad_allowance_is_one_line(tmp_path: Path) -> None:
    done = _run(ncs_command("sim", "scalar", "--set", 'scheme.kind="a:B"'), tmp_path, NCS_ALLOW_PLUGINS="a b")
    assert done.returncode == 2 and done.stderr.strip().count("\n") == 0, done.stderr
    assert "NCS_ALLOW_PLUGINS: 'a b' is not a module name" in done.stderr
    with pytest.raises(ScenarioError, match="give a list of module names"):
        ncs.load("scalar", plugins="json")  # type: ignore[arg-type]


# ---- 2. a plug-in is held to something or refused ---------------------------------------------------

@pytest.mark.parametrize("held_as", [None, "Real", "reel"])
def test_a_kind_of_mode_held_to_no_rows_is_refused_as_its_class_is_made(held_as: str | None) -> None:
    with pytest.raises(ScenarioError) as caught:  # class Vacuous(RealMode): kind = "vacuous"; held_as = ...
        type("Vacuous", (RealMode,), {"kind": "vacuous", "held_as": held_as})
    text = str(caught.value)
    assert "Vacuous: held_as = " in text and repr(held_as) in text, text
    assert 'one of "real", "complex", "periodic", "no-timing"' in text, text


def test_a_kind_of_mode_without_kind_or_with_bad_rate_labels_is_refused() -> None:
    with pytest.raises(ScenarioError, match="Nameless: a ChannelMode subclass sets kind"):
        class Nameless(ncs.ChannelMode):
            held_as: ClassVar[str | None] = "real"
    with pytest.raises(ScenarioError, match=r"Mislabelled: rate_labels = \('x',\); give three bound labels"):
        class Mislabelled(RealMode):
            kind: ClassVar[str] = "mislabelled"
            held_as: ClassVar[str | None] = "real"
            rate_labels: ClassVar[tuple[str | None, str | None, str]] = ("x",)  # type: ignore[assignment]


@pytest.mark.parametrize("command", ["sim", "up"])
@pytest.mark.timeout(300)
def test_a_plugin_held_to_nothing_is_refused_by_sim_and_up_even_recording(command: str, tmp_path: Path) -> None:
    """The mode of held_as = "Real" was held to one check (divergence): "all hold", exit 0 while
    receptions broke rho0 J, and a KeyError with --record."""
    site = tmp_path / "site"
    _marker_module(site, "tmp_vacuous_scheme", tmp_path / "marker",
                   SIGN_ONLY.replace('held_as: ClassVar[str | None] = "real"', 'held_as: ClassVar[str | None] = "Real"'))
    args = [command, "scalar", *_sets("tmp_vacuous_scheme:SignOnly"), "--allow-plugin", "tmp_vacuous_scheme",
            "--record", str(tmp_path / "run.mcap")]
    if command == "up":
        args += ["--run-id", new_run_id("vacuous")]
    done = _run(ncs_command(*args), tmp_path, PYTHONPATH=str(site))
    assert done.returncode == 2, (done.stdout, done.stderr)
    last = done.stderr.strip().splitlines()[-1]
    assert "Traceback" not in done.stderr and "all hold" not in done.stdout
    assert "tmp_vacuous_scheme.SignOnlyMode: held_as = 'Real' names no kind of the guarantee table" in last, last


@pytest.mark.parametrize(("design", "rule"), [
    ("return 1 / 0", "its design of mode 1 raised ZeroDivisionError: division by zero; a Scheme's design returns"),
    ("return None", "its design of mode 1 returned NoneType; a Scheme's design returns"),
])
def test_a_design_that_raises_or_returns_no_mode_is_one_line(design: str, rule: str, tmp_path: Path) -> None:
    source = SIGN_ONLY.replace("    def design(self, ctx: ncs.ModeContext) -> tuple[ncs.ChannelMode, list[str]]:\n",
                               f"    def design(self, ctx: ncs.ModeContext) -> tuple[ncs.ChannelMode, list[str]]:\n"
                               f"        {design}\n")
    _marker_module(tmp_path / "site", "tmp_broken_scheme", tmp_path / "marker", source)
    done = _run(ncs_command("sim", "scalar", *_sets("tmp_broken_scheme:SignOnly"), "--allow-plugin",
                            "tmp_broken_scheme"), tmp_path, PYTHONPATH=str(tmp_path / "site"))
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert 'scheme.kind = "tmp_broken_scheme:SignOnly": ' + rule in done.stderr, done.stderr


def test_a_mode_whose_held_as_is_changed_after_its_class_was_made_is_refused_at_design(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _marker_module(tmp_path, "tmp_changed_scheme", tmp_path / "marker")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.chdir(ROOT)
    import tmp_changed_scheme  # type: ignore[import-not-found]

    monkeypatch.setattr(tmp_changed_scheme.SignOnlyMode, "held_as", "Real")
    sc = ncs.load("scalar", {"scheme.kind": "tmp_changed_scheme:SignOnly", "channel.gamma": 0.01, "duration": 1.0},
                  plugins=["tmp_changed_scheme"])
    with pytest.raises(ScenarioError, match="held_as = 'Real' names no kind of the guarantee table"):
        ncs.simulate(sc)
    sys.modules.pop("tmp_changed_scheme")


def test_a_sweep_of_a_plugin_not_allowed_is_refused_before_its_first_point(tmp_path: Path) -> None:
    marker = tmp_path / "marker"
    _marker_module(tmp_path / "site", "tmp_sweep_scheme", marker)
    done = _run(ncs_command("sweep", "scalar", *_sets("tmp_sweep_scheme:SignOnly"), "--set",
                            "channel.gamma=0.01:0.012:2", "--out", tmp_path / "out"),
                tmp_path, PYTHONPATH=str(tmp_path / "site"))
    _refused(done, "tmp_sweep_scheme")
    assert not marker.exists() and not (tmp_path / "out").exists()


@pytest.fixture
def notebook_main(monkeypatch: pytest.MonkeyPatch) -> types.ModuleType:
    """A `__main__` that defines the worked example's classes, as a notebook's cells do."""
    main = types.ModuleType("__main__")
    monkeypatch.setitem(sys.modules, "__main__", main)  # where dataclasses and ncs look the classes up
    exec(compile(SIGN_ONLY_CLASSES, "<cell>", "exec"), main.__dict__)  # noqa: S102 - the example's own code
    return main


def _no_process(*args: object, **kwargs: object) -> None:
    raise AssertionError(f"a process was started: {args}")


@pytest.mark.parametrize("scenario", ["scalar", "fmu-maglev"])  # an FMU's check is a child process of its own
def test_ncs_up_refuses_a_class_of_main_before_any_process_starts(scenario: str, notebook_main: types.ModuleType,
                                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("NCS_ALLOW_PLUGINS", raising=False)
    sc = ncs.load(scenario, {"scheme.kind": notebook_main.SignOnly, **dict(s.split("=") for s in SETS)})
    assert sc.scheme.kind == "__main__:SignOnly"
    monkeypatch.setattr(subprocess, "Popen", _no_process)  # every child of ncs (roles, the FMU's check) is one
    with pytest.raises(ScenarioError) as refused:
        ncs.up(sc, run_id=new_run_id("main-refused"))
    message = str(refused.value)
    assert message.startswith('scheme.kind = "__main__:SignOnly": the class is defined in __main__'), message
    assert "none was started" in message and "Move the class to a module beside the notebook (e.g. sign_only.py)" in message


def test_a_class_given_as_scheme_kind_runs_by_its_own_name(notebook_main: types.ModuleType, tmp_path: Path,
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """The class itself, to ncs.load and ncs.with_overrides: its "module:Class", that module allowed, and
    the results say the scheme's own name (its summary, the Run's repr and card, a sweep's rows, the
    recording read back as `ncs analyze` reads it, the theory report)."""
    monkeypatch.delenv("NCS_ALLOW_PLUGINS", raising=False)
    base = ncs.load("scalar", [*SETS])
    sc = ncs.with_overrides(base, {"scheme.kind": notebook_main.SignOnly})
    assert sc.scheme.kind == "__main__:SignOnly" and os.environ["NCS_ALLOW_PLUGINS"] == "__main__"
    run = ncs.simulate(sc, record=tmp_path / "own.mcap")
    assert run.ok and run.summary.scheme == "sign-only"
    assert not [c.detail for c in run.checks if "__main__" in c.detail or "SignOnly" in c.detail]
    assert str(ncs.open_recording(tmp_path / "own.mcap")).splitlines()[0].endswith(", scheme sign-only")
    assert str(run).splitlines()[0].endswith(", scheme sign-only") and "scheme sign-only:" in repr(run)
    assert "scheme sign-only" in run._repr_html_() and "SignOnly" not in run._repr_html_()
    assert ncs.sweep(sc, {"channel.gamma": [0.01]}).rows[0]["scheme"] == "sign-only"
    theory = ncs.theory(sc)
    assert str(theory).splitlines()[0].endswith("; scheme sign-only") and "scheme sign-only:" in repr(theory)
    assert ncs.simulate(base).summary.scheme == "timing"


def test_a_class_no_module_names_or_of_another_base_is_refused_in_one_line(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("NCS_ALLOW_PLUGINS", raising=False)

    class Local(ncs.Scheme):
        name = "local"

    with pytest.raises(ScenarioError, match=r"not found as '.*Local' in module 'test_plugins' \(a class inside a "
                                            "function or another class"):
        ncs.load("scalar", {"scheme.kind": Local})
    with pytest.raises(ScenarioError, match=r"^scheme.kind: int is not a subclass of ncs.Scheme$"):
        ncs.load("scalar", {"scheme.kind": int})
    with pytest.raises(ScenarioError, match=r"^channel.gamma: give a number, .* not a type$"):
        ncs.load("scalar", {"channel.gamma": Local})
    assert "NCS_ALLOW_PLUGINS" not in os.environ  # nothing allowed for any of them


@pytest.mark.parametrize(("run", "where"), [
    (lambda sc: ncs.sweep(sc, {"channel.gamma": [0.01]}, jobs=2), "ncs.sweep with jobs = 2"),
    (lambda sc: ncs.sweep(sc, {"channel.gamma": [0.01]}, runner="up"), 'ncs.sweep with runner "up"'),
    (lambda sc: ncs.compare(sc, schemes=["timing", sc.scheme.kind], jobs=2), "ncs.compare with jobs = 2"),
], ids=["sweep-jobs", "sweep-up", "compare-jobs"])
def test_a_sweep_in_other_processes_refuses_a_class_of_main_before_any_starts(
        run: Any, where: str, notebook_main: types.ModuleType, monkeypatch: pytest.MonkeyPatch) -> None:
    from ncs.studies import engines

    monkeypatch.delenv("NCS_ALLOW_PLUGINS", raising=False)
    sc = ncs.load("scalar", {"scheme.kind": notebook_main.SignOnly, **dict(s.split("=") for s in SETS)})
    monkeypatch.setattr(engines, "make", _no_process)  # the engine starts the workers: none may be made
    monkeypatch.setattr(subprocess, "Popen", _no_process)
    with pytest.raises(ScenarioError, match=rf'^scheme.kind = "__main__:SignOnly": .*; {where} runs it in processes '
                                            "of their own, which cannot import it, so none was started"):
        run(sc)


def test_a_class_of_main_is_refused_in_whichever_key_holds_it() -> None:
    """Every "module:Class" a process would import, not only scheme.kind's (a table in a list too)."""
    from ncs import plugins

    plugins.refuse_main_in({"scheme": {"kind": "lab.schemes:Mine"}, "channel": {"gamma": 0.01}}, "ncs up")
    for tables, key in (({"channel": {"loss": {"kind": "__main__:Burst"}}}, "channel.loss.kind"),
                        ({"loops": [{"scheme": {"kind": ["timing", "__main__:Mine"]}}]}, "loops.scheme.kind")):
        with pytest.raises(ScenarioError, match=rf'^{key} = "__main__:\w+": the class is defined in __main__'):
            plugins.refuse_main_in(tables, "ncs up")


@pytest.mark.timeout(300)
def test_a_scheme_in_a_folder_without_init_runs_under_up_from_the_callers_path_alone(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A namespace package (a folder of modules, no __init__.py) on the caller's sys.path only: ncs.up
    gives the roles the folder it was found in, and the run has the digest of ncs.simulate."""
    import importlib

    for name in ("PYTHONPATH", "NCS_ALLOW_PLUGINS"):
        monkeypatch.delenv(name, raising=False)
    package = tmp_path / "notebook" / "lab_ns_schemes"
    package.mkdir(parents=True)
    (package / "sign_only.py").write_text(SIGN_ONLY_CLASSES)
    monkeypatch.syspath_prepend(str(tmp_path / "notebook"))
    scheme = importlib.import_module("lab_ns_schemes.sign_only").SignOnly
    sc = ncs.load("scalar", {"scheme.kind": scheme, **dict(s.split("=") for s in SETS)})
    assert sc.scheme.kind == "lab_ns_schemes.sign_only:SignOnly"
    run_id = new_run_id("namespace")
    up = ncs.up(sc, run_id=run_id, join_timeout=60)
    assert up.summary.digest == ncs.simulate(sc).summary.digest and up.summary.scheme == "sign-only"
    assert not leftovers(run_id)


def test_a_comparison_takes_the_class_and_shows_the_schemes_own_name(notebook_main: types.ModuleType,
                                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("NCS_ALLOW_PLUGINS", raising=False)
    c = ncs.compare(ncs.load("scalar", [*SETS]), schemes=["timing", notebook_main.SignOnly], disturbances=["scenario"])
    assert c.schemes == ("timing", "__main__:SignOnly") and [r.shown for r in c.rows] == ["timing", "sign-only"]
    assert c.row("__main__:SignOnly", 0.01).ok and c.to_pandas()["name"].tolist() == ["timing", "sign-only"]
    shown = [str(c), repr(c), c._repr_html_()]
    assert all("sign-only" in s and "__main__" not in s and "SignOnly" not in s for s in shown), shown
