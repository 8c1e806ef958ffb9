"""`ncs figures --quick`: every figure and CSV written, the CSVs say what the paper says, the index
says where the figures' own numbers do not, and everything a person reads names the paper's
equations and figures by their numbers and each mode by one name."""

from __future__ import annotations

import csv
import json
import math
import re
import subprocess
import sys
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import pytest

import ncs

from support import ROOT, tex_labels_in

FIGURES = ("fig3-scalar-rates", "fig6a-pendulum-error", "fig6b-pendulum-mode", "fig6c-pendulum-states",
           "fig6d-pendulum-rates", "fig4-complex-error", "fig5-complex-rates", "loss", "loss-moment")
COMPARE = ("compare-scalar", "compare-pendulum")  # R_s of each scheme (ncs.studies.compare_figures)
CAPACITY = ("capacity",)  # loops a link carries (ncs.studies.capacity_figure)
TEXTS = ROOT / "tests" / "figure_texts.py"


def _curves(path: Path) -> dict[str, list[tuple[float, float, str]]]:
    out: dict[str, list[tuple[float, float, str]]] = defaultdict(list)
    with open(path) as f:
        for row in csv.DictReader(f):
            out[row["curve"]].append((float(row["x"]), float(row["y"]), row["note"]))
    return out


@dataclass(frozen=True)
class Made:
    out: Path  # ncs figures --quick's folder
    plots: Path  # ncs analyze --plots of its Fig. 6 run
    stdout: str  # of ncs figures, not a terminal
    texts: dict[str, list[str]]  # every text each figure draws, by file stem, both commands'


@pytest.fixture(scope="module")
def figures(tmp_path_factory: pytest.TempPathFactory) -> Made:
    root = tmp_path_factory.mktemp("figures")
    out, plots, texts = root / "figures", root / "plots", root / "texts.jsonl"
    done = subprocess.run([sys.executable, str(TEXTS), str(texts), "figures", "--quick", "--out", str(out)],
                          check=True, timeout=300, capture_output=True, text=True)
    subprocess.run([sys.executable, str(TEXTS), str(texts), "analyze", str(out / "runs" / "fig6-abc.mcap"),
                    "--plots", str(plots)], check=True, timeout=120, capture_output=True)
    drawn: dict[str, list[str]] = defaultdict(list)
    for line in texts.read_text().splitlines():
        record = json.loads(line)
        drawn[str(Path(record["file"]).relative_to(root).with_suffix(""))] += record["texts"]
    return Made(out, plots, done.stdout, dict(drawn))


@pytest.mark.timeout(300)
def test_every_figure_and_csv_is_written_and_indexed(figures: Made) -> None:
    index = (figures.out / "index.md").read_text()
    for name in FIGURES + COMPARE + CAPACITY:
        for suffix in (".png", ".pdf", ".csv"):
            assert (figures.out / f"{name}{suffix}").stat().st_size > 0, f"{name}{suffix}"
        assert f"({name}.png)" in index
        assert f"figures/{name}" in figures.texts, f"{name} drew nothing the test saw"


@pytest.mark.timeout(300)
def test_a_line_per_figure_when_the_output_is_not_a_terminal(figures: Made) -> None:
    """Piped, there is no progress bar: each figure says it is written, in the order made, then the total."""
    lines = figures.stdout.splitlines()
    assert len(lines) == len(FIGURES) + len(COMPARE) + len(CAPACITY) + 1
    for line, name in zip(lines, ("fig3-", "fig6a-", "fig6b-", "fig6c-", "fig6d-", "fig4-", "fig5-")):
        assert line.startswith(f"Fig. {name[3:-1].rstrip('abcd')}") and f"{name}" in line, line
    assert [line.split(": ")[-1].split(".")[0] for line in lines[len(FIGURES):-1]] == list(COMPARE + CAPACITY)
    assert lines[-1].startswith("37 files in ")


