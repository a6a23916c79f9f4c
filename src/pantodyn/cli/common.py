"""Shared pieces of the command-line interface: exit codes, errors and output.

Holds the exit codes, `UserError` (a one-line failure, not a bug), the console the
commands print to, JSON printing, the guarded figure writer and the statistics table
that ``run``, ``validate`` and ``sweep`` print.
"""

from __future__ import annotations

import json
import sys

from rich.console import Console
from rich.table import Table

EXIT_BAD_INPUT = 2
EXIT_FAILED = 1
EXIT_INTERNAL = 3


class UserError(Exception):
    """A failure to report in one line (not a bug)."""


def _write_plot(path: str, draw) -> str:
    """Run ``draw()`` (which writes ``path``); a path that cannot be written is a user error."""
    try:
        return str(draw())
    except OSError as exc:
        raise UserError(f"--plot {path}: cannot write the figure: {exc}") from None


def _console() -> Console:
    # markup off: "[m]" in "x [m]" is a unit, not a style tag (rich would swallow it)
    return Console(highlight=False, soft_wrap=False, markup=False, width=max(100, Console().width))


def _print_json(data) -> None:
    sys.stdout.write(json.dumps(data, indent=2) + "\n")


def _stats_table(title: str, columns: list[str], rows: list[list[str]]) -> Table:
    t = Table(title=title, header_style="bold")
    for i, col in enumerate(columns):
        t.add_column(col, justify="left" if i == 0 else "right")
    for r in rows:
        t.add_row(*r)
    return t
