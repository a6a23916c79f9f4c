"""The warnings a command shows as one ``note:`` line: what a user should know about a run
that went right (the time loop ran in Python, numba's cache is unwritable, a train starts
late, a sweep's case ran again). Each is a subclass of :class:`Note`; the command line shows
every one once per command, whatever the caller's filters (``pantodyn.cli``), and a library
user sees them as ordinary warnings."""

from __future__ import annotations


class Note(UserWarning):
    """Base of the warnings shown as one ``note:`` line (see the module docstring)."""
