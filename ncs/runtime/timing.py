"""When the processes of a distributed run start, how fast they go and how long they wait for
each other: every such constant of `ncs up` and `ncs role`, here, so that the docs can say them
from one place (docs/distributed.md cites these values).

Generous on purpose: a role on a loaded machine (a shared CI host, a sweep beside it) can take
many seconds to import, build its design and open its session, and a timeout that fires then
fails a run that was fine. A run that is really stuck is still named, only later.
"""

from __future__ import annotations

JOIN_TIMEOUT = 30.0  # s for every node to be ready at the start, and to leave after the end (--join-timeout)
STALL_TIMEOUT = 5.0  # s without any completed tick before a run is called stalled (--stall-timeout)
HEARTBEAT = 0.2  # s between status messages of a running node
# s without a status before the launcher calls a node hung: three heartbeats missed, and slack
SILENT = 3 * HEARTBEAT + 0.5
# s a node whose liveliness token went may still be heard from: liveliness carries no seal, so an
# intruder can make a token seem to go; a node that still sends sealed heartbeats has not left
LEFT = SILENT
POLL = 0.02  # s between two looks of the launcher at heartbeats, exits and liveliness
STOP_GRACE = 1.0  # s a node has to leave after STOP before SIGTERM, and again before SIGKILL
STOP_REASON_WAIT = 0.25  # s the recorder waits, at its end, for the launcher's reason to a STOP (well within STOP_GRACE)
REALTIME_LEAD = 0.3  # s between "go" and t0 in real time, so that every node starts tick 0 on time
STACK_WAIT = 2.0  # s a node that holds up the start has to write its threads' stacks (SIGUSR1) for the report
ORPHAN_CLOSE = 1.5  # s an orphaned node may take to end its loop and close its session before it just exits
