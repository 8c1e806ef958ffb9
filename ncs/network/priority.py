"""Worst-case response times under fixed-priority non-preemptive scheduling: the CAN analysis of
Tindell, Burns and Wellings (1994) as corrected by Davis, Burns, Bril and Lukkien (2007), with the
final non-preemptive region of Bril et al. (2009) for a packet sent as several frames.

A flow i has cost C_i (all its frames), a last frame F_i (its final non-preemptive region; C_i for
a single frame), a minimum inter-arrival T_i and no release jitter (packets are offered on ticks).
With B_i the longest single frame of a lower-priority flow (it may have just started):

  busy period    t = B_i + sum_{k in hep(i)} ceil(t/T_k) C_k                      (Davis eq. 12)
                 (floor(t/T_k) + 1 in a queue, where a release at t still competes)
  instances      Q_i = ceil(t/T_i)
  queueing       w(q) = B_i + q C_i + (C_i - F_i) + sum_{k in hp(i)} n_k(w(q)) C_k    (eq. 15)
  response       R_i = max_{q < Q_i} w(q) - q T_i + F_i                                (eq. 16)

n_k(w) counts the releases of k that can win the arbitration for the last frame, which starts at
w: those in [0, w + tau) with tau one bit time on CAN (ceil((w + tau)/T_k)), those in [0, w] in a
queue where a job present at a start competes for it (floor(w/T_k) + 1). Exact arithmetic
throughout (Fractions of a second), so no iteration stops a roundoff early or late.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

from ncs.network.base import Time


@dataclass(frozen=True, kw_only=True)
class Task:
    priority: int  # smaller first; equal priorities are taken as interfering both ways (safe)
    cost: Time  # C: the whole packet on the medium
    last: Time  # F: its last frame, sent without preemption once started
    frame: Time  # its longest single frame: what it blocks a higher-priority flow by
    period: Time  # T: the minimum time between two of its packets' releases


def releases(window: Time, period: Time, tie: Time) -> int:
    """n_k: releases of a flow of minimum inter-arrival `period` in [0, window + tie), or in
    [0, window] when `tie` is 0 (a release at the instant of a start still competes for it)."""
    if tie == 0:
        return math.floor(window / period) + 1
    return math.ceil((window + tie) / period)


def response_time(tasks: list[Task], i: int, tie: Time, extra_blocking: Time = Fraction(0)) -> Time | None:
    """R_i of `tasks[i]`, or None when its level-i busy period has no end (hep utilization >= 1).
    `extra_blocking`: a longer lower-priority frame from outside `tasks` (a link's background)."""
    me = tasks[i]
    others = [t for n, t in enumerate(tasks) if n != i]
    hp = [t for t in others if t.priority <= me.priority]
    hep = [*hp, me]
    if sum(t.cost / t.period for t in hep) >= 1:
        return None
    blocking = max([extra_blocking] + [t.frame for t in others if t.priority > me.priority])
    busy = me.cost
    while True:
        longer = blocking + sum(releases(busy - tie, t.period, tie) * t.cost for t in hep)
        if longer == busy:
            break
        busy = longer
    instances = math.ceil(busy / me.period)
    worst = Fraction(0)
    w = blocking + me.cost - me.last
    for q in range(instances):
        w = max(w, blocking + q * me.cost + me.cost - me.last)
        while True:
            longer = blocking + q * me.cost + me.cost - me.last + sum(releases(w, t.period, tie) * t.cost for t in hp)
            if longer == w:
                break
            w = longer
        worst = max(worst, w - q * me.period + me.last)
    return worst
