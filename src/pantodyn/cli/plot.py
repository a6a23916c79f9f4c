"""The ``plot`` command: redraw the figures from a ``result.nc``."""

from __future__ import annotations

from .common import UserError, _console


def cmd_plot(args) -> int:
    from pathlib import Path

    from ..plotting import plot_result
    from ..results import load_result

    path = Path(args.result)
    if not path.is_file():
        raise UserError(f"plot: no such results file '{path}'")
    try:
        result = load_result(path)
    except (OSError, ValueError, KeyError) as exc:
        raise UserError(f"plot: '{path}' is not a pantodyn results file ({exc})") from None
    out = Path(args.out) if args.out else path.parent
    for p in plot_result(result, out):
        _console().print(f"wrote {p}")
    return 0