@pytest.mark.timeout(300)
def test_no_latex_label_where_a_person_reads(figures: Made) -> None:
    """Titles, axis labels, legends and notes of every figure (ncs figures and ncs analyze --plots),
    the CSVs' curve names, index.md and the command's output name the paper's equations and figures
    by their numbers, never by their LaTeX labels; a CSV's curve names are plain text, no TeX."""
    for stem, texts in figures.texts.items():
        for text in texts:
            assert not tex_labels_in(text), f"{stem}: {text!r}"
    for path in [*figures.out.glob("*.csv"), *figures.plots.glob("*.csv")]:
        for name in _curves(path):
            assert not tex_labels_in(name) and "$" not in name and "\\" not in name, f"{path.name}: {name!r}"
    for text in ((figures.out / "index.md").read_text(), figures.stdout):
        assert not tex_labels_in(text), tex_labels_in(text)


MODE = re.compile(r"(?<!paper's )mode (\d+)|\\(?:tilde|hat) [sz]_\{(\d+)\}")


@pytest.mark.timeout(300)
def test_one_name_per_mode(figures: Made) -> None:
    """The pendulum's unstable mode is mode 1 (z~_1, s~_1, s^_1) in Fig. 6 (a) and (b), in ncs analyze
    --plots and in their CSVs; the paper's own number for it (s~4) only as the paper's."""
    texts = [t for stem, ts in figures.texts.items() if "fig6a" in stem or "fig6b" in stem or "plots/" in stem
             for t in ts]
    for path in [figures.out / "fig6a-pendulum-error.csv", figures.out / "fig6b-pendulum-mode.csv",
                 *figures.plots.glob("*.csv")]:
        texts += list(_curves(path))
    named = {n for t in texts for m in MODE.finditer(t) for n in m.groups() if n}
    assert named == {"1"}, sorted(t for t in texts if MODE.search(t) and "mode 1" not in t)
    assert any("the paper's mode 4" in t for t in texts)


@pytest.mark.timeout(300)
def test_the_index_says_where_the_numbers_do_not_show_the_paper(figures: Made) -> None:
    """Fig. 6(c): ISpS judged per mode, the pendulum's marginal mode drifting (the paper's claim does
    not hold); Fig. 6(d): the measured rate checked for every seed under uniform and worst w (under
    the worst it is above A/ln 2 at every gamma); Fig. 5's statements rest on its garbled lambda and
    cannot be checked, and its measured rate is no claim; Fig. 3's eq. (21) below A/ln 2 at small
    gamma holds. No empty list reads "gamma = none s"; the index says it is --quick."""
    index = (figures.out / "index.md").read_text()
    fig6c = index[index.index("## Fig. 6(c)"):index.index("## Fig. 6(d)")]
    assert "**does not hold here**: the plant is ISpS: every mode's estimation error stays within" in fig6c
    assert "mode 2 (eigenvalue 0, estimated open loop): drifts" in fig6c
    fig6d = index[index.index("## Fig. 6(d)"):index.index("## Fig. 4")]
    assert "**holds**: for small gamma, under uniform w (the scenario's, M = 0.2), the measured" in fig6d
    assert "**does not hold here**: for small gamma, under the worst constant w" in fig6d
    assert "every one of its 2 seed(s)" in fig6d and "mean" not in fig6d.split("| these runs")[0]
    fig5 = index[index.index("## Fig. 5"):index.index("## Packet loss")]
    checked = fig5.split("| these runs")[0]
    assert checked.count("**cannot be checked here**") == 2 and "**holds**" not in checked
    assert "the caption's lambda" in checked and "measured" not in checked
    fig3 = index[index.index("## Fig. 3"):index.index("## Fig. 6(a)")]
    assert "**holds**: for small gamma, the sufficient rate eq. (21) is below" in fig3
    assert "Where these numbers do not show what the paper states" in index and "--quick:" in index
    assert "none s" not in index


def test_figures_folder_is_ignored_by_git() -> None:
    assert "figures/" in (ROOT / ".gitignore").read_text().splitlines()


def _measured_against_data_rate(path: Path, data_rate_curve: str) -> tuple[list[tuple[float, float, str]], float]:
    curves = _curves(path)
    mean = sorted(curves["measured R_s mean"])
    line = curves[data_rate_curve][0][1]
    return mean, line


