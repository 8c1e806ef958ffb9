"""The no-timing scheme's recovery packet (ncs.scheme.recovery.CellRecovery, docs/no-timing.md
section 8): its flag is in the code, so the decoder tells it from the cell packets by the bits
alone; a delivered one leaves |z(t_c+)| <= rho0 J while delays hold; after it both ends remember
the cell of s dt plus skip, and the next event lies at or after that cell."""

from __future__ import annotations

import functools
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import ncs
from ncs.numeric import exact
from ncs.scheme import cells, design, theory
from ncs.scheme.mode_kinds import NoTimingMode
from ncs.scheme.recovery import CellRecovery

from support import leftovers, ncs_json, new_run_id, wait_for

pytestmark = pytest.mark.timeout(300)

GAMMAS = (0.01, 0.05, 0.2)  # cells wider than a tick (0.024 s at 0.01) and far narrower (0.00075 s at 0.2)
# 30 % loss, the disturbance that pushes the mode hardest, every delay gamma: the scalar plant's worst
HARD = {"scheme.kind": "no-timing", "channel.loss": 0.3, "plant.disturbance.kind": "worst", "channel.delay": "max"}


@functools.cache
def _mode(gamma: float, recovery: bool = True) -> tuple[NoTimingMode, int, float]:
    """(the scalar plant's no-timing mode at `gamma`, D, dt)."""
    d = design.build(ncs.load("scalar", {"scheme.kind": "no-timing", "channel.gamma": gamma,
                                         "scheme.recovery": recovery}))
    cm = d.channel_modes[0]
    assert isinstance(cm, NoTimingMode)
    return cm, d.scenario.max_delay_ticks, d.dt


@settings(max_examples=300, deadline=None)
@given(gamma=st.sampled_from(GAMMAS), memory=st.integers(0, 10**7), offset=st.integers(-5000, 10**6),
       within=st.floats(0, 1, exclude_max=True), z=st.floats(1e-3, 1e6), negative=st.booleans(),
       ratio=st.floats(1, 1e9), tick=st.integers(20, 10**8))
def test_every_packet_reads_back_and_only_a_recovery_packet_is_flagged(
        gamma: float, memory: int, offset: int, within: float, z: float, negative: bool, ratio: float,
        tick: int) -> None:
    """A cell packet ahead of or behind the memory and a recovery packet, each decoded from its bits,
    the memory and (for the recovery packet's s) the reception tick: the same cell, the same s for
    every delay 1..D, the same memory on both ends; the cell packets with recovery off are today's
    (a cell behind the memory without the 0 after the escape)."""
    cm, D, dt = _mode(gamma)
    off = _mode(gamma, False)[0]
    rec, grid = cm.recovery, cm.grid
    assert isinstance(rec, CellRecovery) and off.recovery is None and rec.flag == grid.escape + "1"
    cell = max(memory + offset, 0)
    t_s = (cell + within) * grid.width
    m = grid.cell(t_s)
    z_s = -z if negative else z
    bits = cm.encode_after(memory, z_s, t_s, tick)
    assert not rec.is_recovery(bits)
    sign, _, found = grid.decode(bits, memory)
    assert (sign, found) == (-1.0 if negative else 1.0, m)
    assert cm.remember(memory, bits, tick) == m + grid.skip
    today = off.encode_after(memory, z_s, t_s, tick)
    if m >= memory:
        assert bits == today
    else:  # the escape, the 0 that tells it from the recovery flag, the count back
        head = 1 + len(grid.escape)
        assert bits == today[:head] + "0" + today[head:] and off.grid.decode(today, memory)[2] == m
    z_r = math.copysign(ratio * cm.J, z_s)
    flagged = rec.encode(z_r, tick)
    assert rec.is_recovery(flagged) and len(flagged) == rec.size(z_r) > len(grid.escape) + 2
    assert flagged.startswith(bits[0] + rec.flag)
    with pytest.raises(ValueError):
        grid.decode(flagged, memory)  # the cells' reader refuses it: it is not a count
    for d in range(1, D + 1):
        assert rec.sent_tick(flagged, tick + d) == tick
        assert cm.remember(memory, flagged, tick + d) == grid.cell(tick * dt) + grid.skip
        assert cm.decoded_time_after(memory, flagged, (tick + d) * dt) == tick * dt
        assert math.copysign(1.0, cm.zbar_after(memory, flagged, tick + d, dt)) == math.copysign(1.0, z_s)


@settings(max_examples=400, deadline=None)
@given(gamma=st.sampled_from(GAMMAS), ratio=st.floats(1, 1e4), negative=st.booleans(),
       tick=st.integers(20, 10**7), data=st.data())
def test_a_delivered_recovery_packet_leaves_z_within_rho0_J_and_the_next_event_past_the_memory(
        gamma: float, ratio: float, negative: bool, tick: int, data: st.DataObject) -> None:
    """The proof of docs/no-timing.md section 8 as a property: z_s at the send tick s, any delay
    d <= D ticks (d dt <= gamma), a disturbance held over each tick anywhere in [-M, M]: the mode's
    exact flow to t_c minus the controller's jump is within rho0 J; and the next event, which z
    reaches from there no sooner than the disturbance pushing it outward all the way allows, lies
    in a cell at or after the one both ends remember."""
    cm, D, dt = _mode(gamma)
    rec, grid = cm.recovery, cm.grid
    assert rec is not None and D * dt <= gamma
    d = data.draw(st.integers(1, D), label="delay ticks")
    w = data.draw(st.lists(st.floats(-cm.M, cm.M), min_size=d, max_size=d), label="w per tick")
    z_s = (-ratio if negative else ratio) * cm.J
    bits = rec.encode(z_s, tick)
    z = z_s
    grow, unit = exact.exp(cm.A * dt), theory.growth(cm.A, dt)
    for w_j in w:  # the exact flow of z' = A z + w with w held over the tick
        z = grow * z + w_j * unit
    post = abs(z - cm.zbar_after(0, bits, tick + d, dt))
    assert post <= cm.rho0 * cm.J * (1 + 1e-9), post / (cm.rho0 * cm.J)
    # from |z(t_c+)| = post, |z| reaches J no sooner than ln((J A + M)/(post A + M))/A (w = M outward)
    soonest = math.log((cm.J * cm.A + cm.M) / (post * cm.A + cm.M)) / cm.A
    assert soonest >= theory.inter_event_lower(cm.A, cm.J, cm.M, cm.rho0).value * (1 - 1e-9)
    assert grid.cell((tick + d) * dt + soonest) >= cm.remember(12345, bits, tick + d)


