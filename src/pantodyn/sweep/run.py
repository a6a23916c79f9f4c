"""Running a sweep's cases on Dask.

:func:`run_case` is the task, one per case (workers import it as
``pantodyn.sweep.run.run_case``); :func:`dask_client` gives the cluster (a local one whose
processes ignore Ctrl-C, a running scheduler, or a given Client); :func:`run_plan` runs the
cases of a :class:`~pantodyn.sweep.plan.SweepPlan` not finished yet, writing ``sweep.json``
and the tables as they finish; :func:`run_sweep` plans, runs and plots a sweep. dask and
distributed are imported where they are used.
"""

from __future__ import annotations

import logging
import os
import signal
import threading
import time
import uuid
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from contextlib import ExitStack, contextmanager, suppress
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._files import WriteError, hold_lock, make_dir
from ..config import ConfigError, ModelConfig, load_config
from ..notes import Note
from .params import _one_line
from .plan import Case, SweepPlan, plan_sweep
from .storage import (
    CASE_FILE,
    LOCK_FILE,
    RESULT_FILE,
    STATUS_FAILED,
    STATUS_OK,
    SWEEP_FILE,
    _case_record,
    _write_json,
    read_case,
    worker_config,
)

if TYPE_CHECKING:  # pandas and distributed are imported where they are used
    import pandas

#: the sweep's lock is held: the message's end
LOCKED = "another sweep is running in this folder (wait for it to finish, or give another -o)"


class CaseNote(Note):
    """A note a case's run gave (a warning meant for one ``note:`` line, e.g. that the time loop
    runs in Python), said once per sweep in the process that runs the sweep: a worker's own
    warnings would reach the terminal as raw Python warnings, once per worker."""


def _is_note(category: type) -> bool:
    """Whether a warning is one the command line shows as a ``note:`` line."""
    return issubclass(category, Note)


