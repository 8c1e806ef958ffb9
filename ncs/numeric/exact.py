"""Elementary functions and small-matrix algorithms with the same bits on every machine.

A run's trace depends on every design number (the discrete model, the modal rows, J, g) and on
the few transcendental values the roles compute at events (a located crossing, a jump). The
platform's libm and LAPACK/BLAS pick kernels by CPU (FMA or not, AVX-512 or not, thread count),
and their last bits differ between kernels, which moves trigger ticks and so the digest. Here
every such value is computed with mpmath, in integer arithmetic at a working precision well above
double, and rounded once to the nearest double: the result is a function of the inputs alone.

The scalar functions are correctly rounded except when the exact value lies within 2^-113 of
a midpoint between two doubles; either way they are the same on every machine. Plain float
arithmetic (+, -, *, /, sqrt) is IEEE-754 exact rounding and Python never fuses it, so code
that only adds and multiplies (the roles' per-tick linear maps) is reproducible as it is.
"""

from __future__ import annotations

import functools
import math
import threading
from collections.abc import Sequence
from typing import Any

from mpmath import MPContext, libmp

PREC = 113  # working bits for scalar functions, then one rounding to 53
MATRIX_PREC = 192  # eigen-decompositions lose accuracy with conditioning; 1e10 still leaves ~100 bits

_FONE = libmp.fone
_N = libmp.round_nearest


def _mpf(x: float) -> tuple:
    return libmp.from_float(float(x))  # exact: every double fits in 53 bits


def _double(v: tuple) -> float:
    return libmp.to_float(v, rnd=_N)  # overflow gives inf, as the paper's formulas expect at the edges


def _magnitude(v: tuple) -> int:
    """floor(log2 |v|) + 1 of a nonzero finite mpf: how many bits cancellation may cost near 0."""
    return v[2] + v[3]


def _require_finite(name: str, x: float) -> None:
    if not math.isfinite(x):
        raise ValueError(f"math domain error: {name}({x})")


def exp(x: float) -> float:
    return _double(libmp.mpf_exp(_mpf(x), PREC, _N))


def expm1(x: float) -> float:
    """e^x - 1, accurate for tiny x: the precision grows by the bits the subtraction cancels."""
    if x == 0 or math.isnan(x):
        return x
    v = _mpf(x)
    extra = max(0, -_magnitude(v)) if math.isfinite(x) else 0
    return _double(libmp.mpf_sub(libmp.mpf_exp(v, PREC + extra, _N), _FONE, PREC, _N))


def log(x: float) -> float:
    if not x > 0:
        raise ValueError(f"math domain error: log({x})")
    return _double(libmp.mpf_log(_mpf(x), PREC, _N))


def log1p(x: float) -> float:
    """ln(1 + x), accurate for tiny x (1 + x is formed exactly)."""
    if x == 0 or math.isnan(x):
        return x
    if not x > -1:
        raise ValueError(f"math domain error: log1p({x})")
    v = _mpf(x)
    extra = max(0, -_magnitude(v)) if math.isfinite(x) else 0
    return _double(libmp.mpf_log(libmp.mpf_add(_FONE, v), PREC + extra, _N))


def log2(x: float) -> float:
    """log2(x); exact for powers of two, so a ceil() of it never flips at an integer."""
    if not x > 0:
        raise ValueError(f"math domain error: log2({x})")
    p = PREC + 8
    return _double(libmp.mpf_div(libmp.mpf_log(_mpf(x), p, _N), libmp.mpf_ln2(p), PREC, _N))


def _cos_sin(x: float, prec: int) -> tuple[tuple, tuple]:
    _require_finite("cos_sin", x)
    return libmp.mpf_cos_sin(_mpf(x), prec, _N)


def sin(x: float) -> float:
    return _double(_cos_sin(x, PREC)[1])


def cos(x: float) -> float:
    return _double(_cos_sin(x, PREC)[0])


def asin(x: float) -> float:
    if not -1 <= x <= 1:
        raise ValueError(f"math domain error: asin({x})")
    return _double(libmp.mpf_asin(_mpf(x), PREC, _N))


