"""Every example of examples/ runs as the notebook a reader opens: Jupytext makes the percent-format
script a notebook, nbclient executes it top to bottom in a fresh kernel of this interpreter, in a
folder of its own (CI-sized unless NCS_FULL=1, as tests/test_examples.py runs the scripts), and the
test fails on an error, on a cell whose output is over OUTPUT_LIMIT, and on an example that draws a
figure without showing one inline (matplotlib's inline backend, as in Jupyter: no MPLBACKEND)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import jupytext
import nbformat
import pytest
from nbclient import NotebookClient
from nbformat import NotebookNode

from support import EXAMPLE_TIMEOUT as TIMEOUT
from support import EXAMPLES, SIGN_ONLY_CLASSES

OUTPUT_LIMIT = 20_000  # characters of text a cell may show (streams, text/plain, text/html): a page, not a dump
KERNEL = "ncs-examples"  # the kernelspec the tests install: this interpreter's ipykernel
# The first cell the test adds: it prints which interpreter the kernel runs, and makes every figure
# drawn to a file or inline (both go through print_figure) fail its cell unless it has a title and
# each axis a label with its unit in parentheses, "t (s)"
FIRST_CELL = """
def _labelled_figures_only():
    import re

    from matplotlib.backend_bases import FigureCanvasBase

    draw = FigureCanvasBase.print_figure

    def checked(canvas, *args, **kwargs):
        figure = canvas.figure
        for ax in figure.axes:
            for axis, label in (("x", ax.get_xlabel()), ("y", ax.get_ylabel())):
                if not re.search(r"\\(.+\\)", label):
                    raise AssertionError(f"the {axis} axis label {label!r} gives no unit in parentheses")
            if not (ax.get_title() or figure.get_suptitle()):
                raise AssertionError("a figure without a title")
        return draw(canvas, *args, **kwargs)

    FigureCanvasBase.print_figure = checked


_labelled_figures_only()
import sys

print(sys.executable)
"""


@pytest.fixture
def jupyter(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A Jupyter data folder with one kernelspec, KERNEL, that starts this interpreter's ipykernel
    (never a `python3` kernel installed elsewhere on the machine), and a runtime folder of the test's
    own; the kernel starts without MPLBACKEND, so figures show inline as in Jupyter."""
    spec = tmp_path / "jupyter" / "kernels" / KERNEL
    spec.mkdir(parents=True)
    (spec / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "ncs examples", "language": "python"}))
    monkeypatch.setenv("JUPYTER_PATH", str(tmp_path / "jupyter"))
    monkeypatch.setenv("JUPYTER_RUNTIME_DIR", str(tmp_path / "runtime"))
    monkeypatch.setenv("IPYTHONDIR", str(tmp_path / "ipython"))
    monkeypatch.setenv("JUPYTER_PLATFORM_DIRS", "1")
    monkeypatch.delenv("MPLBACKEND", raising=False)
    return tmp_path / "jupyter"


def as_notebook(example: Path) -> NotebookNode:
    """The notebook Jupytext opens `example` as (its `# %%` cells), with FIRST_CELL put first."""
    notebook = jupytext.read(example)
    notebook.cells.insert(0, nbformat.v4.new_code_cell(FIRST_CELL))
    return notebook


def shown_text(output: NotebookNode) -> str:
    """The text an output shows: a stream, a traceback, or every text-typed part of its data (images aside)."""
    if output.output_type == "stream":
        return str(output.text)
    if output.output_type == "error":
        return "\n".join(output.traceback)
    data = output.get("data", {})
    return "".join(v if isinstance(v, str) else "".join(v) for k, v in data.items() if k.startswith("text/"))


def draws(example: Path) -> bool:
    """Whether an example draws: with pyplot, or a result's own plot() (a Figure it shows)."""
    text = example.read_text()
    return "plt." in text or ".plot()" in text


def test_the_examples_open_as_notebooks():
    """Jupytext reads each as cells of code and prose: a title cell, then code."""
    assert len(EXAMPLES) >= 4
    for example in EXAMPLES:
        cells = jupytext.read(example).cells
        assert cells[0].cell_type == "markdown" and cells[0].source.startswith("# "), example.name
        assert any(c.cell_type == "code" for c in cells), example.name
        assert "matplotlib.use(" not in example.read_text(), f"{example.name}: figures show inline, no backend forced"


@pytest.mark.timeout(2 * TIMEOUT)
@pytest.mark.parametrize("example", EXAMPLES, ids=lambda p: p.name)
def test_an_example_runs_as_a_notebook(example: Path, tmp_path: Path, jupyter: Path):
    notebook = as_notebook(example)
    work = tmp_path / "work"
    work.mkdir()
    client = NotebookClient(notebook, kernel_name=KERNEL, timeout=TIMEOUT, resources={"metadata": {"path": str(work)}})
    client.execute()  # an error in any cell raises CellExecutionError, its traceback in the message
    nbformat.write(notebook, tmp_path / f"{example.stem}.ipynb")  # what ran, to open when this fails

    which, *_ = [c for c in notebook.cells if c.cell_type == "code"]
    assert shown_text(which.outputs[0]).strip() == sys.executable, "the kernel runs this interpreter"
    assert not problems(notebook, draws=draws(example)), problems(notebook, draws=draws(example))
    assert any(work.iterdir()), f"{example.name} wrote nothing into its working folder"


