"""Command-line interface: ``pantodyn presets | show | check | statics | modes | run | validate |
frame | plot | sweep | study | assess``.

Every command that reads a model takes a preset name or a TOML path, ``--set a.b=value``
(repeatable) and ``--json``. Bad input gets one line on stderr and exit code 2.

The package holds `main` and `COMMANDS` (each command's name to its function); the parser
is in `.parser`, the shared output and errors in `.common`, and the commands in `.model`
(presets, show, statics, modes), `.run` (run, validate, check), `.frame`, `.plot`, `.sweep`
(sweep, study) and `.assess` (assess). The commands import their heavy modules (simulation,
plotting, solvers) when they run, not here.
"""

from __future__ import annotations

import os
import sys
import warnings
from contextlib import contextmanager

from .._files import LockedError, WriteError
from ..config import ConfigError
from .assess import cmd_assess
from .common import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERNAL, UserError
from .frame import cmd_frame
from .model import cmd_modes, cmd_presets, cmd_show, cmd_statics
from .parser import build_parser
from .plot import cmd_plot
from .run import cmd_check, cmd_run, cmd_validate
from .sweep import cmd_study, cmd_sweep

__all__ = [
    "COMMANDS",
    "EXIT_BAD_INPUT",
    "EXIT_FAILED",
    "EXIT_INTERNAL",
    "UserError",
    "build_parser",
    "main",
]


COMMANDS = {
    "study": cmd_study,
    "presets": cmd_presets,
    "show": cmd_show,
    "statics": cmd_statics,
    "modes": cmd_modes,
    "run": cmd_run,
    "validate": cmd_validate,
    "check": cmd_check,
    "plot": cmd_plot,
    "frame": cmd_frame,
    "sweep": cmd_sweep,
    "assess": cmd_assess,
}


def main(argv: list[str] | None = None) -> int:
    from ..fem.statics import StaticsError
    from ..solvers.base import SimulationError

    args = build_parser().parse_args(argv)
    try:
        with _one_line_warnings() as numeric:
            code = COMMANDS[args.command](args)
            if numeric and code == 0:
                _say(
                    f"note: numerical warnings during the run ({len(numeric)}; the first: "
                    f"{numeric[0]}); the results passed the solver's checks"
                )
            return code
    except ConfigError as exc:
        _say(f"{exc}")
        return EXIT_BAD_INPUT
    except UserError as exc:
        _say(f"error: {exc}")
        return EXIT_BAD_INPUT
    except (StaticsError, SimulationError) as exc:
        _say(f"error: {exc}")
        return EXIT_FAILED
    except (WriteError, LockedError) as exc:  # no space, no permission; a folder in use
        _say(f"error: {exc}")
        return EXIT_FAILED
    except BrokenPipeError:  # e.g. piped into head
        return 0
    except Exception as exc:  # a bug: say so in one line; the traceback on request
        if os.environ.get("PANTODYN_DEBUG"):
            raise
        _say(
            f"internal error: {type(exc).__name__}: {exc} "
            "(set PANTODYN_DEBUG=1 for the traceback, and please report it)"
        )
        return EXIT_INTERNAL


@contextmanager
def _one_line_warnings():
    """Warnings during a command, each said in one line: the notes (:class:`pantodyn.notes.Note`:
    the compiled loop unavailable, the loop's cache unwritable, a train's short run-in, a
    sweep's case run again after its worker died) once each, as a ``note:``; numpy's
    floating-point warnings (overflow in a solve that then fails its checks) collected, for one
    note after a command that succeeds (a failing one says why in its error line); others as
    one ``warning:`` line each."""
    from ..notes import Note

    numeric: list[str] = []

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, Note):
            _say(f"note: {message}")
        elif issubclass(category, RuntimeWarning):
            numeric.append(f"{message}")
        else:
            _say(f"warning: {category.__name__}: {message}")

    with warnings.catch_warnings():
        # said, not raised, whatever filters the caller has (every note's class)
        warnings.simplefilter("once", Note)
        warnings.simplefilter("default", RuntimeWarning)
        warnings.showwarning = show
        yield numeric


def _say(message: str) -> None:
    """A failure on stderr as exactly one line, whatever the message holds."""
    sys.stderr.write(" ".join(message.split()) + "\n")