@pytest.mark.timeout(300)
def test_pendulum_rate_crosses_the_data_rate_line(figures: Made) -> None:
    """Fig. 6(d): below A/ln 2 at the smallest gamma (timing carries information), above at the
    largest (measured here: about 5.3 and 11 bit/s against 8.03)."""
    mean, line = _measured_against_data_rate(figures.out / "fig6d-pendulum-rates.csv", "data-rate theorem A/ln 2")
    assert mean[0][1] < 0.8 * line < line * 1.2 < mean[-1][1]


@pytest.mark.timeout(300)
def test_scalar_sufficient_bound_below_data_rate_at_small_gamma(figures: Made) -> None:
    """Fig. 3: eq. (21) below A/ln 2 at small gamma, above it at the largest; and the necessary bound
    is drawn as valid only where its hypotheses hold, never above the sufficient one."""
    curves = _curves(figures.out / "fig3-scalar-rates.csv")
    line = curves["data-rate theorem A/ln 2"][0][1]
    sufficient = sorted(curves["sufficient R_s with real g (eq. (21))"])
    assert sufficient[0][1] < line < sufficient[-1][1]
    necessary = dict((x, (y, note)) for x, y, note in curves["necessary R_s (eq. (34))"])
    for x, y, _ in sufficient:
        nec, note = necessary[x]
        assert note == "not valid" or nec <= y


@pytest.mark.timeout(300)
def test_run_figures_hold_their_bounds(figures: Made) -> None:
    """Fig. 6(a): |z~_1| never above Lemma 1's bound, every packet marked at J."""
    curves = _curves(figures.out / "fig6a-pendulum-error.csv")
    z = curves["|z| mode 1"]
    bound = curves["Lemma 1: bound on |z| mode 1"][0][1]
    J = curves["J mode 1"][0][1]
    assert z and max(v for _, v, _ in z) <= bound
    assert curves["sent mode 1"] and all(abs(y - J) < 1e-12 for _, y, _ in curves["sent mode 1"])


@pytest.mark.timeout(300)
@pytest.mark.parametrize("name", COMPARE)
def test_the_comparison_figures_show_timing_below_no_timing(figures: Made, name: str) -> None:
    """R_s of the timing, no-timing (horizon-free) and periodic schemes on the same points (ncs compare),
    a panel per disturbance, and the index holds the thesis to these numbers under each disturbance
    apart, for every seed: a measured claim (no-timing's packet does not grow with the run), so its
    verdict is what the CSV's seed ranges show. Under the scenario's uniform disturbance every seed of
    timing is below every seed of no-timing at every gamma; under the worst one the scalar plant's
    ranking can flip (docs/no-timing.md, docs/compare.md), and the index says where."""
    curves = _curves(figures.out / f"{name}.csv")
    index = (figures.out / "index.md").read_text()
    section = index[index.index(f"({name}.png)"):]
    section = section[:section.index("\n## ")] if "\n## " in section else section
    for under in ("scenario", "worst"):  # a panel each, every point under both
        timing, blind = sorted(curves[f"timing R_s max [{under}]"]), sorted(curves[f"no-timing R_s min [{under}]"])
        assert len(timing) >= 4 and [x for x, _, _ in timing] == [x for x, _, _ in blind]
        apart = all(b > t for (_, t, _), (_, b, _) in zip(timing, blind))  # every seed above every seed
        assert apart or under == "worst", (under, timing, blind)
        assert {f"periodic R_s mean [{under}]", f"periodic bound [{under}]",
                f"data-rate theorem A/ln 2 [{under}]"} <= set(curves)
        verdict = "holds" if apart else "does not hold here"
        words = {"scenario": "the scenario's disturbance", "worst": "the worst disturbance"}[under]
        assert (f"**{verdict}**: the decoder that reads the reception time needs fewer bits per second than the one "
                f"that does not, under {words} (") in section, (under, verdict)
        floors = [note for _, _, note in sorted(curves[f"periodic R_s mean [{under}]"])]
        assert all("; T >= (D + 1) dt = " in note for note in floors) and len(set(floors)) == len(floors)  # moves with gamma
    assert {note for _, _, note in curves["timing R_s mean [worst]"]} == {
        f"w adversarial, M = {ncs.load(name.removeprefix('compare-')).plant.disturbance.bound:g}; "
        "delays adversarial up to gamma; H = 5 s"}  # ncs figures --quick: a quarter of its 20 s sweeps
    assert "by construction" not in section
    assert "each under scenario (w uniform" in section and "and worst (w adversarial" in section
    assert "H = duration = " in section


