"""How a result shows itself in a notebook: the one protocol `Run`, `Sweep`, `Comparison` and
`TheoryReport` share (ncs.api, ncs.studies.compare, ncs.verdict.summary).

`repr` is one line (what it is, its digest or its rows, ok); `str` is the text `ncs` prints;
`_repr_html_` is a compact table (digest, R_s against its bounds, the checks), a few kB whatever
the run's length; `to_pandas()` a table of numbers; `plot()` a matplotlib Figure (ncs.record.plots).
pandas and matplotlib are imported only when asked for.
"""

from __future__ import annotations

import html
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    import pandas


class Check(Protocol):
    """What this module reads of a check (ncs.verdict.summary.Check, which imports this module: a
    protocol here keeps the two from importing each other)."""

    @property
    def name(self) -> str: ...
    @property
    def held(self) -> bool: ...
    @property
    def violations(self) -> int: ...
    @property
    def of(self) -> int: ...
    @property
    def unit(self) -> str: ...
    @property
    def violations_assumed(self) -> int: ...

SHOWN_ROWS = 24  # rows an HTML table shows before it says how many more there are
PER_MODE = ("g", "J", "bits_per_packet")  # a value per channel mode, "/"-joined in a sweep's rows


def pandas_module() -> Any:
    """pandas, or an ImportError saying how to install it (an optional extra of ncs)."""
    try:
        import pandas
    except ImportError:
        raise ImportError("to_pandas() needs pandas: pip install 'ncs[pandas]'") from None
    return pandas


def frame(rows: Sequence[Mapping[str, Any]]) -> pandas.DataFrame:
    """`rows` as a DataFrame whose per-mode columns are numbers: `g` "5" becomes the integer 5;
    a plant of several channel modes, "5/3", gets a column per mode instead (g1 = 5, g2 = 3)."""
    pd = pandas_module()
    df = pd.DataFrame([{k: v for k, v in r.items() if k != "checks"} for r in rows])
    for column in PER_MODE:
        if column not in df.columns or df[column].dtype.kind in "iuf":
            continue
        parts = df[column].fillna("").astype(str).str.split("/")
        width = int(parts.map(len).max()) if len(df) else 0
        if width <= 1:
            df[column] = pd.to_numeric(df[column].replace("", None), errors="coerce")
            continue
        at = df.columns.get_loc(column)
        df = df.drop(columns=column)
        for i in range(width):
            df.insert(at + i, f"{column}{i + 1}", pd.to_numeric(parts.str[i].replace("", None), errors="coerce"))
    return df


def number(v: Any, digits: int = 4) -> str:
    """`v` as a table cell: `digits` significant digits, "-" for None or nan."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, complex):
        return number(v.real, digits) if v.imag == 0 else f"{v.real:.{digits}g}{v.imag:+.{digits}g}i"
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return str(v)
    return f"{v:.{digits}g}"


def verdict(checks: Iterable[Check]) -> str:
    """'12 checks hold' or '2 of 12 checks broken'."""
    checks = list(checks)
    bad = sum(not c.held for c in checks)
    noun = "check" if len(checks) == 1 else "checks"
    return f"{len(checks)} {noun} hold" if not bad else f"{bad} of {len(checks)} {noun} broken"


def table(head: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """An HTML table of `head` and `rows` (cells as text, escaped), cut after SHOWN_ROWS rows."""
    cells = "".join(f"<th>{html.escape(str(h))}</th>" for h in head)
    body = ["<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows[:SHOWN_ROWS]]
    if len(rows) > SHOWN_ROWS:
        body.append(f'<tr><td colspan="{len(head)}">… {len(rows) - SHOWN_ROWS} more (to_pandas() has all)</td></tr>')
    return f'<table style="font-size:smaller"><tr>{cells}</tr>{"".join(body)}</table>'


def broken_checks(checks: Iterable[Check]) -> str:
    """The checks that broke as an HTML table, or "" when every one held."""
    bad = [c for c in checks if not c.held]
    if not bad:
        return ""
    return table(("broken check", "violations", "of", "with every assumption holding"),
                 [(c.name, c.violations, f"{c.of} {c.unit}", c.violations_assumed) for c in bad])


def card(title: str, parts: Iterable[str]) -> str:
    """A result's HTML: its title line (escaped), then its tables."""
    return f"<div><b>{html.escape(title)}</b>{''.join(parts)}</div>"


