"""ncs: a networked-control emulator for event-triggered stabilization over a delayed channel."""

__version__ = "0.1.0"
