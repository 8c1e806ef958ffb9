"""A run's verdict: the guarantees it is held to and what it measured against them.

`guarantees` is the one table of the guarantees (each row: its limit, the event it counts on,
its cases and its detail); `monitor` counts every row's cases and violations as a run goes (the
same in `ncs sim`, behind `ncs up`'s recorder and in `ncs analyze`); `report` turns design and
monitor into the run's checks and typed summary (`summary`), `wallclock` a real-time run's
wall-clock checks, `display` the tables a notebook shows of them.
"""
