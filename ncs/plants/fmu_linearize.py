"""Numerical linearization of a plant known only through its one-step map x(h) = Phi(x(0), u).

A co-simulation FMU offers no derivatives, only steps. Central differences of Phi at the
operating point give the discrete model (Ad, Bd) over one step h; the continuous model follows
exactly from Ad = e^(A h) and Bd = (integral_0^h e^(A s) ds) B, so the result does not carry
the O(h) error of (Phi - x)/h. The rate at which the plant leaves the operating point unforced,
|Phi(x_op, u_op) - x_op| / h, tells whether it is an equilibrium at all.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm, logm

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
    A = logm(Ad) / h
    if np.max(np.abs(np.imag(A))) > 1e-9 * max(1.0, float(np.max(np.abs(A)))):
        raise ArithmeticError("the one-step map has no real logarithm: shorten the linearization step")
    A = np.real(A)
    # Gamma = integral_0^h e^(A s) ds, the top-right block of expm([[A, I], [0, 0]] h)
    block = np.zeros((2 * n, 2 * n))
    block[:n, :n], block[:n, n:] = A, np.eye(n)
    gamma = expm(block * h)[:n, n:]
    B = np.linalg.solve(gamma, Bd)
    return Linearization(_rounded(A), _rounded(B), float(np.max(np.abs(rest)) / h))


def _rounded(M: np.ndarray) -> list[list[float]]:
    """Plain floats, with finite-difference noise below 1e-9 of the largest entry set to 0."""
    floor = 1e-9 * max(1.0, float(np.max(np.abs(M))))
    return [[0.0 if abs(v) < floor else float(v) for v in row] for row in M]
