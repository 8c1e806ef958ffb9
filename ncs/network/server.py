"""One transmitter many jobs share, non-preemptive: whenever it is free, the job first in
arbitration order among those present starts and runs to its end (a link's queue, a CAN bus)."""

from __future__ import annotations

import heapq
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
    """Jobs not yet arrived at the last start wait in a heap by arrival; those present, in a heap
    by arbitration order (every job's `order` is unique), so a burst of n jobs costs n log n."""

    def __init__(self) -> None:
        self.free = Time(0)  # when the job in service ends
        self._coming: list[tuple[Time, int, Job]] = []  # by arrival
        self._present: list[tuple[tuple[Any, ...], Job]] = []  # arrived by the last start, by order
        self._added = 0

    def add(self, job: Job) -> None:
        self._added += 1
        heapq.heappush(self._coming, (job.arrival, self._added, job))

    def run(self, before: Time) -> list[Done]:
        """Start every job that can start before `before`, in order; each job present at a start
        (arrived at or before it) competes for it."""
        out = []
        while self._present or self._coming:
            # a job present arrived by an earlier start, itself at or before `free`
            start = self.free if self._present else max(self.free, self._coming[0][0])
            if start >= before:
                break
            while self._coming and self._coming[0][0] <= start:
                job = heapq.heappop(self._coming)[2]
                heapq.heappush(self._present, (job.order, job))
            job = heapq.heappop(self._present)[1]
            self.free = start + job.service
            out.append(Done(job, start, self.free))
        return out

    def held(self, at: Time) -> int:
        """Jobs waiting or in service at `at`, once every start before `at` is made."""
        coming = sum(1 for arrival, _, _ in self._coming if arrival <= at)
        return len(self._present) + coming + (1 if self.free > at else 0)
