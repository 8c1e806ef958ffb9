"""Small constant matrices as compiled Python functions.

A plant has a handful of states, and per tick the roles apply the same few constant matrices
(the discrete model, the gain, the modal rows) thousands of times a second. At that size numpy's
per-call overhead dominates and a generic loop spends its time in the interpreter, so each
matrix becomes one generated function with its entries inlined as exact float literals
(`repr` round-trips) and its zero entries left out. Same inputs, same operations in the same
order: the results are deterministic to the bit.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

Matrix = Sequence[Sequence[float]]
LinearMap = Callable[[Sequence[float]], tuple[float, ...]]


def _literal(a: complex) -> str:
    # a complex mode's row of P^-1 has complex entries; a real one stays in float arithmetic
    return repr(float(a.real)) if a.imag == 0 else repr(complex(a))


def _row_expr(row: Sequence[complex]) -> str:
    terms = [f"{_literal(complex(a))} * v[{j}]" for j, a in enumerate(row) if a != 0]
    return " + ".join(terms) if terms else "0.0"


def compile_matvec(M: Matrix) -> LinearMap:
    """v -> M v as a tuple."""
    body = ", ".join(_row_expr(row) for row in M)
    namespace: dict[str, object] = {}
    exec(f"def matvec(v):\n    return ({body},)\n", namespace)  # noqa: S102 - literals only, built above
    return namespace["matvec"]  # type: ignore[return-value]


def compile_dot(row: Sequence[complex]) -> Callable[[Sequence[float]], complex]:
    """v -> row . v"""
    namespace: dict[str, object] = {}
    exec(f"def dot(v):\n    return {_row_expr(row)}\n", namespace)  # noqa: S102 - literals only
    return namespace["dot"]  # type: ignore[return-value]
