"""The paper's numbers for its labels (ncs.paper), as tools/paper_numbers.py counts them from
the paper's source: the counting rules on small sources, and the table against the paper itself
when $NCS_PAPER_TEX names its .tex."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest

from ncs.paper import NUMBERS, ref

from support import ROOT

spec = importlib.util.spec_from_file_location("paper_numbers", ROOT / "tools" / "paper_numbers.py")
assert spec is not None and spec.loader is not None
paper_numbers = importlib.util.module_from_spec(spec)
spec.loader.exec_module(paper_numbers)

SOURCE = r"""
\usepackage{mathtools}\mathtoolsset{showonlyrefs=true}
\newtheorem{lemma}{Lemma}
\begin{align}\label{cited} x = 1 \end{align}
\begin{align}\label{uncited} y = 2 \end{align}
\begin{align} no label \end{align}
\begin{equation*}\label{starred} z \end{equation*}
\begin{align}\label{first} a \\ \nonumber b \\ \label{third} c \end{align}
% \begin{align}\label{commented} d \end{align}  \eqref{commented}
\begin{lemma}\label{lem} text \begin{align}\label{inlemma} \begin{matrix} 1 \\ 2 \end{matrix} \end{align} \end{lemma}
\begin{lemma} no label \end{lemma}
\begin{subequations}\begin{align}\label{sa} p \\ \label{sb} q \\ \label{sc} r \end{align}\end{subequations}
\begin{figure}\caption{one \eqref{third}}\label{fig:one}\end{figure}
\begin{figure*}\caption{two}\label{fig:two}\end{figure*}
\eqref{cited} \eqref{first} \eqref{third} \eqref{starred} \eqref{inlemma} \eqref{sa} \eqref{sc}
"""


def test_counting_rules() -> None:
    """Only cited equations are numbered (showonlyrefs); a starred display, a comment and a
    \\nonumber line are not; a matrix's \\\\ ends no line; subequations letter their cited lines;
    lemmas and figures are numbered by their own counters."""
    assert paper_numbers.numbers(SOURCE) == {
        "cited": "1", "first": "2", "third": "3", "lem": "Lemma 1", "inlemma": "4", "sa": "5a", "sc": "5b",
        "fig:one": "Fig. 1", "fig:two": "Fig. 2"}


def test_references_read_as_the_paper_prints_them() -> None:
    assert (ref("inftranrate"), ref("le:mine"), ref("fig:comparision1")) == ("eq. (21)", "Lemma 2", "Fig. 3")
    with pytest.raises(KeyError, match="no label 'nolabel'"):
        ref("nolabel")


@pytest.mark.skipif("NCS_PAPER_TEX" not in os.environ, reason="set NCS_PAPER_TEX to the paper's .tex to recount")
def test_the_table_is_the_papers_count() -> None:
    assert NUMBERS == paper_numbers.numbers(Path(os.environ["NCS_PAPER_TEX"]).read_text(encoding="latin-1"))
