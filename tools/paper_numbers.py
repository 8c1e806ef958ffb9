"""The numbers the compiled paper shows for its LaTeX labels, counted from its .tex source.

    python tools/paper_numbers.py PAPER.tex

prints `label -> number` for every numbered equation ("18", "33a"), every lemma, theorem,
proposition, ... ("Lemma 2") and every figure and algorithm ("Fig. 3", "Algorithm 1", numbered
at their captions): the table `ncs.paper.NUMBERS` is copied from. The paper
loads mathtools with `showonlyrefs=true`, so an equation shows a number only when a label on
its line is cited with \\eqref (or \\refeq): an uncited label, an unlabelled line, a line with
\\nonumber or \\notag and a starred environment show none. A subequations block takes one
number and letters its cited lines. IEEEtran's \\appendices does not reset the equation
counter, so the appendix continues the count.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

DISPLAYS = ("equation", "align", "gather", "multline", "eqnarray", "flalign", "alignat")
FLOATS = {"figure": "Fig.", "table": "Table", "algorithm": "Algorithm"}  # figure* counts as a figure
THEOREMS = re.compile(r"\\newtheorem\{(\w+)\}\{([^}]*)\}")
TOKEN = re.compile(r"\\begin\{([\w*]+)\}|\\end\{([\w*]+)\}|\\label\{([^}]*)\}|(\\\\)|\\(nonumber|notag)\b|(\\caption)\b")


def _uncommented(tex: str) -> str:
    return re.sub(r"(?<!\\)%.*", "", tex)


def numbers(tex: str) -> dict[str, str]:
    """Every label the compiled paper shows a number for, by label."""
    tex = _uncommented(tex)
    cited = set(re.findall(r"\\(?:eqref|refeq)\{([^}]*)\}", tex))
    theorem_names = dict(THEOREMS.findall(tex))
    counters = dict.fromkeys(theorem_names, 0)
    out: dict[str, str] = {}
    equation = 0
    letters: int | None = None  # inside subequations: how many of its lines were numbered
    display: str | None = None  # the display environment we are in
    nested = 0  # environments (matrix, cases, split, ...) open inside it: their \\ ends no line
    line_labels: list[str] = []
    line_unnumbered = False
    theorem: str | None = None  # a theorem-like environment just begun, waiting for its label
    floats = dict.fromkeys(FLOATS, 0)
    float_kind = "figure"  # the float environment last begun: its \\caption numbers it
    captioned = False  # a \\caption just numbered a float: its \\label names that number

    def end_line() -> None:
        nonlocal equation, letters, line_labels, line_unnumbered
        shown = [label for label in line_labels if label in cited]
        if display is not None and not display.endswith("*") and not line_unnumbered and shown:
            if letters is None:
                equation += 1
                number = str(equation)
            else:
                number = f"{equation}{chr(ord('a') + letters)}"
                letters += 1
            out.update(dict.fromkeys(shown, number))
        line_labels, line_unnumbered = [], False

    for m in TOKEN.finditer(tex):
        begin, end, label, newline, nonumber, caption = m.groups()
        if caption:
            floats[float_kind] += 1
            captioned = True
        elif label is not None and captioned:
            out[label] = f"{FLOATS[float_kind]} {floats[float_kind]}"
            captioned = False
        elif begin is not None and begin.rstrip("*") in FLOATS:
            float_kind = begin.rstrip("*")
        elif begin == "subequations":
            equation += 1
            letters = 0
        elif begin is not None and begin.rstrip("*") in DISPLAYS and display is None:
            display, nested = begin, 0
        elif begin is not None and display is not None:
            nested += 1
        elif begin in theorem_names:
            counters[begin] += 1
            theorem = begin
        elif end == "subequations":
            letters = None
        elif end is not None and end == theorem:  # it had no label
            theorem = None
        elif end is not None and display is not None:
            if nested:
                nested -= 1
            else:
                end_line()
                display = None
        elif label is not None and display is not None:
            line_labels.append(label)
        elif label is not None and theorem is not None:
            out[label] = f"{theorem_names[theorem]} {counters[theorem]}"
            theorem = None
        elif newline and display is not None and not nested:
            end_line()
        elif nonumber and display is not None and not nested:
            line_unnumbered = True
    return out


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    for label, number in numbers(Path(argv[0]).read_text(encoding="latin-1")).items():
        print(f"{label!r}: {number!r},")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