@pytest.mark.timeout(300)
def test_the_capacity_figure_counts_loops_per_scheme_and_framing(figures: Made) -> None:
    """--quick: 5 and 50 kbit/s, T = 0.5 s. A curve per scheme and framing; without framing the
    timing scheme carries more loops than no-timing (its packets are shorter), with 802.15.4 framing
    the three are within 10 % (the headers decide); the runs made (loops x ticks <= 20,000) held,
    and the index says each, with the conditions."""
    curves = _curves(figures.out / "capacity.csv")
    panels = ("payload only (overhead 0)", "802.15.4-like (PHY 6 + MAC 11 bytes: 136 bits)")
    counts = {(k, p): sorted(curves[f"{k} [{p}]"]) for k in ("timing", "no-timing", "periodic") for p in panels}
    assert all([x for x, _, _ in c] == [5000.0, 50000.0] and all(y >= 1 for _, y, _ in c) for c in counts.values())
    none, framed = panels
    assert all(t > n for (_, t, _), (_, n, _) in zip(counts["timing", none], counts["no-timing", none]))
    for i in range(2):
        ys = [counts[k, framed][i][1] for k in ("timing", "no-timing", "periodic")]
        assert max(ys) <= 1.1 * min(ys)
    assert {note for c in counts.values() for _, _, note in c} == {"confirmed by a run", "analytic count, no run"}
    index = (figures.out / "index.md").read_text()
    section = index[index.index("(capacity.png)"):]
    section = section[:section.index("\n## ")] if "\n## " in section else section
    assert section.count("**holds**") == 3 and "w uniform \\|w\\| <= M = 0.2" in section and "horizon T = 0.5 s" in section


def test_the_second_moment_figure_marks_p_star_and_levels_off_below_it(figures: Made) -> None:
    """--quick: 1 seed x 200 s per loss law on the scalar plant. Every law has its running average and
    its growth; p* = e^{-2 A (D + 1) dt} is marked; the independent losses up to 0.3 and the
    Gilbert-Elliott chain of rate 0.3 level off (growth within a factor 2 of 1: their averages
    concentrate, tests/test_loss_moment.py says why; the side above p* is held there, on 4 seeds)."""
    curves = _curves(figures.out / "loss-moment.csv")
    (limit, _, _), = curves["mean-square limit p*"]
    assert limit == pytest.approx(math.exp(-2 * 5.5651 * 10 * 0.005), rel=1e-6)
    growth = {name.removeprefix("growth, "): points[0] for name, points in curves.items() if name.startswith("growth, ")}
    assert len(growth) == 10 and all(f"running E|z|^2/J^2, {name}" in curves for name in growth)
    for name, (rate, value, _) in growth.items():
        if rate <= 0.3:
            assert 0.5 < value < 2, (name, value)


def test_the_loss_figure_shows_survival_with_and_without_recovery(figures: Made) -> None:
    """--quick: 2 seeds x 20 s per loss. Without recovery every run diverged by 20 s at loss 0.6;
    with it none did up to 0.24 (below both mean-square limits); at loss 0 none either way."""
    curves = _curves(figures.out / "loss.csv")
    for plant, A, D in (("pendulum", 5.564943580844677, 19), ("scalar", 5.5651, 9)):
        kept = sorted(curves[f"{plant}, recovery: diverged by 20 s"])
        lost = sorted(curves[f"{plant}, paper's packet: diverged by 20 s"])
        assert kept[0][:2] == lost[0][:2] == (0.0, 0.0)
        assert lost[-1][:2] == (0.6, 1.0)
        assert all(y == 0 for x, y, _ in kept if x <= 0.25)
        (limit, _, _), = curves[f"{plant} mean-square loss limit with recovery"]
        assert limit == pytest.approx(math.exp(-2 * A * (D + 1) * 0.005), rel=1e-6)
        assert f"{plant}, paper's packet: diverged by 2 s" in curves and f"{plant}, recovery: R_s mean" in curves
