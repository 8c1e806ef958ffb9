"""Modal decomposition of the plant: A = P diag(lambda) P^-1, and the exact discrete-time model.

Convention: unit-norm eigenvectors (columns of P), each scaled so that its largest component is
real and positive; modes sorted by decreasing real part. The scaling matters: the modal
coordinates s = P^-1 x, and therefore J and the modes' disturbance bounds, are expressed in it.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from ncs.errors import ScenarioError
from ncs.numeric import exact
from ncs.paper import cite

ModeKind = Literal["unstable", "marginal", "stable"]
Vector = tuple[float, ...]
Matrix = tuple[Vector, ...]


@dataclass(frozen=True)
class Mode:
    index: int  # position in the sorted modal form (0-based)
    eigenvalue: complex
    vector: tuple[complex, ...]  # column of P
    row: tuple[complex, ...]  # row of P^-1: s_i = row . x
    kind: ModeKind

    @property
    def is_real(self) -> bool:
        return self.eigenvalue.imag == 0


@dataclass(frozen=True)
class ModalForm:
    modes: tuple[Mode, ...]
    condition_number: float


def _tolerance(A: Matrix) -> float:
    return 1e-9 * max(1.0, max(sum(abs(v) for v in row) for row in A))


def decompose(A: Sequence[Sequence[float]]) -> ModalForm:
    """Diagonalize A; raises ScenarioError for a matrix the mode-by-mode scheme cannot handle.

    Computed at exact.MATRIX_PREC bits and rounded once, so every machine gets the same P and
    P^-1 to the bit (see ncs/numeric/exact.py)."""
    return _decompose(exact.freeze(A))


@functools.lru_cache(maxsize=16)
def _decompose(A: Matrix) -> ModalForm:
    ctx = exact.context()
    values, vectors = ctx.eig(ctx.matrix(A))
    tol = _tolerance(A)
    cleaned = []
    for v in values:  # exact 0 real or imaginary parts where the eigen-solver leaves noise
        v = ctx.mpc(v)
        cleaned.append(ctx.mpc(0 if abs(v.real) <= tol else v.real, 0 if abs(v.imag) <= tol else v.imag))
    n = len(cleaned)
    order = sorted(range(n), key=lambda i: (-cleaned[i].real, -cleaned[i].imag))
    P = ctx.matrix(n, n)
    for col, i in enumerate(order):
        v = [ctx.mpc(vectors[r, i]) for r in range(n)]
        norm = ctx.sqrt(ctx.fsum(abs(c) ** 2 for c in v))
        v = [c / norm for c in v]
        largest = max(abs(c) for c in v)
        # the first component within rounding of the largest: ties (|v_1| = |v_2|) break by position
        big = next(r for r, c in enumerate(v) if abs(c) >= largest * (1 - ctx.mpf(2) ** -100))
        v = [c * (abs(v[big]) / v[big]) for c in v]
        for r in range(n):
            P[r, col] = ctx.mpc(v[r].real) if cleaned[i].imag == 0 else v[r]
    singular = ctx.svd_c(P, compute_uv=False)
    condition = float(singular[0] / singular[n - 1]) if singular[n - 1] != 0 else math.inf
    if not math.isfinite(condition) or condition > 1e10:
        raise ScenarioError(
            "plant.A: is not diagonalizable (eigenvector matrix condition number "
            f"{condition:.3g}); the scheme works mode by mode and needs A = P diag(lambda) P^-1")
    Pinv = ctx.inverse(P)
    modes = []
    for col, i in enumerate(order):
        lam = exact.to_complex(ctx, cleaned[i])
        kind: ModeKind = "unstable" if lam.real > 0 else "marginal" if lam.real == 0 else "stable"
        vector = tuple(exact.to_complex(ctx, P[r, col]) for r in range(n))
        row = tuple(exact.to_complex(ctx, Pinv[col, r]) for r in range(n))
        modes.append(Mode(col, lam, vector, row, kind))
    return ModalForm(tuple(modes), condition)


@dataclass(frozen=True)
class Discrete:
    """x_{k+1} = Ad x_k + Bd u_k + Wd w_k, exact for u and w held constant over each tick."""

    Ad: Matrix
    Bd: Matrix
    Wd: Matrix


def discretize(A: Sequence[Sequence[float]], B: Sequence[Sequence[float]], dt: float) -> Discrete:
    """Exact zero-order hold: expm of [[A, B, I], [0, 0, 0]] dt gives Ad, Bd and Wd at once."""
    n, m = len(B), len(B[0])
    size = 2 * n + m
    big = [[0.0] * size for _ in range(size)]
    for i in range(n):
        for j in range(n):
            big[i][j] = A[i][j] * dt
        for j in range(m):
            big[i][n + j] = B[i][j] * dt
        big[i][n + m + i] = dt
    phi = exact.expm(big)
    return Discrete(tuple(row[:n] for row in phi[:n]), tuple(row[n:n + m] for row in phi[:n]),
                    tuple(row[n + m:] for row in phi[:n]))


def check_closed_loop(A: Sequence[Sequence[float]], B: Sequence[Sequence[float]], K: Sequence[Sequence[float]]) -> None:
    """Proposition practicalstb needs A - BK Hurwitz for u = -K x^ to render the plant ISpS."""
    BK = exact.matmul(B, K)
    closed = [[a - bk for a, bk in zip(row_a, row_bk)] for row_a, row_bk in zip(A, BK)]
    worst = max(exact.eigenvalues(closed), key=lambda e: e.real)
    if worst.real >= 0:
        raise ScenarioError(
            f"controller.K: A - BK has an eigenvalue {complex(worst):.4g} with Re >= 0; u = -K x^ "
            f"must make A - BK Hurwitz ({cite('practicalstb')})")
