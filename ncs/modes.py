"""Modal decomposition of the plant: A = P diag(lambda) P^-1, and the exact discrete-time model.

Convention: unit-norm eigenvectors (columns of P), each scaled so that its largest component is
real and positive; modes sorted by decreasing real part. The scaling matters: the modal
coordinates s = P^-1 x, and therefore J and the modes' disturbance bounds, are expressed in it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.linalg import expm

from ncs.errors import ScenarioError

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


def _tolerance(A: np.ndarray) -> float:
    return 1e-9 * max(1.0, float(np.linalg.norm(A, ord=np.inf)))


def decompose(A: np.ndarray) -> ModalForm:
    """Diagonalize A; raises ScenarioError for a matrix the mode-by-mode scheme cannot handle."""
    values, vectors = np.linalg.eig(A)
    tol = _tolerance(A)
    values = np.where(np.abs(values.real) <= tol, 1j * values.imag, values)  # exact 0 real part
    values = np.where(np.abs(values.imag) <= tol, values.real + 0j, values)
    condition = float(np.linalg.cond(vectors))
    if not np.isfinite(condition) or condition > 1e10:
        raise ScenarioError(
            "plant.A: is not diagonalizable (eigenvector matrix condition number "
            f"{condition:.3g}); the scheme works mode by mode and needs A = P diag(lambda) P^-1")
    order = sorted(range(len(values)), key=lambda i: (-values[i].real, -values[i].imag))
    P = np.empty(vectors.shape, dtype=complex)
    for col, i in enumerate(order):
        v = vectors[:, i] / np.linalg.norm(vectors[:, i])
        big = int(np.argmax(np.abs(v)))
        v = v * (abs(v[big]) / v[big])
        if values[i].imag == 0:
            v = v.real + 0j
        P[:, col] = v
    Pinv = np.linalg.inv(P)
    modes = []
    for col, i in enumerate(order):
        lam = complex(values[i])
        kind: ModeKind = "unstable" if lam.real > 0 else "marginal" if lam.real == 0 else "stable"
        modes.append(Mode(col, lam, tuple(complex(c) for c in P[:, col]), tuple(complex(c) for c in Pinv[col, :]), kind))
    return ModalForm(tuple(modes), condition)


@dataclass(frozen=True)
class Discrete:
    """x_{k+1} = Ad x_k + Bd u_k + Wd w_k, exact for u and w held constant over each tick."""

    Ad: Matrix
    Bd: Matrix
    Wd: Matrix


def discretize(A: np.ndarray, B: np.ndarray, dt: float) -> Discrete:
    """Exact zero-order hold: expm of [[A, B, I], [0, 0, 0]] dt gives Ad, Bd and Wd at once."""
    n, m = B.shape
    big = np.zeros((2 * n + m, 2 * n + m))
    big[:n, :n] = A
    big[:n, n:n + m] = B
    big[:n, n + m:] = np.eye(n)
    phi = expm(big * dt)
    return Discrete(_tuples(phi[:n, :n]), _tuples(phi[:n, n:n + m]), _tuples(phi[:n, n + m:]))


def _tuples(M: np.ndarray) -> Matrix:
    return tuple(tuple(float(v) for v in row) for row in M)


def check_closed_loop(A: np.ndarray, B: np.ndarray, K: np.ndarray) -> None:
    """Proposition practicalstb needs A - BK Hurwitz for u = -K x^ to render the plant ISpS."""
    eig = np.linalg.eigvals(A - B @ K)
    worst = eig[np.argmax(eig.real)]
    if worst.real >= 0:
        raise ScenarioError(
            f"controller.K: A - BK has an eigenvalue {complex(worst):.4g} with Re >= 0; u = -K x^ "
            "must make A - BK Hurwitz (Proposition practicalstb)")
