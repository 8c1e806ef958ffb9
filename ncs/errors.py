"""The few exceptions ncs raises for people, each saying what went wrong and where, and the exit
codes every ncs process ends with."""

OK = 0
FAILED = 1  # the run itself failed: a role died, a stall
USAGE = 2  # a user's mistake: a bad scenario, file or option
VIOLATED = 3  # the run completed, but a guarantee broke or the plant diverged
INCOMPLETE = 4  # ncs analyze: the recording holds less than the whole run (damaged, cut, stopped early)
INTERRUPTED = 130  # Ctrl-C, or a role stopped before the end (128 + SIGINT, as a shell reports it)


class ScenarioError(ValueError):
    """A scenario file breaks a rule; the message names the key and the rule."""


class RunError(RuntimeError):
    """A run could not complete; the message names the role and the reason."""
