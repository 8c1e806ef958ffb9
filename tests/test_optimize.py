"""`ncs design`: a better rho0 at the same error bound, confirmed by running it."""

from __future__ import annotations

import pytest

from ncs.scheme import theory
from ncs.studies.optimize import design_report, largest_J

from support import load


def test_design_beats_the_papers_choice_and_the_run_confirms_it() -> None:
    r = design_report(load("scalar.toml", 'plant.disturbance.kind="worst"', "duration=100"))
    paper, designed = r["paper"], r["designed"]
    assert designed["rate_bound"] < paper["rate_bound"]
    assert designed["R_s"] < paper["R_s"]  # measured, under the worst constant disturbance
    # the same worst-case estimation error (Lemma lem:uperboundz) for both
    bound = theory.error_bound(r["eigenvalue"], designed["J"], r["M"], r["gamma"]).value
    assert bound == pytest.approx(r["error_limit"], rel=1e-9)


def test_largest_J_inverts_the_error_bound() -> None:
    A, M, gamma = 5.5651, 0.4, 0.05
    J = largest_J(A, M, gamma, 0.8)
    assert theory.error_bound(A, J, M, gamma).value == pytest.approx(0.8)