class CaseRetried(Note):
    """The worker running a case died (Dask's ``KilledWorker``: killed, out of memory, ...)
    and the case runs again, once. The command line shows it as one ``note:`` line."""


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
        ``"failed"`` and ``error`` is its message. A case found finished (an earlier attempt
        whose worker died before it reported) is not run again: its record is returned.

    Raises
    ------
    WriteError
        A file of the case cannot be written (no space, no permission): not the case's
        failure, the sweep's.
    """
    import dask

    from ..fem.statics import StaticsError
    from ..simulation import simulate
    from ..solvers.base import SimulationError

    case_dir = Path(case_dir)
    done = read_case(case_dir)
    if done is not None and done["status"] == STATUS_OK:
        return done
    make_dir(case_dir)
    for stale in case_dir.glob(".*.tmp"):  # left by an attempt that was killed mid-write
        stale.unlink(missing_ok=True)
    t0 = time.perf_counter()
    status, error, statistics = STATUS_FAILED, None, {}
    caught: list = []
    try:
        # nothing of the case goes back to the cluster: inside a task xarray would otherwise
        # write through a cluster-wide lock (a client in the worker, scheduler round trips)
        with (
            dask.config.set(scheduler="synchronous"),
            warnings.catch_warnings(record=True) as caught,
        ):
            warnings.simplefilter("always")
            result = simulate(load_config(config, list(overrides)))
            wall_s = time.perf_counter() - t0
            result.write_netcdf(case_dir / RESULT_FILE)
        status, statistics = STATUS_OK, result.statistics
    except WriteError:
        raise
    except (ConfigError, StaticsError, SimulationError, OSError) as exc:
        error = _one_line(exc)
    except Exception as exc:  # a bug in one case must not stop the others; say what it was
        error = f"internal error: {type(exc).__name__}: {_one_line(exc)}"
    if status != STATUS_OK:
        wall_s = time.perf_counter() - t0
        (case_dir / RESULT_FILE).unlink(missing_ok=True)  # none of an earlier attempt
    record = _case_record(case_id, params, overrides, status, error, statistics, wall_s)
    notes = []
    for w in caught:
        if _is_note(w.category):
            if str(w.message) not in notes:
                notes.append(str(w.message))
        else:  # any other warning as it was: the caller's filters decide
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    record["notes"] = notes
    _write_json(case_dir / CASE_FILE, record)
    return record


def prepare_line(config: str | ModelConfig, overrides: Sequence[str]) -> bool:
    """Build and cache the modal basis of a line (the Dask task that runs once per line before
    its cases, which then load it: :func:`pantodyn.simulation.prepare_basis`). A failure is
    left to the cases, which report it each with its own message."""
    import dask

    from ..simulation import prepare_basis

    try:
        with dask.config.set(scheduler="synchronous"):
            return prepare_basis(load_config(config, list(overrides)))
    except Exception:  # noqa: BLE001 - each case runs (and reports) the same failure itself
        return False


def _line_groups(config, cases) -> dict:
    """The cases to run grouped by the line whose basis they share ({line key: [case, ...]});
    cases whose solver needs no basis are left out."""
    from ..simulation import line_key

    groups: dict[str, list] = {}
    for case in cases:
        cfg = load_config(config, list(case.overrides))
        if cfg.simulation.solver.startswith("modal"):
            groups.setdefault(line_key(cfg), []).append(case)
    return groups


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
            # dashboard on a free port: a fixed one may be taken (another sweep, a scheduler);
            # Dask's log lines off (a worker's death, an event loop slow under load): the
            # sweep says what matters itself (a case failed, or run again)
            cluster = LocalCluster(
                n_workers=n_workers or default_workers(),
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
                silence_logs=logging.CRITICAL,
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


def run_plan(
    plan: SweepPlan,
    scheduler=None,
    n_workers: int | None = None,
    progress: Callable[[int, int, dict], None] | None = None,
) -> pandas.DataFrame:
    """Run the cases of ``plan`` not finished yet, one Dask task each; return the full table.

    The sweep's folder is locked while it runs (``sweep.lock``, :func:`pantodyn._files.hold_lock`:
    released by the OS however the sweep ends). A case whose worker dies (Dask's
    ``KilledWorker``, once the scheduler has given up on it) runs again, once, with a
    :class:`CaseRetried` warning.

    Parameters
    ----------
    plan : SweepPlan
        From :func:`~pantodyn.sweep.plan.plan_sweep`; its ``records`` get each case that
        finishes.
    scheduler : None, str or distributed.Client
        None: a local cluster (``n_workers`` processes, one thread each); a scheduler
        address such as ``tcp://host:8786``; or a Client to use.
    n_workers : int, optional
        Size of the local cluster (default: all cores; never more than cases to run).
    progress : callable(done, total, record), optional
        Called after each case finishes, with its ``case.json`` record.

    Raises
    ------
    ConnectionError
        The scheduler cannot be reached.
    LockedError
        Another sweep holds the folder's lock (nothing is run or written).
    WriteError
        A file of the sweep cannot be written (no space, no permission): the sweep stops; the
        cases finished before are kept.
    """
    if n_workers is not None and (not isinstance(n_workers, int) or n_workers < 1):
        raise ValueError(f"n_workers = {n_workers!r}: must be a whole number >= 1")
    with ExitStack() as stack:
        created = not plan.out_dir.exists()
        make_dir(plan.out_dir)
        lock = stack.enter_context(hold_lock(plan.out_dir / LOCK_FILE, LOCKED))
        plan.refresh()  # cases another sweep finished since the plan was made
        todo = list(plan.to_run)
        if todo:
            n_local = min(n_workers or default_workers(), len(todo))
            try:
                client = stack.enter_context(dask_client(scheduler, n_local))
            except ConnectionError:
                if created:  # a scheduler that cannot be reached leaves nothing behind
                    with suppress(OSError):
                        lock.unlink()
                        plan.out_dir.rmdir()
                raise
        config = worker_config(plan.config, plan.base_file, plan.out_dir)
        _write_json(plan.out_dir / SWEEP_FILE, plan.definition())
        plan.write_tables()
        if todo:
            _run_cases(client, plan, config, todo, scheduler is not None, progress)
    return plan.table()


def _run_cases(client, plan: SweepPlan, config, todo: list[Case], remote: bool, progress):
    """Submit the cases of ``todo`` (after their lines' bases) and collect them as they finish;
    a case whose worker died is submitted again, once."""
    from distributed import KilledWorker, as_completed

    def submit(case: Case, ready=None):
        return client.submit(
            _after,
            ready,
            config,
            list(case.overrides),
            str(plan.case_dir(case)),
            case.case_id,
            case.params,
            key=f"pantodyn-case-{case.case_id}-{uuid.uuid4().hex[:8]}",
            pure=False,
        )

    # each line's basis is built once, by one task, before the cases of that line
    # (which then load it from the on-disk cache instead of each computing it)
    ready = {}
    for group in _line_groups(config, todo).values():
        first = group[0]
        task = client.submit(
            prepare_line,
            config,
            list(first.overrides),
            key=f"pantodyn-basis-{first.case_id}-{uuid.uuid4().hex[:8]}",
            pure=False,
        )
        ready.update({case.case_id: task for case in group})
    futures = {submit(case, ready.get(case.case_id)): case for case in todo}
    retried: set[str] = set()
    done = 0
    try:
        running = as_completed(futures)
        said: set[str] = set()
        for future in running:
            case = futures[future]
            if (
                future.status == "error"
                and isinstance(future.exception(), KilledWorker)
                and case.case_id not in retried
            ):
                retried.add(case.case_id)
                warnings.warn(
                    CaseRetried(
                        f"case {case.case_id}: its worker died (Dask's KilledWorker: killed, "
                        "out of memory?); running the case again, once"
                    ),
                    stacklevel=2,
                )
                again = submit(case)
                futures[again] = case
                running.add(again)
                continue
            done += 1
            plan.records[case.case_id] = _collect(plan, case, future)
            for note in plan.records[case.case_id].get("notes", []):
                if note not in said:
                    said.add(note)
                    warnings.warn(CaseNote(note), stacklevel=2)
            plan.write_tables()
            if progress is not None:
                progress(done, len(todo), plan.records[case.case_id])
    except BaseException:
        # Ctrl-C or an error here: on a cluster that outlives us, stop the cases
        # still queued (they would run on for nobody); a local one closes anyway.
        # The finished cases are on disk.
        if remote:
            client.cancel(list(futures))
        raise


def _after(_ready, *args) -> dict:
    """:func:`run_case`, once the task it is given (its line's basis, or None) has finished."""
    return run_case(*args)


def _collect(plan: SweepPlan, case: Case, future) -> dict:
    try:
        return future.result()
    except WriteError:  # no space, no permission: the sweep's problem, not the case's
        raise
    except Exception as exc:  # the task never returned (worker died, ...): record it here
        record = _case_record(
            case.case_id,
            case.params,
            case.overrides,
            STATUS_FAILED,
            f"{type(exc).__name__}: {_one_line(exc)}",
            {},
            None,
        )
        _write_json(plan.case_dir(case) / CASE_FILE, record)
        return record


def run_sweep(
    config: str | Path | ModelConfig,
    params: Mapping[str, Sequence[Any]],
    out_dir: str | Path,
    zip: bool = False,
    scheduler=None,
    n_workers: int | None = None,
    overrides: Iterable[str] = (),
    progress: Callable[[int, int, dict], None] | None = None,
    retry_failed: bool = False,
    plot: bool = True,
) -> pandas.DataFrame:
    """Run a parameter sweep on Dask, resuming an earlier run in ``out_dir``.

    Parameters
    ----------
    config : preset name, TOML path or ModelConfig
        The base model.
    params : mapping of dotted config key -> list of values
        The swept parameters (``speed_kmh`` is short for ``simulation.speed_kmh``), e.g.
        ``{"friction.mu": [0.1, 0.2], "speed_kmh": [250, 300]}``.
        :func:`~pantodyn.sweep.params.parse_param` reads the command line's
        ``KEY=start:stop:count`` / ``KEY=a,b,c``.
    out_dir : str or Path
        The sweep's folder (layout in :mod:`pantodyn.sweep`). On an existing cluster, a path
        every worker sees.
    zip : bool
        Take the lists side by side (equal lengths) instead of every combination.
    scheduler : None, str or distributed.Client
        None: a local cluster; ``"tcp://host:8786"``: a running scheduler; or a Client.
    n_workers : int, optional
        Processes of the local cluster (default: all cores).
    overrides : list of "section.key=value"
        Fixed overrides applied to every case (the CLI's ``--set``).
    progress : callable(done, total, record), optional
        Called after each case that runs now finishes.
    retry_failed : bool
        Run again the cases that failed before (finished cases are always skipped).
    plot : bool
        Draw ``DIR/plots/<key>.png`` at the end (needs at least one finished case).

    Returns
    -------
    pandas.DataFrame
        One row per finished case, as ``results.parquet``: ``case_id``, ``status``, each swept
        parameter by its dotted key, each statistic, ``error``, ``wall_s``.

    Raises
    ------
    ConfigError
        Before anything runs, for a bad key or value (see :func:`plan_sweep`).
    ConnectionError
        The scheduler cannot be reached.
    """
    plan = plan_sweep(
        config, params, out_dir, zip=zip, overrides=overrides, retry_failed=retry_failed
    )
    table = run_plan(plan, scheduler=scheduler, n_workers=n_workers, progress=progress)
    if plot:
        plan.plot(table)
    return table
