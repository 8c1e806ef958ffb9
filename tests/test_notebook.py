"""ncs in a notebook: the names it offers, their docstrings, and results that display.

The docstring convention (as python-control's docstrings_test.py holds its own): every public name
of `ncs.__all__` has a docstring of its own, and each parameter of a public function or method is
named in its docstring in backquotes (`scenario`: ...); a property says what it is.
"""

from __future__ import annotations

import inspect
import json
import subprocess
import sys
from pathlib import Path

import pytest

import ncs

pytestmark = pytest.mark.timeout(240)


def _own(obj: object) -> bool:
    return (getattr(obj, "__module__", "") or "").startswith("ncs")


def _undocumented(label: str, f: object) -> list[str]:
    """`label` and each parameter of `f` its docstring does not name in backquotes."""
    doc = inspect.getdoc(f) or ""
    if not doc:
        return [f"{label}: no docstring"]
    try:
        names = [p for p in inspect.signature(f).parameters if p not in ("self", "cls")]  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return []
    return [f"{label}: parameter {p!r} not named as `{p}` in its docstring" for p in names if f"`{p}`" not in doc]


def _public_members(cls: type) -> list[tuple[str, object]]:
    return [(n, v) for n, v in vars(cls).items() if not n.startswith("_")]


def _problems() -> list[str]:
    found = []
    for name in ncs.__all__:
        obj = getattr(ncs, name)
        if inspect.isclass(obj):
            doc = obj.__doc__ or ""
            if not doc.strip() or doc.startswith(f"{obj.__name__}("):  # none, or the dataclass's generated one
                found.append(f"{name}: no docstring of its own")
            for member, value in _public_members(obj):
                if isinstance(value, property):
                    if not inspect.getdoc(value.fget):
                        found.append(f"{name}.{member}: a property without a docstring")
                    continue
                func = getattr(value, "__func__", value)
                if inspect.isfunction(func) and _own(func):
                    found += _undocumented(f"{name}.{member}", func)
        elif inspect.isfunction(obj):
            found += _undocumented(name, obj)
    return found


def test_every_public_name_documents_its_parameters() -> None:
    assert _problems() == []


def test_the_walk_finds_an_undocumented_parameter() -> None:
    def f(scenario: object, seeds: int) -> None:
        """Runs `scenario`."""

    assert _undocumented("f", f) == ["f: parameter 'seeds' not named as `seeds` in its docstring"]


def test_scenario_help_opens_with_its_sections() -> None:
    assert str(inspect.signature(ncs.Scenario)).startswith("(*, name, duration, dt")
    assert len(str(inspect.signature(ncs.Scenario))) < 200
    assert "- channel:" in (ncs.Scenario.__doc__ or "")


# A fresh kernel, only `ncs.` names: what a notebook's user sees. Short runs: 1 s of the pendulum.
CELLS = [
    "import ncs\nsc = ncs.load('pendulum', {'duration': 1.0})\nsorted(set(ncs.__all__) - set(dir(ncs)))",
    "run = ncs.simulate(sc, trace=True)\nrun",
    "sw = ncs.sweep(sc, {'channel.gamma': [0.02, 0.05]})\nsw",
    "cmp = ncs.compare(sc, {'channel.gamma': [0.02, 0.05]}, disturbances=['scenario'])\ncmp",
    "th = ncs.theory(sc)\nth",
    # every table's numeric columns, by name: the strings a sweep's rows hold ("5", "0.0119") as numbers
    "import json\nframes = {'run': run.to_pandas(), 'sweep': sw.to_pandas(), 'comparison': cmp.to_pandas(),"
    " 'theory': th.to_pandas()}\n"
    "print(json.dumps({k: {c: str(t) for c, t in f.dtypes.items()} for k, f in frames.items()}))",
    "import matplotlib.figure\nfigures = [r.plot() for r in (run, sw, cmp, th)]\n"
    "print(json.dumps([type(f).__module__ + '.' + type(f).__name__ for f in figures]))\n"
    "print(json.dumps([repr(r) for r in (run, sw, cmp, th)]))\nprint(run.summary.digest)",
]


