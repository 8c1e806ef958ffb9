"""The estimator both ends run: x^' = A x^ + B u between receptions, a jump at each (eq. eq:jumpst).

The sensor's copy (Assumption xhatassump!) is this same class fed the same packets and
acknowledged reception ticks, so the two copies agree to the bit.
"""

from __future__ import annotations

from collections.abc import Iterable

from ncs.numeric import exact
from ncs.numeric.linmap import compile_dot, compile_matvec
from ncs.scheme import coding
from ncs.scheme.design import ChannelMode, Design


def zbar_periodic(cm: ChannelMode, bits: str, tick: int, dt: float) -> float:
    """The periodic baseline: t_s = jT is the last sample (T exceeds every delay), so
    zbar(t_c) = e^{A (t_c - jT)} times the centre of the quantizer cell."""
    assert cm.quantizer is not None
    j = tick // cm.period
    return cm.quantizer.decode(bits, j) * exact.exp(cm.A * (tick - j * cm.period) * dt)


def zbar(cm: ChannelMode, bits: str, t_c: float) -> complex | float:
    """The controller's estimate of z(t_c) from the packet bits and t_c alone.

    Real mode, eq. ctrlapp1: sign(z(t_s)) J e^{A (t_c - q(t_s))}, or +-J for a sign-only packet.
    Complex mode, eq. zbar-tc-estimate: e^{A (t_c - q(t_s))} J e^{i phi_q}."""
    if cm.is_complex:
        phase, q = coding.decode_complex(bits, cm.phase_bits, t_c, cm.b, cm.gamma)
        return exact.cexp(cm.eigenvalue * (t_c - q)) * cm.J * exact.cexp(1j * phase)
    sign, q_real = coding.decode_real(bits, t_c, cm.b, cm.gamma)
    return sign * cm.J if q_real is None else sign * cm.J * exact.exp(cm.A * (t_c - q_real))


class Estimator:
    def __init__(self, design: Design) -> None:
        self._modes = design.channel_modes
        self._dt = design.dt
        Ad, Bd, K = design.model.Ad, design.model.Bd, design.K
        self._minus_K = compile_matvec([[-k for k in row] for row in K])
        # x^_{k+1} = Ad x^_k + Bd u_k with u_k = -K x^_k held over the tick: one matrix F = Ad - Bd K
        n, m = len(Ad), len(K)
        self._F = compile_matvec([[Ad[i][j] - sum(Bd[i][r] * K[r][j] for r in range(m)) for j in range(n)]
                                  for i in range(n)])
        self._rows = [compile_dot(cm.row) for cm in self._modes]
        # the jump along a real mode's eigenvector stays in float arithmetic; a complex mode and
        # its conjugate move x^ by v zbar + conj(v zbar) = 2 Re(v zbar)
        self._jumps = [tuple(2 * c if cm.is_complex else c.real for c in cm.vector) for cm in self._modes]
        self.xhat: tuple[float, ...] = tuple(float(v) for v in design.scenario.plant.xhat_initial)

    def receive(self, tick: int, deliveries: Iterable[tuple[int, str]]) -> None:
        """Jump strategy eq. eq:jumpst at t_c = tick dt: x^(t_c+) = x^(t_c) + zbar along the mode."""
        t_c = tick * self._dt
        for slot, bits in deliveries:
            cm = self._modes[slot]
            jump = zbar(cm, bits, t_c) if cm.quantizer is None else zbar_periodic(cm, bits, tick, self._dt)
            if cm.is_complex:
                self.xhat = tuple([x + (v * jump).real for x, v in zip(self.xhat, self._jumps[slot])])
            else:  # a real mode: its jump and eigenvector are floats
                self.xhat = tuple([x + v.real * float(jump.real) for x, v in zip(self.xhat, self._jumps[slot])])

    def control(self) -> tuple[float, ...]:
        """u = -K x^ (Proposition practicalstb, with the estimate: the controller never sees x)."""
        return self._minus_K(self.xhat)

    def advance(self) -> None:
        """One tick of x^' = A x^ + B u with u = -K x^(t_k+) held: exact zero-order hold."""
        self.xhat = self._F(self.xhat)

    def errors(self, x: tuple[float, ...]) -> list[complex]:
        """z of every channel mode, in slot order."""
        xhat = self.xhat
        return [row(x) - row(xhat) for row in self._rows]

    def error(self, cm: ChannelMode, x: tuple[float, ...]) -> complex:
        """z_i = s_i - s^_i = row_i(P^-1) (x - x^): a float for a real mode, complex otherwise."""
        row = self._rows[cm.slot]
        return row(x) - row(self.xhat)
