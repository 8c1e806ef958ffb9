"""`ncs figures --quick`: every figure and CSV written, the CSVs say what the paper says, the index lists all."""

from __future__ import annotations

import csv
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

FIGURES = ("comparision1", "simrespand-a", "simrespand-b", "simrespand-c", "simrespand-d", "triggering-cricle",
           "complex-rate-figures", "loss")


def _curves(path: Path) -> dict[str, list[tuple[float, float, str]]]:
    out: dict[str, list[tuple[float, float, str]]] = defaultdict(list)
    with open(path) as f:
        for row in csv.DictReader(f):
            out[row["curve"]].append((float(row["x"]), float(row["y"]), row["note"]))
    return out


@pytest.fixture(scope="module")
def figures(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("figures")
    subprocess.run([sys.executable, "-m", "ncs", "figures", "--quick", "--out", str(out)], check=True,
                   timeout=240, capture_output=True)
    return out


@pytest.mark.timeout(300)
def test_every_figure_and_csv_is_written_and_indexed(figures: Path) -> None:
    index = (figures / "index.md").read_text()
    for name in FIGURES:
        for suffix in (".png", ".pdf", ".csv"):
            assert (figures / f"{name}{suffix}").stat().st_size > 0, f"{name}{suffix}"
        assert f"({name}.png)" in index and f"Fig. `{name}`" in index


def _measured_against_data_rate(path: Path, data_rate_curve: str) -> tuple[list[tuple[float, float, str]], float]:
    curves = _curves(path)
    mean = sorted(curves["measured $R_s$ mean"])
    line = curves[data_rate_curve][0][1]
    return mean, line


@pytest.mark.timeout(300)
def test_pendulum_rate_crosses_the_data_rate_line(figures: Path) -> None:
    """Fig. simrespand(d): below A/ln 2 at the smallest gamma (timing carries information), above at the
    largest (measured here: about 5.3 and 11 bit/s against 8.03)."""
    mean, line = _measured_against_data_rate(figures / "simrespand-d.csv", r"data-rate theorem $A/\ln 2$")
    assert mean[0][1] < 0.8 * line < line * 1.2 < mean[-1][1]


@pytest.mark.timeout(300)
def test_scalar_sufficient_bound_below_data_rate_at_small_gamma(figures: Path) -> None:
    """Fig. comparision1: eq. inftranrate below A/ln 2 at small gamma, above it at the largest; and the
    necessary bound is drawn as valid only where its hypotheses hold, never above the sufficient one."""
    curves = _curves(figures / "comparision1.csv")
    line = curves[r"data-rate theorem $A/\ln 2$"][0][1]
    sufficient = sorted(curves[r"Theorem 1: sufficient $R_s$ with real $g$, inftranrate"])
    assert sufficient[0][1] < line < sufficient[-1][1]
    necessary = dict((x, (y, note)) for x, y, note in curves[r"Theorem 2: necessary $R_s$, necessT"])
    for x, y, _ in sufficient:
        nec, note = necessary[x]
        assert note == "not valid" or nec <= y


@pytest.mark.timeout(300)
def test_run_figures_hold_their_bounds(figures: Path) -> None:
    """Fig. simrespand(a): |z~4| never above Lemma 1's bound, every packet marked at J."""
    curves = _curves(figures / "simrespand-a.csv")
    z = curves[r"$|\tilde z_{4}|$"]
    bound = next(y for name, points in curves.items() if name.startswith("Lemma 1") for _, y, _ in points)
    J = next(y for name, points in curves.items() if name.startswith("$J$") for _, y, _ in points)
    assert z and max(v for _, v, _ in z) <= bound
    assert curves["sent"] and all(abs(y - J) < 1e-12 for _, y, _ in curves["sent"])


@pytest.mark.timeout(300)
def test_the_loss_figure_marks_where_each_plant_stops_being_bounded(figures: Path) -> None:
    curves = _curves(figures / "loss.csv")
    for plant in ("pendulum", "scalar"):
        (lost_from, _, _), = curves[f"{plant} unbounded from"]
        z = sorted(curves[f"{plant} worst |z|/J"])
        assert z[0][0] == 0 and z[0][1] < 3  # no loss: |z| stays near J, as Lemma lem:uperboundz bounds it
        assert 0 < lost_from <= z[-1][0] and all(y > 1e3 for x, y, _ in z if x >= lost_from)
        rate = sorted(curves[f"{plant} R_s mean"])
        assert rate[-1][1] > rate[0][1]  # every loss given up costs a retransmission
