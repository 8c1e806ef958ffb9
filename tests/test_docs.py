"""Every shell and Python example of README.md and docs/*.md runs, as a reader would type it.

Each fenced block whose language is `sh`, `console` or `python` is an example; every other block
must say it is none (`text`, `toml`, `json`), so no example goes untested unnoticed. A block runs
in a folder of its own (with `scenarios/`, `fmus/` and `tools/` of the repository linked in), with
this environment's `ncs` and `python` first on PATH, and must exit 0. A `console` block's `$ `
lines are the commands and the lines under them what they print: that text must appear in the
output in that order, `...` standing for any text within a line, or for any lines on a line of
its own. A console block with several prompts (`hostA$`, `hostB$`) runs its commands side by side,
each started once the one before printed its first stated line, the way two terminals would.

An HTML comment just above a block, `<!-- test: ... -->`, says how it is tested, one directive a
line:
  skip: WHY                the block is not run, for the reason given
  full: WHY                run only with NCS_FULL=1 (a full-size command)
  small: OLD => NEW        without NCS_FULL=1 the block runs with OLD replaced by NEW (a CI-sized variant)
  sub: OLD => NEW          OLD replaced by NEW always ({port}: a free port, {run}: a run id of the test's own)
  before: COMMAND          run first, in the same folder (e.g. make the file the example reads)
  skip-line: PREFIX => WHY   lines that start with PREFIX are not run
  full-line: PREFIX => WHY   lines that start with PREFIX run only with NCS_FULL=1
"""

from __future__ import annotations

import os
import re
import secrets
import subprocess
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from ncs.transport.zenoh import free_port

from support import ROOT, kill_group, wait_for

DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
EXAMPLES = {"sh", "console", "python"}
NOT_EXAMPLES = {"text", "toml", "json"}
FULL = os.environ.get("NCS_FULL") == "1"
LINKED = ("scenarios", "fmus", "tools")
TIMEOUT = 240  # s for one block, on a loaded 2-core machine
PROMPT = re.compile(r"^(\w*)\$ (.*)$")
DIRECTIVES = {"skip", "full", "small", "sub", "before", "skip-line", "full-line"}
# the pages of docs/ that hold commands the README once ran itself (its tour stays in the README)
MOVED = ("python.md", "running.md", "channel.md", "network.md", "recording.md", "compare.md")


@dataclass(frozen=True, kw_only=True)
class Block:
    doc: Path
    line: int  # of the opening fence, 1-based
    lang: str
    text: str
    directives: list[tuple[str, str]] = field(default_factory=list)

    @property
    def name(self) -> str:
        return f"{self.doc.relative_to(ROOT)}:{self.line}"

    def values(self, directive: str) -> list[str]:
        return [value for name, value in self.directives if name == directive]


def blocks(doc: Path) -> list[Block]:
    """The fenced blocks of `doc`, each with the directives of the `<!-- test: -->` comment just above."""
    lines = doc.read_text().splitlines()
    found, i, comment = [], 0, None
    while i < len(lines):
        line = lines[i]
        if line.startswith("<!-- test:"):
            end = next(j for j in range(i, len(lines)) if "-->" in lines[j])
            body = "\n".join(lines[i:end + 1]).removeprefix("<!-- test:").split("-->")[0]
            comment, i = _directives(body, doc, i + 1), end + 1
            continue
        if line.startswith("```"):
            end = next(j for j in range(i + 1, len(lines)) if lines[j].startswith("```"))
            found.append(Block(doc=doc, line=i + 1, lang=line[3:].strip(), text="\n".join(lines[i + 1:end]),
                               directives=comment or []))
            comment, i = None, end + 1
            continue
        if line.strip():
            comment = None  # a directive belongs to the block right below it
        i += 1
    return found


