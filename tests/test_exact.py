"""ncs.numeric.exact: correctly rounded scalar functions and matrix results that match their definitions."""

from __future__ import annotations

import math

import mpmath
from hypothesis import given
from hypothesis import strategies as st

from ncs.numeric import exact

FINITE = st.floats(min_value=-700, max_value=700, allow_nan=False)


def _nearest(value: mpmath.mpf) -> float:
    with mpmath.workprec(300):
        return float(value)


@given(FINITE)
def test_exp_is_the_nearest_double(x: float) -> None:
    with mpmath.workprec(300):
        assert exact.exp(x) == _nearest(mpmath.exp(x))


@given(st.floats(min_value=-1e-3, max_value=1e-3, allow_nan=False))
def test_expm1_and_log1p_keep_tiny_arguments_accurate(x: float) -> None:
    with mpmath.workprec(400):
        assert exact.expm1(x) == _nearest(mpmath.expm1(x))
        if x > -1:
            assert exact.log1p(x) == _nearest(mpmath.log1p(x))


@given(st.integers(min_value=-1000, max_value=1000))
def test_log2_is_exact_on_powers_of_two(k: int) -> None:
    # g = ceil(1 + log2(...)) must never flip at a whole number because of the last bit
    assert exact.log2(2.0 ** k) == k


@given(st.floats(min_value=-100, max_value=100, allow_nan=False), st.floats(min_value=-100, max_value=100, allow_nan=False))
def test_trigonometry_and_complex_exp(x: float, y: float) -> None:
    with mpmath.workprec(300):
        assert exact.sin(x) == _nearest(mpmath.sin(x)) and exact.cos(x) == _nearest(mpmath.cos(x))
        if x != 0 and y != 0:
            assert exact.atan2(y, x) == _nearest(mpmath.atan2(y, x))
        z = exact.cexp(complex(x / 20, y))
        w = mpmath.exp(mpmath.mpc(x / 20, y))
        assert abs(z.real - float(w.real)) <= math.ulp(float(w.real)) and abs(z.imag - float(w.imag)) <= math.ulp(float(w.imag))


def test_domain_errors_are_those_of_the_math_module() -> None:
    for call in (lambda: exact.log(0.0), lambda: exact.log1p(-1.0), lambda: exact.asin(2.0), lambda: exact.sin(math.inf)):
        try:
            call()
        except ValueError:
            continue
        raise AssertionError("expected a ValueError")
    assert exact.exp(1e6) == math.inf and exact.expm1(-math.inf) == -1.0


def test_matrix_functions_invert_each_other() -> None:
    A = ((0.0, 1.0), (-2.0, -3.0))
    E = exact.expm(A)
    L = exact.logm(E)
    assert all(abs(L[i][j].real - A[i][j]) < 1e-14 and abs(L[i][j].imag) < 1e-14 for i in range(2) for j in range(2))
    X = exact.solve(E, ((1.0,), (0.0,)))
    back = exact.matmul(E, X)
    assert abs(back[0][0] - 1.0) < 1e-15 and abs(back[1][0]) < 1e-15
    assert sorted(e.real for e in exact.eigenvalues(A)) == [-2.0, -1.0]
