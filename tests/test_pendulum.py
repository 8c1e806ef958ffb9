"""The paper's Appendix A pendulum over the channel: upright, |z| inside Lemma lem:uperboundz."""

from __future__ import annotations

import numpy as np
import pytest

from ncs.scheme import design
from ncs.verdict.report import format_summary
from ncs.verdict.summary import RunSummary

from support import load, sim


@pytest.mark.parametrize("gamma", [0.01, 0.05, 0.1])
@pytest.mark.parametrize("kind", ["uniform", "constant"])
def test_pendulum_stays_upright_within_the_bounds(gamma: float, kind: str) -> None:
    s = sim("pendulum.toml", f"channel.gamma={gamma}", f'plant.disturbance.kind="{kind}"')
    (mode,) = s["modes"]
    states = {x["name"]: x for x in s["states"]}
    assert states["phi"]["max_abs"] < 0.15  # rad: upright, well inside the linear model's range
    assert abs(states["phi"]["final"]) < 0.05
    assert mode["max_abs_z"] <= mode["z_bound"]  # Lemma lem:uperboundz
    assert mode["post_over"] == 0 and mode["receptions"] > 0  # eq. eq:jump-upp-suffpart
    assert mode["min_inter_event"] >= mode["inter_event_bound"]  # Lemma le:mine
    assert mode["max_delay"] <= gamma  # t_c - t_s <= gamma for the encoded t_s
    assert mode["R_s"] <= mode["R_s_bound_finite"]  # the bound the run obeys
    assert s["ok"], [c for c in s["checks"] if not c["ok"]]


def test_cart_drift_under_constant_disturbance_is_reported() -> None:
    """The eigenvalue-0 mode is estimated open loop: under a constant push the cart drifts."""
    s = sim("pendulum.toml", 'plant.disturbance.kind="constant"')
    y = next(x for x in s["states"] if x["name"] == "y")
    assert abs(y["final"]) > 1.0  # metres after 5 s: visible, not hidden
    assert f"y max|.| {y['max_abs']:.4g} final {y['final']:.4g}" in format_summary(RunSummary.from_dict(s))


def test_modal_form_of_the_printed_A() -> None:
    d = design.build(load("pendulum.toml"))
    eig = sorted(m.eigenvalue.real for m in d.modal.modes)
    # the printed eigenvalues are [0, -5.6041, -0.1428, 5.5651]; the printed A gives these
    assert eig == pytest.approx([-5.60393, -0.142811, 0.0, 5.56494], abs=1e-5)
    (cm,) = d.channel_modes
    assert np.linalg.norm(cm.vector) == pytest.approx(1.0)  # unit-norm eigenvectors
    assert cm.M_true / 0.2 == pytest.approx(3.398, abs=1e-3)  # M ||row(P^-1)||_1, not M
    assert cm.M == cm.M_true  # the design uses the mode's true bound by default


def test_paper_disturbance_bound_warns_and_diverges_under_worst_case() -> None:
    s = sim("pendulum.toml", 'scheme.disturbance_bound="paper"', 'plant.disturbance.kind="worst"')
    assert any("no longer guaranteed" in w for w in s["warnings"])
    assert not s["ok"]  # the printed design does not hold the bound the mode actually sees
    assert s["modes"][0]["max_abs_z"] > 100 * s["modes"][0]["z_bound"]


def test_marginal_mode_over_the_channel() -> None:
    s = sim("pendulum.toml", 'scheme.modes="unstable+marginal"', 'plant.disturbance.kind="constant"')
    marginal = next(m for m in s["modes"] if m["eigenvalue"] == 0)
    assert marginal["g"] == 1  # the A -> 0 limit of eq. efkfek!!!45hgree
    assert s["header_bits"] == 1  # two modes share the channel: one bit names the mode, and is counted
    assert marginal["max_abs_z"] <= marginal["z_bound"] and marginal["post_over"] == 0
    assert s["ok"]
