"""Running a sweep's cases on Dask.

:func:`run_case` is the task, one per case (workers import it as
``pantodyn.sweep.run.run_case``); :func:`dask_client` gives the cluster (a local one whose
processes ignore Ctrl-C, a running scheduler, or a given Client). dask and distributed are
imported where they are used.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..config import ConfigError, ModelConfig, load_config
from .params import _one_line
from .storage import CASE_FILE, RESULT_FILE, STATUS_FAILED, STATUS_OK, _case_record, _write_json


def run_case(
    config: str | ModelConfig,
    overrides: Sequence[str],
    case_dir: str,
    case_id: str,
    params: Mapping[str, Any],
) -> dict:
    """Run one case and write ``case_dir/result.nc`` and ``case_dir/case.json``; the Dask task.

    Parameters
    ----------
    config : preset name, TOML path or ModelConfig
        The sweep's base, as :func:`pantodyn.load_config` takes it.
    overrides : list of "section.key=value"
        The case's overrides (fixed and swept).
    case_dir : str
        The case's folder (absolute: the worker may run elsewhere).
    case_id, params
        Recorded in ``case.json``.

    Returns
    -------
    dict
        What was written to ``case.json``. A failed run does not raise: its status is
        ``"failed"`` and ``error`` is its message.
    """
    import dask

    from ..fem.statics import StaticsError
    from ..simulation import simulate
    from ..solvers.base import SimulationError

    case_dir = Path(case_dir)
    case_dir.mkdir(parents=True, exist_ok=True)
    for stale in case_dir.glob(".*.tmp"):  # left by an attempt that was killed mid-write
        stale.unlink(missing_ok=True)
    t0 = time.perf_counter()
    status, error, statistics = STATUS_FAILED, None, {}
    try:
        # nothing of the case goes back to the cluster: inside a task xarray would otherwise
        # write through a cluster-wide lock (a client in the worker, scheduler round trips)
        with dask.config.set(scheduler="synchronous"):
            result = simulate(load_config(config, list(overrides)))
            wall_s = time.perf_counter() - t0
            result.write_netcdf(case_dir / RESULT_FILE)
        status, statistics = STATUS_OK, result.statistics
    except (ConfigError, StaticsError, SimulationError, OSError) as exc:
        error = _one_line(exc)
    except Exception as exc:  # a bug in one case must not stop the others; say what it was
        error = f"internal error: {type(exc).__name__}: {_one_line(exc)}"
    if status != STATUS_OK:
        wall_s = time.perf_counter() - t0
        (case_dir / RESULT_FILE).unlink(missing_ok=True)  # none of an earlier attempt
    record = _case_record(case_id, params, overrides, status, error, statistics, wall_s)
    _write_json(case_dir / CASE_FILE, record)
    return record


def default_workers() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


@contextmanager
def _children_ignore_sigint():
    """Start processes that ignore SIGINT (the disposition survives exec, and Python then
    installs no KeyboardInterrupt handler). Ctrl-C reaches the whole foreground process group:
    only the client should act on it (cancel, close the cluster), not every worker with a
    traceback. Ctrl-C is ignored while the workers start."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextmanager
def dask_client(scheduler=None, n_workers: int | None = None):
    """A :class:`distributed.Client`, closed (with its local cluster) on the way out.

    ``scheduler`` None: a local cluster of ``n_workers`` single-threaded processes; a string:
    the address of a running scheduler (``tcp://host:8786``); a Client: used as it is, and left
    open.
    """
    from distributed import Client, LocalCluster

    if isinstance(scheduler, Client):
        yield scheduler
    elif scheduler is None:
        with _children_ignore_sigint():
            # dashboard on a free port: a fixed one may be taken (another sweep, a scheduler)
            cluster = LocalCluster(
                n_workers=n_workers or default_workers(),
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
            )
        with cluster, Client(cluster) as client:
            yield client
    else:
        try:
            client = Client(scheduler)
        except (OSError, ValueError, TimeoutError) as exc:
            raise ConnectionError(
                f"cannot connect to the Dask scheduler at {scheduler}: {_one_line(exc)}"
            ) from None
        with client:
            yield client