def atan2(y: float, x: float) -> float:
    if y == 0 or x == 0 or not (math.isfinite(x) and math.isfinite(y)):
        # IEEE-754 fixes these cases exactly (signed zeros, +-pi, +-pi/2): libm agrees everywhere
        return math.atan2(y, x)
    return _double(libmp.mpf_atan2(_mpf(y), _mpf(x), PREC, _N))


def cexp(z: complex) -> complex:
    """e^z for a complex z: e^{Re z} (cos Im z + i sin Im z), each part rounded once."""
    z = complex(z)
    if z.imag == 0:
        return complex(exp(z.real), 0.0)
    p = PREC + 8
    magnitude = libmp.mpf_exp(_mpf(z.real), p, _N)
    c, s = _cos_sin(z.imag, p)
    return complex(_double(libmp.mpf_mul(magnitude, c, PREC, _N)), _double(libmp.mpf_mul(magnitude, s, PREC, _N)))


def modulus(z: complex) -> float:
    """|z| from exactly rounded float operations (abs() of a complex calls libm's hypot)."""
    return math.sqrt(z.real * z.real + z.imag * z.imag)


LN2 = log(2.0)

# --- small matrices -------------------------------------------------------------------------

Matrix = Sequence[Sequence[float]]
FrozenMatrix = tuple[tuple[float, ...], ...]


_THREAD = threading.local()  # each thread's own context: a computation may raise its precision for a while


def context() -> MPContext:
    """A private mpmath context at MATRIX_PREC (the global one is left alone), one per thread.

    Made once: building an MPContext takes ~6 ms, longer than most of the matrix work done in
    it (a design builds several). Its precision is set again on every call, so each caller starts
    as in a new context (mpmath's functions restore what they change; its caches of constants
    depend on the precision alone)."""
    ctx = getattr(_THREAD, "ctx", None)
    if ctx is None:
        ctx = _THREAD.ctx = MPContext()
    ctx.prec = MATRIX_PREC
    return ctx


def freeze(M: Matrix) -> FrozenMatrix:
    """A hashable copy of M in doubles."""
    return tuple(tuple(float(v) for v in row) for row in M)


def _to_doubles(ctx: MPContext, M: Any) -> FrozenMatrix:  # an mpmath matrix (mpmath has no type stubs)
    return tuple(tuple(_double(ctx.mpf(M[i, j])._mpf_) for j in range(M.cols)) for i in range(M.rows))


def to_complex(ctx: MPContext, v: Any) -> complex:
    c = ctx.mpc(v)
    return complex(_double(c.real._mpf_), _double(c.imag._mpf_))


def expm(M: Matrix) -> FrozenMatrix:
    """e^M, each entry rounded once."""
    return _expm(freeze(M))


@functools.lru_cache(maxsize=64)
def _expm(M: FrozenMatrix) -> FrozenMatrix:
    ctx = context()
    return _to_doubles(ctx, ctx.expm(ctx.matrix(M)))


def logm(M: Matrix) -> tuple[tuple[complex, ...], ...]:
    """The principal logarithm of M, each entry rounded once (complex where M has no real log)."""
    ctx = context()
    L = ctx.logm(ctx.matrix(freeze(M)))
    return tuple(tuple(to_complex(ctx, L[i, j]) for j in range(L.cols)) for i in range(L.rows))


def solve(M: Matrix, rhs: Matrix) -> FrozenMatrix:
    """X with M X = rhs, each entry rounded once."""
    ctx = context()
    return _to_doubles(ctx, ctx.lu_solve(ctx.matrix(freeze(M)), ctx.matrix(freeze(rhs))))


def matmul(X: Matrix, Y: Matrix) -> FrozenMatrix:
    """X Y, each entry the exactly rounded sum of exact products."""
    ctx = context()
    return _to_doubles(ctx, ctx.matrix(freeze(X)) * ctx.matrix(freeze(Y)))


def eigenvalues(M: Matrix) -> tuple[complex, ...]:
    ctx = context()
    values = ctx.eig(ctx.matrix(freeze(M)), left=False, right=False)
    return tuple(to_complex(ctx, v) for v in values)