def problems(notebook: NotebookNode, draws: bool) -> list[str]:
    """What is wrong with an executed notebook (FIRST_CELL aside): a code cell whose output is over
    OUTPUT_LIMIT, or no image/png output at all from one that draws."""
    cells = [c for c in notebook.cells if c.cell_type == "code"][1:]
    found = []
    for number, cell in enumerate(cells, start=1):
        size = sum(len(shown_text(o)) for o in cell.outputs)
        if size > OUTPUT_LIMIT:
            found.append(f"code cell {number}: {size} characters of output (limit {OUTPUT_LIMIT})")
    if draws and not any("image/png" in o.get("data", {}) for c in cells for o in c.outputs):
        found.append("it draws a figure but showed none inline")
    return found


def test_the_checks_of_an_executed_notebook_can_fail():
    """A cell that prints past the limit, and a drawing notebook without an image, are found."""
    new = nbformat.v4
    printed = new.new_code_cell("print('x' * 30_000)", outputs=[new.new_output("stream", name="stdout", text="x" * 30_000)])
    image = new.new_output("display_data", data={"image/png": "iVBOR", "text/plain": "<Figure>"})
    shown = new.new_code_cell("fig", outputs=[image])
    first = new.new_code_cell(FIRST_CELL)
    assert problems(new.new_notebook(cells=[first, shown]), draws=True) == []
    assert problems(new.new_notebook(cells=[first, printed]), draws=False) == [
        f"code cell 1: 30000 characters of output (limit {OUTPUT_LIMIT})"]
    assert problems(new.new_notebook(cells=[first, printed]), draws=True)[1:] == ["it draws a figure but showed none inline"]


def test_a_figure_without_units_or_title_fails_its_cell(tmp_path: Path, jupyter: Path):
    """FIRST_CELL's check of every figure drawn, in a real kernel: a plot with a bare axis label fails."""
    notebook = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(FIRST_CELL), nbformat.v4.new_code_cell(
        "import matplotlib.pyplot as plt\nfig, ax = plt.subplots()\nax.plot([0, 1])\nax.set_xlabel('t')\n"
        "ax.set_ylabel('x (m)')\nax.set_title('a title')\nplt.show()")])
    client = NotebookClient(notebook, kernel_name=KERNEL, timeout=TIMEOUT, allow_errors=True,
                            resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    errors = [o for o in notebook.cells[1].outputs if o.output_type == "error"]
    assert errors and "the x axis label 't' gives no unit in parentheses" in errors[0].evalue, notebook.cells[1].outputs


# A notebook whose folder holds a scheme module (the worked example's classes as sign_only.py), run
# under ncs.up, then the same classes defined in a cell of its own: given to ncs.up, refused before
# any process starts (every child process of ncs is a subprocess.Popen, counted here).
USER_SCHEME_CELLS = [
    """import json, subprocess
import ncs
from sign_only import SignOnly
sc = ncs.load("scalar", {"scheme.kind": SignOnly, "channel.gamma": 0.01, "duration": 1.0})
sim, up = ncs.simulate(sc), ncs.up(sc, join_timeout=120)
print(json.dumps([sc.scheme.kind, sim.summary.digest, up.summary.digest, up.summary.scheme, repr(up)]))""",
    SIGN_ONLY_CLASSES,
    """started = []
class Counted(subprocess.Popen):
    def __init__(self, *args, **kwargs):
        started.append(str(args[0] if args else kwargs["args"]))
        super().__init__(*args, **kwargs)
subprocess.Popen, popen = Counted, subprocess.Popen
cell = ncs.with_overrides(sc, {"scheme.kind": SignOnly})
try:
    ncs.up(cell, join_timeout=120)
    refusal = None
except ncs.ScenarioError as exc:
    refusal = str(exc)
finally:
    subprocess.Popen = popen
print(json.dumps([cell.scheme.kind, refusal, started, ncs.simulate(cell).summary.digest]))""",
]


@pytest.mark.timeout(2 * TIMEOUT)
def test_a_scheme_beside_the_notebook_runs_under_up_and_one_of_a_cell_is_refused_before_start(
        tmp_path: Path, jupyter: Path, monkeypatch: pytest.MonkeyPatch):
    for name in ("PYTHONPATH", "NCS_ALLOW_PLUGINS"):  # the notebook's folder is all the kernel is given
        monkeypatch.delenv(name, raising=False)
    folder = tmp_path / "notebook"
    folder.mkdir()
    (folder / "sign_only.py").write_text(SIGN_ONLY_CLASSES)
    notebook = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(c) for c in USER_SCHEME_CELLS])
    NotebookClient(notebook, kernel_name=KERNEL, timeout=TIMEOUT, resources={"metadata": {"path": str(folder)}}).execute()
    nbformat.write(notebook, tmp_path / "user_scheme.ipynb")  # what ran, to open when this fails

    kind, sim, up, name, shown = json.loads(shown_text(notebook.cells[0].outputs[-1]))
    assert kind == "sign_only:SignOnly" and up == sim and name == "sign-only", (kind, sim, up, name)
    assert shown.startswith("<ncs.Run scalar, scheme sign-only:") and "sign_only:" not in shown, shown
    kind, refusal, started, cell_digest = json.loads(shown_text(notebook.cells[2].outputs[-1]))
    assert kind == "__main__:SignOnly" and started == [], (kind, started)
    assert refusal is not None and refusal.startswith('scheme.kind = "__main__:SignOnly": the class is defined in '
                                                      "__main__"), refusal
    assert "Move the class to a module beside the notebook" in refusal and cell_digest == sim
