"""The version of ncs, in one place (the package's metadata, the recordings' ncs.versions)."""

__version__ = "0.1.0"