def _directives(body: str, doc: Path, line: int) -> list[tuple[str, str]]:
    out = []
    for entry in filter(None, (e.strip() for e in body.splitlines())):
        name, sep, value = entry.partition(":")
        if not sep or name.strip() not in DIRECTIVES:
            raise AssertionError(f"{doc.name}:{line}: unknown test directive {entry!r}; known: {sorted(DIRECTIVES)}")
        out.append((name.strip(), value.strip()))
    return out


ALL = [b for doc in DOCS for b in blocks(doc)]


def test_every_block_is_an_example_or_says_it_is_none():
    unmarked = [f"{b.name} ({b.lang or 'no language'})" for b in ALL if b.lang not in EXAMPLES | NOT_EXAMPLES]
    assert not unmarked, f"give these blocks a language ({sorted(EXAMPLES | NOT_EXAMPLES)}): {unmarked}"
    # the harness reads the README and the docs folder (a fence it missed would hide examples), the
    # pages the README's deep material moved to among them, with their commands
    assert {b.doc.name for b in ALL if b.lang in EXAMPLES} >= {"README.md", "distributed.md", *MOVED}


def _pair(value: str) -> tuple[str, str]:
    old, sep, new = value.partition(" => ")
    assert sep, f"expected 'OLD => NEW', got {value!r}"
    return old, new


def _prepared(block: Block) -> str:
    """The block's text as it runs here: substitutions made, lines not run here taken out."""
    text = block.text
    placeholders = {"{port}": str(free_port()), "{run}": f"t-docs-{secrets.token_hex(4)}"}
    for directive in ("sub", *(() if FULL else ("small",))):
        for old, new in map(_pair, block.values(directive)):
            assert old in text, f"{block.name}: '{old}' ({directive}) is not in the block"
            for key, value in placeholders.items():
                new = new.replace(key, value)
            text = text.replace(old, new)
    dropped = [p for p, _ in map(_pair, block.values("skip-line"))]
    if not FULL:
        dropped += [p for p, _ in map(_pair, block.values("full-line"))]
    for prefix in dropped:
        assert any(_command(line).startswith(prefix) for line in text.splitlines()), \
            f"{block.name}: no line starts with '{prefix}'"
    return "\n".join(line for line in text.splitlines() if not any(_command(line).startswith(p) for p in dropped))


def _command(line: str) -> str:
    match = PROMPT.match(line)
    return match[2] if match else line


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    for name in LINKED:
        (tmp_path / name).symlink_to(ROOT / name)
    return tmp_path


def _env() -> dict[str, str]:
    return dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")


def _shell(command: str, cwd: Path, timeout: float = TIMEOUT) -> subprocess.CompletedProcess[str]:
    done = subprocess.run(["bash", "-euo", "pipefail", "-c", command], cwd=cwd, env=_env(), capture_output=True,
                          text=True, timeout=timeout, check=False, start_new_session=True)
    return done


def _pattern(expected: str) -> re.Pattern[str]:
    """A console block's stated output as a pattern: `...` any text in a line, or any lines alone."""
    parts = []
    for line in expected.splitlines():
        if line.strip() == "...":
            parts.append(r"(?:[^\n]*\n)*?")
        else:
            # from anywhere in a line: a progress bar's "\r" may come before it
            parts.append(r"[^\n]*?" + ".*?".join(map(re.escape, line.split("..."))) + r"[^\n]*\n")
    return re.compile("".join(parts))


@dataclass
class _Output:
    """What a process prints (stdout and stderr together), gathered by a thread as it comes."""

    proc: subprocess.Popen[str]
    text: str = ""
    done: threading.Event = field(default_factory=threading.Event)

    def __post_init__(self) -> None:
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.text += line
        self.done.set()


