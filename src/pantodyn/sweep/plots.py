"""The sweep's plots: each statistic against each swept parameter, ``DIR/plots/<key>.png``.

Drawn by :func:`pantodyn.plotting.plot_sweep`, imported when a plot is drawn (planning or
running a sweep does not load matplotlib).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

from .storage import PLOTS_DIR

if TYPE_CHECKING:  # pandas is imported where it is used
    import pandas


def plot_results(
    table: pandas.DataFrame, params: Iterable[str], out_dir: Path, zipped: bool, label: str
) -> list[Path]:
    """Each statistic against each swept parameter, ``out_dir/plots/<key>.png``.

    Parameters
    ----------
    table : pandas.DataFrame
        The sweep's results table (:func:`pantodyn.sweep.storage.results_table`).
    params : iterable of str
        The swept keys, in the sweep's order.
    out_dir : Path
        The sweep's folder.
    zipped : bool
        The lists were taken side by side: one line through all cases, not one per
        combination of the other parameters.
    label : str
        The plots' title (the sweep's base).

    Returns
    -------
    list of Path
        The files written, one per parameter (none if no case finished ok).
    """
    from ..plotting import plot_sweep

    return plot_sweep(
        table,
        list(params),
        out_dir / PLOTS_DIR,
        grouped=not zipped,
        title=label,
    )
