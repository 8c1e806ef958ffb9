"""The few exceptions ncs raises for people, each saying what went wrong and where."""


class ScenarioError(ValueError):
    """A scenario file breaks a rule; the message names the key and the rule."""


class RunError(RuntimeError):
    """A run could not complete; the message names the role and the reason."""