def _console(text: str, cwd: Path) -> None:
    """Every `$ ` command with the output stated under it; several prompts run side by side."""
    steps: list[list[str]] = []  # [prompt, command, stated output]
    for line in text.splitlines():
        match = PROMPT.match(line)
        if match:
            steps.append([match[1], match[2], ""])
        elif steps:
            steps[-1][2] += line + "\n"
    together = len({prompt for prompt, _, _ in steps}) > 1
    running: list[tuple[str, str, _Output]] = []
    try:
        for _, command, stated in steps:
            proc = subprocess.Popen(["bash", "-euo", "pipefail", "-c", command], cwd=cwd, env=_env(), text=True,
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True)
            out = _Output(proc)
            running.append((command, stated, out))
            if together and stated:  # the next terminal's command once this one printed its first stated line
                first = _pattern(stated.splitlines()[0] + "\n")
                wait_for(lambda: first.search(out.text) or out.done.is_set(), TIMEOUT)  # noqa: B023 - used at once
            if not together:
                out.done.wait(TIMEOUT)
        for command, stated, out in running:
            assert out.done.wait(TIMEOUT), f"`{command}` did not end within {TIMEOUT} s:\n{out.text}"
            assert out.proc.wait(TIMEOUT) == 0, f"`{command}` exited {out.proc.returncode}:\n{out.text}"
            assert _pattern(stated).search(out.text + "\n"), f"`{command}` printed\n{out.text}\nnot\n{stated}"
    finally:
        for _, _, out in running:
            kill_group(out.proc)


@pytest.mark.parametrize("block", [b for b in ALL if b.lang in EXAMPLES], ids=lambda b: b.name)
def test_example(block: Block, folder: Path):
    for reason in block.values("skip"):
        pytest.skip(reason)
    if not FULL:
        for reason in block.values("full"):
            pytest.skip(f"NCS_FULL=1 runs it: {reason}")
    text = _prepared(block)
    for command in block.values("before"):
        done = _shell(command, folder)
        assert done.returncode == 0, f"before: `{command}` exited {done.returncode}:\n{done.stderr}"
    if block.lang == "console":
        _console(text, folder)
        return
    if block.lang == "python":
        (folder / "example.py").write_text(text)
        text = f"{sys.executable} example.py"
    done = _shell(text, folder)
    assert done.returncode == 0, f"{block.name} exited {done.returncode}:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"


def test_every_file_the_docs_name_is_in_the_repository():
    """A path in backquotes (`ncs/numeric/exact.py`, `tools/stress.py`) names a file or folder of the
    repository, or a shipped FMU by its name (`fmus/pendulum-fmi3`, built from fmus/pendulum);
    so does a relative link (from the repository's root or the page's own folder: docs/ links
    `channel.md`, as the site resolves it)."""
    from ncs.plants.fmu_build import shipped

    fmus = {f"fmus/{name}" for name in shipped()}
    missing = []
    for doc in DOCS:
        text = doc.read_text()
        named = re.findall(r"`((?:ncs|tests|tools|docs|scenarios|fmus|examples|\.ci)/[\w./-]*\w)", text)
        named += [link for link in re.findall(r"\]\(([\w./-]+)\)", text) if "://" not in link]
        for path in named:
            where = ROOT / path if not path.startswith(("docs/", "../")) or doc.parent == ROOT else doc.parent / path
            if not (where.exists() or (ROOT / path).exists() or (doc.parent / path).exists() or path in fmus):
                missing.append(f"{doc.name}: {path}")
    assert not missing, missing


README_LINES = 300


def test_the_readme_is_a_landing_page():
    """The README is what ncs is, its two commands, a short tour, the map of the tree and the site's
    pages, at most README_LINES lines; the deep material lives in docs/, whose blocks this file
    runs as it runs the README's, and every page of docs/ is in the site's nav."""
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= README_LINES, f"README.md has {len(lines)} lines; move sections to a page of docs/"
    nav = (ROOT / "mkdocs.yml").read_text()
    linked = set(re.findall(r"\]\(docs/([\w-]+\.md)\)", "\n".join(lines)))
    pages = {p.name for p in (ROOT / "docs").glob("*.md")}
    assert pages <= linked, f"README.md links no page {sorted(pages - linked)}"
    assert all(f": {page}" in nav for page in pages), [p for p in pages if f": {p}" not in nav]
