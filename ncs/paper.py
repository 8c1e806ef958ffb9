"""The paper's numbers for its LaTeX labels, as the compiled paper shows them.

ncs names the paper's equations by their LaTeX labels in code (the guarantee table, the bounds
a scheme states); a person reads numbers: eq. (21), Lemma 2, Fig. 3. The labels stay internal:
`theory.Bound.equation` and `Check.equation` hold `cite`'s number, and so does every key of a
summary's `theory` and of `ncs theory --json`. NUMBERS is the output of
`python tools/paper_numbers.py event-triggered-timing.tex` (the paper numbers only the equations
it cites, mathtools' showonlyrefs), and `tests/test_paper_numbers.py` recounts it when the paper
is at $NCS_PAPER_TEX.
"""

from __future__ import annotations

import re

NUMBERS: dict[str, str] = {
    'fig:system': 'Fig. 1',
    'syscon': '1',
    'noiseupp': '2',
    'gammma': '3',
    'sysest': '4',
    'xhatassump!': 'Assumption 1',
    'eee342!!!!2': 'Remark 1',
    'eq:state-estimation-error': '5',
    'cd12emkmkd': 'Definition 1',
    'Tx-rate': '6',
    'eq:ets': '7',
    'eq:jumpst': '8',
    'eq:jump-upp': '9',
    'lem:uperboundz': 'Lemma 1',
    'upponz': '10',
    'solz': '11',
    'calculation': '12',
    'practicalstb': 'Proposition 1',
    '!!!!!2344ngkfkef': '13',
    'eq:jump-upp-suffpart': '14',
    'le:mine': 'Lemma 2',
    'trate': '15',
    'uppertrig1234': '16',
    'ctrlapp1': '17',
    'encoder': 'Fig. 2',
    'Quntrulesuff1': '18',
    'ramrk3445': 'Remark 3',
    'lemmaoffeedback': 'Proposition 2',
    'lemmasu': 'Lemma 3',
    'eqmidd': '19',
    'thm:suf-cond-ET': 'Theorem 1',
    'Sufi!!221': '20',
    'inftranrate': '21',
    'screm334': 'Remark 4',
    'efkfek!!!45hgree': '22',
    'inclusionsets': 'Lemma 4',
    'favorminztc': '23',
    'funcdelta': '24',
    'derivi1': '25',
    'thm:necc-cond-ET-g': 'Lemma 5',
    "g'eq": '26',
    'lowetriggerrate1': 'Lemma 6',
    'eq:deltaz!!2': '27',
    'Kower!34': '28',
    'M334': '29',
    'interdelay2': '30',
    'necessT!!34': '31',
    'Defnition11': 'Assumption 2',
    'NecesaaQuanClas': 'Lemma 7',
    'eq:deltaz': '32',
    'secondlowerboundontr!!122': '33',
    'THM:NECESAAPP': 'Theorem 2',
    'necessT': '34',
    'fig:comparision1': 'Fig. 3',
    'sysconHD': '35',
    'thm:necc-access-rate-HD': 'Theorem 3',
    'eq:etsHHD': '36',
    'zbar-tc-estimate': '37',
    'eq:jump-upp-HD': '38',
    'fig:triggering-cricle': 'Fig. 4',
    'akhar12': 'Remark 5',
    'Quntrulesuff1C': '39',
    'thm:suf-cond-complex': 'Theorem 4',
    'SufiHDpacket': '40',
    'loweboundonrho012': '41a',
    'GG22': '41b',
    'GG33': '41c',
    'inftranratecomplex': '42',
    'fig:complex-rate-figures': 'Fig. 5',
    'akhar12!!22': 'Remark 7',
    'sysconpendulum': '43',
    'AAmj': '44',
    'esunstablemode': '45',
    'simrespand': 'Fig. 6',
    'fig:exp_results': 'Fig. 7',
    'fig:sys-components': 'Fig. 8',
    'tam733': 'Remark 8',
    'JasonM': '46',
    'Shouro2': '47',
    'Shouro4': '48',
    'Shouro6': '49',
    'fjenieo111': '50',
    'so135w22': '51',
    'MDF77': '52',
    'fig:graphs-M': 'Fig. 9',
    'fig:graphs-J': 'Fig. 10',
    'fig:graphs-rs-rho0': 'Fig. 11',
    'fig:graphs-rs-b': 'Fig. 12',
    'alg:encoder': 'Algorithm 1',
    'alg:decoder': 'Algorithm 2',
}


def ref(label: str) -> str:
    """How the compiled paper names `label`: 'eq. (21)', 'Lemma 2', 'Theorem 4', 'Fig. 3'."""
    try:
        number = NUMBERS[label]
    except KeyError:
        raise KeyError(f"the paper numbers no label {label!r}; the labels it numbers are in ncs.paper.NUMBERS") from None
    return f"eq. ({number})" if number[0].isdigit() else number


def cite(label: str) -> str:
    """`label` as a reader of the compiled paper finds it: 'eq. (21)', 'Lemma 1'; 'uppertrig1234 x g'
    as 'eq. (16) x g'. A name the paper does not number (a rule of ncs's own, an equation of
    docs/: 'A/ln2', 'nt-stamp') stays as it is."""
    base, sep, rest = label.partition(" x ")
    if base in NUMBERS:
        return ref(base) + (f" x {rest}" if sep else "")
    return label


_ANY = "|".join(re.escape(k) for k in sorted(NUMBERS, key=len, reverse=True))
# a label is taken with its prefix ("eq. calculation", "Fig. encoder": some labels are English
# words), or alone where no word could be it ("eq:jump-upp-suffpart", "efkfek!!!45hgree")
_LABELS = re.compile(rf"(?:\b(?:eq\.|Lemma|Theorem|Fig\.|Remark) ?({_ANY})|(?<![\w!:-])({_ANY}))(?![\w!-]|:\w)")


def cite_all(text: str) -> str:
    """`text` with each of the paper's labels in it ('eq. efkfek!!!45hgree', 'Lemma lem:uperboundz',
    'eq:jump-upp-suffpart') as `cite` gives it: for prose written in labels, shown to a person."""
    def one(m: re.Match[str]) -> str:
        label = m.group(1) or m.group(2)
        return cite(label) if m.group(1) or not label.isalpha() else m.group(0)

    return _LABELS.sub(one, text)
