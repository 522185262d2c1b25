"""The one error of the study CLIs (case study, soak) for a bad option or input file."""

from __future__ import annotations


class UsageError(Exception):
    """A bad option or input file: one line for the user, exit code 2, nothing started."""
