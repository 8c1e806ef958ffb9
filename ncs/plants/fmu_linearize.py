"""Numerical linearization of a plant known only through its one-step map x(h) = Phi(x(0), u).

A co-simulation FMU offers no derivatives, only steps. Central differences of Phi at the
operating point give the discrete model (Ad, Bd) over one step h; the continuous model follows
exactly from Ad = e^(A h) and Bd = (integral_0^h e^(A s) ds) B (computed in ncs.numeric.exact: the same
bits on every machine), so the result does not carry the O(h) error of (Phi - x)/h. The rate at
which the plant leaves the operating point unforced, |Phi(x_op, u_op) - x_op| / h, tells whether it is an equilibrium at all.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ncs.numeric import exact

Flow = Callable[[Sequence[float], Sequence[float]], Sequence[float]]

# relative perturbation: central differences then err by ~delta^2 f''' and ~1e-16/delta of round-off
DELTA = 1e-6


@dataclass(frozen=True)
class Linearization:
    A: list[list[float]]
    B: list[list[float]]
    rest_rate: float  # max |x'| at the operating point, estimated over one step


def linearize_flow(flow: Flow, n: int, m: int, h: float, scale: Sequence[float] | None = None) -> Linearization:
    """A, B of x' = A x + B u from `flow(x, u)`, the state after h from deviation x with u held.

    Deviations are about the operating point, so flow((0,)*n, (0,)*m) is the unforced step from it.
    `scale` sets each state's perturbation (DELTA * scale_j); inputs are perturbed by DELTA."""
    scale = list(scale) if scale is not None else [1.0] * n
    zero_x, zero_u = np.zeros(n), np.zeros(m)

    def column(dx: np.ndarray, du: np.ndarray, size: float) -> np.ndarray:
        plus = np.asarray(flow(tuple(dx), tuple(du)), dtype=float)
        minus = np.asarray(flow(tuple(-dx), tuple(-du)), dtype=float)
        return (plus - minus) / (2 * size)

    Ad = np.column_stack([column(np.eye(n)[j] * DELTA * scale[j], zero_u, DELTA * scale[j]) for j in range(n)])
    Bd = np.column_stack([column(zero_x, np.eye(m)[k] * DELTA, DELTA) for k in range(m)])
    rest = np.asarray(flow(tuple(zero_x), tuple(zero_u)), dtype=float)
    L = exact.logm(Ad.tolist())
    largest = max(1.0, max(abs(v) for row in L for v in row) / h)
    if max(abs(v.imag) for row in L for v in row) / h > 1e-9 * largest:
        raise ArithmeticError("the one-step map has no real logarithm: shorten the linearization step")
    A = [[v.real / h for v in row] for row in L]
    # Gamma = integral_0^h e^(A s) ds, the top-right block of expm([[A, I], [0, 0]] h)
    block = [[0.0] * (2 * n) for _ in range(2 * n)]
    for i in range(n):
        block[i][:n] = [a * h for a in A[i]]
        block[i][n + i] = h
    gamma = [row[n:] for row in exact.expm(block)[:n]]
    B = exact.solve(gamma, Bd.tolist())
    return Linearization(_rounded(A), _rounded(B), float(np.max(np.abs(rest)) / h))


def _rounded(M: Sequence[Sequence[float]]) -> list[list[float]]:
    """Plain floats, with finite-difference noise below 1e-9 of the largest entry set to 0."""
    floor = 1e-9 * max(1.0, max(abs(v) for row in M for v in row))
    return [[0.0 if abs(v) < floor else float(v) for v in row] for row in M]
