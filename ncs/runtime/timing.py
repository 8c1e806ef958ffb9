"""How long the processes of a distributed run wait for each other.

Generous on purpose: a role on a loaded machine (a shared CI host, a sweep beside it) can take
many seconds to import, build its design and open its session, and a timeout that fires then
fails a run that was fine. A run that is really stuck is still named, only later.
"""

JOIN_TIMEOUT = 30.0  # s for every node to be ready at the start, and to leave after the end
