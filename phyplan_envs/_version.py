"""The package version, in one place: setup.cfg reads it, both packages re-export it."""

__version__ = "0.1.0"