@pytest.fixture(scope="module")
def notebook(tmp_path_factory: pytest.TempPathFactory) -> list[dict]:
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(c) for c in CELLS])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    folder = tmp_path_factory.mktemp("notebook")
    # ipykernel's own "python3" kernel is this interpreter (ncs's venv), started fresh in an empty folder
    nbclient.NotebookClient(nb, timeout=200, kernel_name="python3", resources={"metadata": {"path": str(folder)}}).execute()
    return nb.cells


def _outputs(cell: dict, kind: str) -> list[dict]:
    return [o for o in cell["outputs"] if o["output_type"] == kind]


def _stdout(cell: dict) -> list[str]:
    return "".join(o["text"] for o in _outputs(cell, "stream") if o["name"] == "stdout").splitlines()


def test_tab_completion_offers_the_api(notebook: list[dict]) -> None:
    assert _outputs(notebook[0], "execute_result")[0]["data"]["text/plain"] == "[]"


@pytest.mark.parametrize("index", [1, 2, 3, 4], ids=["run", "sweep", "comparison", "theory"])
def test_each_result_displays_as_a_small_table(notebook: list[dict], index: int) -> None:
    data = _outputs(notebook[index], "execute_result")[0]["data"]
    shown = data["text/html"]
    assert shown.startswith("<div><b>ncs.") and "<table" in shown and len(shown.encode()) < 5000
    assert "\n" not in data["text/plain"] and len(data["text/plain"]) < 200  # repr: one line


def test_to_pandas_gives_numbers(notebook: list[dict]) -> None:
    dtypes = json.loads(_stdout(notebook[5])[0])
    numeric = ("int64", "float64")
    assert dtypes["run"]["t"] in numeric and dtypes["run"]["x.phi"] in numeric and dtypes["run"]["bits1"] in numeric
    for column in ("g", "J", "R_s", "R_s_bound_run", "channel.gamma"):
        assert dtypes["sweep"][column] in numeric, column
    for column in ("bits_per_packet", "R_s_mean", "bound", "channel.gamma"):
        assert dtypes["comparison"][column] in numeric, column
    assert dtypes["theory"]["value"] in numeric and dtypes["theory"]["J"] in numeric


def test_plot_returns_a_figure_and_the_digest_is_the_script_s(notebook: list[dict]) -> None:
    figures, reprs, digest = _stdout(notebook[6])
    assert json.loads(figures) == ["matplotlib.figure.Figure"] * 4
    assert [r.split()[0] for r in json.loads(reprs)] == ["<ncs.Run", "<ncs.Sweep", "<ncs.Comparison", "<ncs.TheoryReport"]
    assert digest == ncs.simulate(ncs.load("pendulum", {"duration": 1.0})).summary.digest


def _python(code: str, folder: Path) -> str:
    """What a fresh interpreter running `code` in `folder` prints; its stderr in the failure."""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=folder,
                         check=False)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_a_plot_leaves_the_backend_alone(tmp_path: Path) -> None:
    """`.plot()` never switches matplotlib to Agg (a notebook's inline backend stays) nor opens a
    pyplot window: the figure is the caller's."""
    code = ("import matplotlib; matplotlib.use('svg'); import ncs\n"
            "sc = ncs.load('pendulum', {'duration': 0.5})\n"
            "ncs.simulate(sc, trace=True).plot(); ncs.theory(sc).plot()\n"
            "import matplotlib.pyplot as plt; print(matplotlib.get_backend(), len(plt.get_fignums()))")
    assert _python(code, tmp_path).split() == ["svg", "0"]


def test_to_pandas_without_pandas_says_how_to_install_it(tmp_path: Path) -> None:
    code = ("import sys; sys.modules['pandas'] = None\nimport ncs\n"
            "sc = ncs.load('pendulum', {'duration': 0.2})\n"
            "try:\n    ncs.theory(sc).to_pandas()\nexcept ImportError as e:\n    print(e)")
    assert _python(code, tmp_path).strip() == "to_pandas() needs pandas: pip install 'ncs[pandas]'"