def _run(*, recovery: bool, duration: float = 20.0) -> ncs.Run:
    return ncs.simulate(ncs.load("scalar", {**HARD, "duration": duration, "scheme.recovery": recovery}))


def test_the_scalar_plant_survives_loss_with_the_recovery_packet_only() -> None:
    """Scalar no-timing, 30 % lost, the worst disturbance, every delay gamma, 20 s: with recovery every
    reception keeps |z(t_c+)| <= rho0 J, every decoded t_s is within its window (nt-tol) and the state
    stays within its bound; without, z passes its point of no return and runs away (past 1e6 J)."""
    run = _run(recovery=True)
    kept, mode = run.summary, run.summary.modes[0]
    assert mode.lost > 10 and mode.retransmissions > 10 and mode.g_max > mode.g
    assert mode.post_over == 0 and mode.max_post_ratio is not None and mode.max_post_ratio <= 1
    window = next(c for c in run.checks if c.equation == cells.EQ_TOL)
    assert window.violations == 0 and window.of == mode.receptions and kept.diverged_at is None
    lost = _run(recovery=False).summary
    gone = lost.modes[0]
    assert gone.lost > 10 and gone.post_over > 10 and lost.diverged_at is not None
    assert gone.max_abs_z > 1e6 * gone.J


def test_ncs_theory_states_the_no_timing_loss_condition_and_its_recovery_packet() -> None:
    """p* = e^{-2 A (D + 1) dt} valid with recovery (the default) only, the point of no return valid
    without it only, and the recovery packet after one loss longer than the real code's by the flag."""
    def bounds(*sets: str) -> dict[str, dict]:
        args = [a for s in ("scheme.kind=no-timing", *sets) for a in ("--set", s)]
        return {b["equation"]: b for b in ncs_json("theory", "scalar", *args)["modes"][0]["bounds"]}

    on, off = bounds(), bounds("scheme.recovery=false")
    cm, D, dt = _mode(0.05)  # the scenario's gamma
    assert cm.recovery is not None
    assert on["recovery p*"]["value"] == pytest.approx(math.exp(-2 * cm.A * (D + 1) * dt), rel=1e-12)
    assert on["recovery p*"]["valid"] and not on["no-return Z*"]["valid"]
    assert not off["recovery p*"]["valid"] and off["no-return Z*"]["valid"] and "recovery g1" not in off
    # sign, flag, s mod D, and the magnitude cell's code past one (|z| > J after a loss)
    assert on["recovery g1"]["value"] >= 1 + len(cm.recovery.flag) + math.ceil(math.log2(D)) + 3


def test_up_gives_sims_digest_on_a_lossy_no_timing_run() -> None:
    """The sensor learns of each reception from its acknowledgement (and, after a give-up, from the
    controller's x^) and remembers what the controller's decoder does, in its own process: the
    deliveries, and so the digest, are sim's."""
    sc = ncs.load("scalar", {**HARD, "duration": 6.0})
    run_id = new_run_id("cellrec")
    up = ncs.up(sc, run_id=run_id, join_timeout=60)
    assert wait_for(lambda: not leftovers(run_id), 10.0), leftovers(run_id)
    sim = ncs.simulate(sc).summary
    assert sim.modes[0].lost > 0 and sim.modes[0].g_max > sim.modes[0].g
    assert up.summary.digest == sim.digest and up.summary.checks == sim.checks


@settings(max_examples=300, deadline=None)
@given(gamma=st.sampled_from(GAMMAS), memory=st.integers(0, 10**6), offset=st.integers(-3000, 10**5),
       within=st.floats(0, 1, exclude_max=True), d=st.integers(1, 40))
def test_a_cell_packets_jump_is_at_most_its_largest_jump_whatever_the_memory(
        gamma: float, memory: int, offset: int, within: float, d: int) -> None:
    """The point of no return of `no-timing` without recovery rests on |zbar| <= J e^{A (t_c - t_s +
    early)} (NoTimingMode.largest_jump): a cell packet ahead of or behind the memory, any delay (past
    gamma too), decodes to a q at most `early` before t_s, and the bound is met to within a cell."""
    cm = _mode(gamma, False)[0]
    grid, dt = cm.grid, _mode(gamma, False)[2]
    t_s = (max(memory + offset, 0) + within) * grid.width
    bits = cm.encode_after(memory, 1.0, t_s, 0)
    tick = math.floor(t_s / dt) + d
    delay = tick * dt - t_s
    jump = cm.zbar_after(memory, bits, tick, dt)
    assert cm.J * math.exp(cm.A * (delay - grid.late)) * (1 - 1e-9) <= jump <= cm.largest_jump(delay) * (1 + 1e-9)
