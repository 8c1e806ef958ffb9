"""One transmitter many jobs share, non-preemptive: whenever it is free, the job first in
arbitration order among those present starts and runs to its end (a link's queue, a CAN bus)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ncs.network.base import Time


@dataclass(frozen=True)
class Job:
    order: tuple[Any, ...]  # arbitration among the jobs present at a start: smallest first
    arrival: Time
    service: Time
    tag: object  # what the job is, for its owner


@dataclass(frozen=True)
class Done:
    job: Job
    start: Time
    end: Time


class Server:
    def __init__(self) -> None:
        self.free = Time(0)  # when the job in service ends
        self.pending: list[Job] = []

    def add(self, job: Job) -> None:
        self.pending.append(job)

    def run(self, before: Time) -> list[Done]:
        """Start every job that can start before `before`, in order; each job present at a start
        (arrived at or before it) competes for it."""
        out = []
        while self.pending:
            start = max(self.free, min(j.arrival for j in self.pending))
            if start >= before:
                break
            job = min((j for j in self.pending if j.arrival <= start), key=lambda j: j.order)
            self.pending.remove(job)
            self.free = start + job.service
            out.append(Done(job, start, self.free))
        return out

    def held(self, at: Time) -> int:
        """Jobs waiting or in service at `at`, once every start before `at` is made."""
        return sum(1 for j in self.pending if j.arrival <= at) + (1 if self.free > at else 0)