def _mode_rates(m: Any) -> tuple[Any, ...]:
    """A channel mode's measured R_s and the bounds beside it: the run's own, the paper's
    sufficient and necessary ones, the data-rate theorem's (None where the kind has none)."""
    sufficient, necessary = m.sufficient_rate, m.necessary_rate
    return (f"mode {m.mode} ({m.kind})", m.g, number(m.R_s), number(m.R_s_bound_run),
            number(None if sufficient is None else sufficient.value),
            number(None if necessary is None else necessary.value) + ("" if necessary is None or necessary.valid
                                                                      else " (n/a)"),
            number(m.data_rate.value))


RATE_HEAD = ("", "g (bits)", "R_s (bit/s)", "bound of the run", "sufficient", "necessary", "A/ln 2")


def run_card(s: Any, planned: int, ok: bool) -> str:
    """A run's HTML (`s` its RunSummary, `planned` the ticks asked for, `ok` its verdict): the
    digest and the run's figures, each channel mode's R_s against its bounds, the broken checks."""
    figures = table(("digest", "ticks", "R_s (bit/s)", "packets", "checks"),
                    [(s.digest, f"{s.ticks} of {planned}", number(s.R_s), s.packets, verdict(s.all_checks))])
    title = (f"ncs.Run {s.scenario}: {s.duration:g} s, gamma {s.gamma:g} s, disturbance {s.disturbance} "
             f"(M = {s.M:g}), seed {s.seed}, scheme {s.scheme}: {'ok' if ok else 'NOT ok'}")
    return card(title, [figures, table(RATE_HEAD, [_mode_rates(m) for m in s.modes]), broken_checks(s.all_checks)])


def sweep_card(title: str, points: Sequence[Mapping[str, Any]], keys: Sequence[str], checks: Sequence[Check]) -> str:
    """A sweep's HTML: a line per grid point (R_s over the seeds against the point's bounds), the checks."""
    head = (*keys, "seeds", "R_s mean", "min", "max", "bound of the run", "sufficient", "necessary", "A/ln 2", "not ok")
    rows = [(*(number(p[k], 6) for k in keys), p["seeds"], number(p["R_s_mean"]), number(p["R_s_min"]),
             number(p["R_s_max"]), number(p["R_s_bound_run"]), number(p["R_s_sufficient"]),
             number(p["R_s_necessary"]) + ("" if p["R_s_necessary_valid"] else " (n/a)"), number(p["data_rate"]),
             p["runs_not_ok"]) for p in points]
    return card(title, [table(head, rows), f"<div>{html.escape(verdict(checks))}</div>", broken_checks(checks)])


LOOP_HEAD = ("loop", "seed", "digest", "R_s (bit/s)", "packets", "delay max (s)", "held to (s)", "past gamma", "checks")


def loops_rows(s: Any) -> list[dict[str, Any]]:
    """A run of many loops (`s` its LoopsSummary) as a row per loop: its own figures, and what the
    shared network did to its packets (delay max, the bound it was held to, delays past gamma)."""
    per = {n.loop: n for n in s.network.per_loop} if s.network is not None else {}
    rows = []
    for i, r in enumerate(s.loops):
        net = per.get(i)
        rows.append({"loop": i, "seed": r.seed, "digest": r.digest, "R_s": r.R_s, "packets": r.packets,
                     "delivered": r.delivered, "ok": r.ok, "assumptions_held": r.assumptions_held,
                     "delay_max": None if net is None else net.delay_max,
                     "delay_bound": None if net is None else net.delay_bound,
                     "design_bound": None if net is None else net.design_bound,
                     "delays_past_gamma": sum(m.delays_over_gamma for m in r.modes),
                     "dropped": 0 if net is None else sum(net.dropped.values()),
                     "utilization": None if net is None else net.utilization, "gamma": r.gamma})
    return rows


def loops_card(title: str, s: Any) -> str:
    """A run of many loops' HTML: the network's line, a line per loop, the broken checks."""
    parts = []
    if (net := s.network) is not None:
        parts.append(table(("network", "loops", "capacity (bit/s)", "delay max (s)", "derived bound (s)",
                            "past gamma", "dropped", "utilization"),
                           [(net.kind, net.loops, number(net.capacity), number(net.delay_max), number(net.delay_bound),
                             net.delays_past_gamma, sum(net.dropped.values()), number(net.utilization))]))
    rows = [(r["loop"], r["seed"], r["digest"], number(r["R_s"]), r["packets"], number(r["delay_max"]),
             number(r["delay_bound"]), r["delays_past_gamma"], verdict(c for c in s.loops[r["loop"]].all_checks))
            for r in loops_rows(s)]
    parts += [table(LOOP_HEAD, rows), broken_checks(s.broken)]
    return card(title, parts)
