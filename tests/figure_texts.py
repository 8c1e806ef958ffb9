"""`ncs` with every text its figures draw written down, for tests/test_figures.py.

    python tests/figure_texts.py TEXTS.jsonl ARGS...

runs `ncs ARGS...` as the command line does, and before each figure is saved appends a JSON line
{"file": ..., "texts": [...]} to TEXTS.jsonl: the figure's titles, axis labels, legend entries
and notes, every text a person reads in it (tick labels aside).
"""

from __future__ import annotations

import json
import sys
from typing import Any


def texts(fig: Any) -> list[str]:
    found = [t.get_text() for t in fig.texts]
    if fig._suptitle is not None:
        found.append(fig._suptitle.get_text())
    for ax in fig.axes:
        found += [ax.get_title(loc=loc) for loc in ("left", "center", "right")]
        found += [ax.get_xlabel(), ax.get_ylabel()]
        legend = ax.get_legend()
        if legend is not None:
            found += [t.get_text() for t in legend.get_texts()]
    return [t for t in found if t]


def main(path: str, args: list[str]) -> None:
    import matplotlib.figure

    from ncs.cli.main import main as ncs

    savefig = matplotlib.figure.Figure.savefig

    def recorded(fig: Any, fname: Any, *a: Any, **kw: Any) -> Any:
        with open(path, "a") as f:
            f.write(json.dumps({"file": str(fname), "texts": texts(fig)}) + "\n")
        return savefig(fig, fname, *a, **kw)

    matplotlib.figure.Figure.savefig = recorded  # type: ignore[method-assign]
    sys.argv = ["ncs", *args]
    ncs()


if __name__ == "__main__":  # spawned sweep workers import this module again: only the parent runs ncs
    main(sys.argv[1], sys.argv[2:])
