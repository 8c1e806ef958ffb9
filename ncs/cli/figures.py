"""`ncs figures`: the paper's figures from the shipped scenarios, in one command."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from ncs.cli import options


@click.command()
@click.option("--out", "out_dir", type=click.Path(file_okay=False), default="figures", show_default=True,
              help="Folder for the PNG, PDF and CSV files and index.md.")
@click.option("--quick", is_flag=True,
              help="Short runs and few seeds: a check of every figure in under a minute (2 cores).")
@click.option("--signed", is_flag=True, help="Draw z with its sign in Fig. 6(a) (the paper draws |z|).")
@click.option("-j", "--jobs", type=click.IntRange(min=1), default=2, show_default=True, help="Worker processes.")
@options.as_json
def figures(out_dir: str, quick: bool, signed: bool, jobs: int, as_json: bool) -> None:
    """Regenerate every figure of the paper a run can reproduce (Figs. 3, 4, 5 and 6 (a)-(d)), and
    R_s of the timing, no-timing and periodic schemes on the scalar plant and the pendulum, the
    loops a shared link carries per scheme against its capacity (docs/network.md), with
    index.md beside what the paper states and whether the figures' numbers show it. A line per
    figure as it is written; a progress bar on a terminal."""
    from dataclasses import replace

    from tqdm import tqdm

    from ncs.studies import capacity_figure, compare_figures
    from ncs.studies import figures as study

    settings = replace(study.QUICK if quick else study.FULL, jobs=jobs)
    out = Path(out_dir)
    total = study.runs_total(settings) + compare_figures.runs_total(settings) + capacity_figure.runs_total(settings)
    with tqdm(total=total, desc="figures", unit="run", disable=None, file=sys.stderr) as bar:

        def written(f: study.Figure) -> None:
            if not as_json:  # beside the bar when there is one, on its own line when not
                bar.write(f"{study.plain(f.title)}: " + ", ".join(p.name for p in f.files), file=sys.stdout)

        made, seconds = study.make_all(out, settings, bar.update, signed, written, (compare_figures.make, capacity_figure.make))
    files = [str(p) for f in made for p in f.files] + [str(out / "index.md")]
    if as_json:
        click.echo(json.dumps({"seconds": seconds, "settings": settings.label,
                               "figures": [{"name": f.name, "paper": f.paper_figure, "title": study.plain(f.title),
                                            "files": [str(p) for p in f.files], "measured": f.measured,
                                            "claims": [{"statement": c.statement, "holds": c.holds,
                                                        "verdict": c.verdict, "evidence": c.evidence,
                                                        "construction": c.construction} for c in f.claims]}
                                           for f in made], "index": str(out / "index.md")}, indent=2))
        return
    failing = sum(c.holds is False for f in made for c in f.claims)
    click.echo(f"{len(files)} files in {out}/ in {seconds:.1f} s ({settings.label}); see {out / 'index.md'}"
               + (f" ({failing} statement(s) of the paper these numbers do not show)" if failing else ""))
