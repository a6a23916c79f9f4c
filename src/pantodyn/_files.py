"""File helpers shared by the writers (results, figures)."""

from __future__ import annotations

import os


def public_mode(path: str) -> None:
    """Give a file written through mkstemp (mode 0600) the usual mode under the umask."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)
