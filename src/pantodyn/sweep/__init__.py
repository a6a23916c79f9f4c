"""Parameter sweeps on Dask: many runs of one model, a few config values apart.

A sweep is a base config (preset name, TOML file or :class:`~pantodyn.config.ModelConfig`),
fixed overrides (``--set``) and swept parameters, each a dotted config key with a list of
values. The cases are every combination of the lists (Cartesian product) or, with ``zip``, the
lists taken side by side. A case is the override list ``[*fixed, "key=value", ...]``; one Dask
task per case loads the config from the base and those overrides, calls
:func:`pantodyn.simulation.simulate` (exactly what a direct ``simulate(load_config(base,
overrides))`` does) and writes its own files the moment it finishes::

    DIR/sweep.json                     the sweep: base, overrides, parameters, case ids
    DIR/base.toml                      a copy of the base TOML file (when the base is a file)
    DIR/cases/<case_id>/result.nc      the run (pantodyn.results; config and version inside)
    DIR/cases/<case_id>/case.json      parameters, overrides, status, error, statistics, wall time
    DIR/results.csv, results.parquet   one row per finished case, rewritten after each one
    DIR/plots/<key>.png                each statistic against each swept parameter

Every file is written atomically (a temporary file in the same folder, then ``os.replace``), so
a crash or Ctrl-C loses only the cases still running, and running the same sweep again skips
every case whose ``case.json`` says it finished (resume).

A case id is readable and stable: the swept values, then 8 hex digits of the SHA-256 of the
case's validated config without ``meta`` and ``sources``, e.g.
``static_uplift_force120_speed_kmh250-1f3a9c0b``. It does not depend on where the case sits in
the grid, so a grown grid keeps the cases already run; and any change of the model (the base
file, a ``--set``, a swept value) gives a new id, so a result is never reused for another model.
A new pantodyn version does not change the ids (``case.json`` records the version).

Config errors (an unknown key, a value the schema rejects, lists of unequal length with
``zip``) are raised as :class:`~pantodyn.config.ConfigError` before anything runs. What only a
run can tell (a speed at or above the wave speed, a time step too coarse for the mesh, a line
that cannot hang, a numerical blow-up) fails that case alone: it is recorded with its message
and the others go on.
"""

from __future__ import annotations

import builtins
import hashlib
import itertools
import json
import re
import uuid
from collections.abc import Callable, Iterable, Mapping, Sequence
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .. import __version__
from ..config import ConfigError, ModelConfig, load_config, parse_overrides, preset_names
from .params import (
    ALIASES,
    _one_line,
    canonical_key,
    check_key,
    parse_param,
    parse_values,
    toml_value,
)
from .params import RANGE_DIGITS as RANGE_DIGITS
from .plots import plot_results
from .run import dask_client, default_workers, run_case
from .storage import BASE_FILE as BASE_FILE
from .storage import (
    CASE_FILE,
    CASES_DIR,
    STATISTICS,
    STATUS_FAILED,
    STATUS_OK,
    SWEEP_FILE,
    _case_record,
    _plain,
    _utc_now,
    _write_json,
    read_case,
    results_table,
    worker_config,
    write_tables,
)
from .storage import PLOTS_DIR as PLOTS_DIR
from .storage import RESULT_FILE as RESULT_FILE
from .storage import TABLE_CSV as TABLE_CSV
from .storage import TABLE_PARQUET as TABLE_PARQUET

if TYPE_CHECKING:  # pandas and distributed are imported where they are used
    import pandas

# --- cases --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """One run of a sweep.

    Parameters
    ----------
    case_id : str
        Stable, readable id; the case's folder under ``DIR/cases``.
    params : dict of str -> value
        The swept values of this case, by dotted config key.
    overrides : tuple of str
        ``"section.key=value"`` strings (fixed ones first) that make the case from the base.
    """

    case_id: str
    params: dict[str, Any]
    overrides: tuple[str, ...]


def _label(value: Any) -> str:
    if isinstance(value, float):
        text = f"{value:g}"
    elif isinstance(value, list):
        text = "-".join(_label(v) for v in value) or "empty"
    else:
        text = str(value)
    return re.sub(r"[^A-Za-z0-9.+-]+", "-", text).strip("-")[:24] or "x"


def short_names(keys: Iterable[str]) -> dict[str, str]:
    """The last part of each key, or the whole key where two keys share a last part."""
    keys = list(keys)
    leaves = [k.rsplit(".", 1)[-1] for k in keys]
    return {
        k: leaf if leaves.count(leaf) == 1 else k
        for k, leaf in builtins.zip(keys, leaves, strict=True)
    }


def model_hash(cfg: ModelConfig) -> str:
    """8 hex digits of the SHA-256 of every model value (``meta`` and ``sources`` left out:
    renaming a model or correcting a citation does not change what it computes)."""
    data = cfg.model_dump(mode="json", exclude={"meta", "sources"})
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:8]


def make_case_id(params: Mapping[str, Any], cfg: ModelConfig, names: Mapping[str, str]) -> str:
    """``<name><value>_..._<hash>``, e.g. ``mu0.3_speed_kmh250-1f3a9c0b``."""
    prefix = "_".join(f"{names[k]}{_label(v)}" for k, v in params.items())[:80]
    return f"{prefix}-{model_hash(cfg)}"


@dataclass
class SweepPlan:
    """A validated sweep: its cases, and which of them finished in an earlier run.

    Made by :func:`plan_sweep`, which writes nothing; :meth:`run` runs ``to_run`` (once: plan
    again to resume). ``records`` holds the ``case.json`` of every finished case.
    """

    config: str | ModelConfig
    label: str
    base_file: Path | None
    params: dict[str, list]
    zip: bool
    overrides: tuple[str, ...]
    out_dir: Path
    cases: list[Case]
    records: dict[str, dict] = field(default_factory=dict)
    to_run: list[Case] = field(default_factory=list)

    @property
    def n_skipped(self) -> int:
        """Cases that finished earlier and are not run again."""
        return len(self.cases) - len(self.to_run)

    def case_dir(self, case: Case) -> Path:
        return self.out_dir / CASES_DIR / case.case_id

    def definition(self) -> dict:
        """What ``sweep.json`` holds."""
        return {
            "config": self.label,
            "base_file": BASE_FILE if self.base_file is not None else None,
            "overrides": list(self.overrides),
            "params": _plain(self.params),
            "zip": self.zip,
            "n_cases": len(self.cases),
            "cases": [{"case_id": c.case_id, "params": _plain(c.params)} for c in self.cases],
            "pantodyn_version": __version__,
            "written_utc": _utc_now(),
        }

    def table(self) -> pandas.DataFrame:
        """One row per finished case, in grid order: case_id, status, each swept parameter
        (by dotted key), each statistic (NaN if failed), error (None if ok), wall_s."""
        return results_table(self.cases, self.params, self.records)

    def write_tables(self) -> pandas.DataFrame:
        """Rewrite ``results.csv`` and ``results.parquet``, atomically; return the table."""
        table = self.table()
        write_tables(self.out_dir, table)
        return table

    def run(
        self,
        scheduler=None,
        n_workers: int | None = None,
        progress: Callable[[int, int, dict], None] | None = None,
    ) -> pandas.DataFrame:
        """Run the cases not finished yet, one Dask task each; return the full table.

        Parameters
        ----------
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
        """
        if n_workers is not None and (not isinstance(n_workers, int) or n_workers < 1):
            raise ValueError(f"n_workers = {n_workers!r}: must be a whole number >= 1")
        todo = list(self.to_run)
        with ExitStack() as stack:
            # the cluster first: a scheduler that cannot be reached leaves nothing behind
            if todo:
                n_local = min(n_workers or default_workers(), len(todo))
                client = stack.enter_context(dask_client(scheduler, n_local))
            self.out_dir.mkdir(parents=True, exist_ok=True)
            config = worker_config(self.config, self.base_file, self.out_dir)
            _write_json(self.out_dir / SWEEP_FILE, self.definition())
            self.write_tables()
            if todo:
                from distributed import as_completed

                futures = {
                    client.submit(
                        run_case,
                        config,
                        list(case.overrides),
                        str(self.case_dir(case)),
                        case.case_id,
                        case.params,
                        key=f"pantodyn-case-{case.case_id}-{uuid.uuid4().hex[:8]}",
                        pure=False,
                    ): case
                    for case in todo
                }
                try:
                    for done, future in enumerate(as_completed(futures), start=1):
                        case = futures[future]
                        self.records[case.case_id] = self._collect(case, future)
                        self.write_tables()
                        if progress is not None:
                            progress(done, len(todo), self.records[case.case_id])
                except BaseException:
                    # Ctrl-C or an error here: on a cluster that outlives us, stop the cases
                    # still queued (they would run on for nobody); a local one closes anyway.
                    # The finished cases are on disk.
                    if scheduler is not None:
                        client.cancel(list(futures))
                    raise
        return self.table()

    def _collect(self, case: Case, future) -> dict:
        try:
            return future.result()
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
            _write_json(self.case_dir(case) / CASE_FILE, record)
            return record

    def plot(self, table: pandas.DataFrame | None = None) -> list[Path]:
        """Each statistic against each swept parameter, ``DIR/plots/<key>.png``."""
        table = self.table() if table is None else table
        return plot_results(table, self.params, self.out_dir, zipped=self.zip, label=self.label)


def _base(config: str | Path | ModelConfig) -> tuple[str | ModelConfig, str, Path | None]:
    """(what load_config takes, a label, the TOML file to copy for the workers or None)."""
    if isinstance(config, ModelConfig):
        return config, f"ModelConfig {config.meta.name}", None
    name = str(config)
    if name in preset_names():
        return name, f"preset {name}", None
    path = Path(config)
    if not path.is_file():
        load_config(name)  # raises the loader's own message
    path = path.absolute()
    return str(path), str(path), path


def _value_list(key: str, values: Any, allow_repeats: bool = False) -> list:
    if isinstance(values, str) or not isinstance(values, Iterable):
        raise ConfigError(
            f"--param {key}: give a list of values, not {values!r} (parse_param reads the "
            "command line's start:stop:count)"
        )
    values = [_plain(v) for v in values]
    if not values:
        raise ConfigError(f"--param {key}: no values")
    texts = [toml_value(v) for v in values]
    repeated = sorted({t for t in texts if texts.count(t) > 1})
    # zipped lists may repeat a value (the cases differ in another list; the same-model
    # check below catches two identical cases)
    if repeated and not allow_repeats:
        raise ConfigError(f"--param {key}: value {repeated[0]} is given more than once")
    return values


def plan_sweep(
    config: str | Path | ModelConfig,
    params: Mapping[str, Sequence[Any]],
    out_dir: str | Path,
    zip: bool = False,
    overrides: Iterable[str] = (),
    retry_failed: bool = False,
) -> SweepPlan:
    """Validate a sweep, build every case's config, and find the cases finished earlier.

    Writes nothing. Parameters as for :func:`run_sweep`.

    Raises
    ------
    ConfigError
        One line naming the key or value: an unknown key, a value the schema rejects (for any
        case), a parameter also given in ``overrides``, lists of unequal length with ``zip``.
    """
    fixed = tuple(str(o) for o in overrides)
    swept: dict[str, list] = {}
    for key, values in params.items():
        canon = canonical_key(key)
        check_key(canon)
        if canon in swept:
            raise ConfigError(f"--param {canon}: given twice ('{key}' is the same key)")
        swept[canon] = _value_list(canon, values, allow_repeats=zip)
    if not swept:
        raise ConfigError("sweep: no parameter to sweep (give at least one --param KEY=SPEC)")
    for key in parse_overrides(fixed):
        if key in swept:
            raise ConfigError(f"--param {key}: also fixed by --set {key}=...; give it once")
    source, label, base_file = _base(config)
    load_config(source, fixed)  # a bad --set is reported as such
    for key, values in swept.items():  # each value alone first: the error names it
        for value in values:
            try:
                load_config(source, [*fixed, f"{key}={toml_value(value)}"])
            except ConfigError as exc:
                raise ConfigError(f"--param {key}: {_one_line(exc)}") from None
    if zip:
        lengths = {k: len(v) for k, v in swept.items()}
        if len(set(lengths.values())) > 1:
            shown = ", ".join(f"{k} has {n}" for k, n in lengths.items())
            raise ConfigError(f"--zip: the value lists must be of equal length ({shown})")
        combos = list(builtins.zip(*swept.values(), strict=True))
    else:
        combos = list(itertools.product(*swept.values()))
    names = short_names(swept)
    cases: list[Case] = []
    seen: dict[str, dict] = {}
    for combo in combos:
        case_params = dict(builtins.zip(swept, combo, strict=True))
        case_overrides = (*fixed, *(f"{k}={toml_value(v)}" for k, v in case_params.items()))
        try:
            cfg = load_config(source, case_overrides)
        except ConfigError as exc:
            shown = ", ".join(f"{k}={toml_value(v)}" for k, v in case_params.items())
            raise ConfigError(f"--param: the case {shown}: {_one_line(exc)}") from None
        case_id = make_case_id(case_params, cfg, names)
        if case_id in seen:
            raise ConfigError(
                f"--param: the cases {seen[case_id]} and {case_params} are the same model"
            )
        seen[case_id] = case_params
        cases.append(Case(case_id, case_params, case_overrides))
    plan = SweepPlan(
        config=source,
        label=label,
        base_file=base_file,
        params=swept,
        zip=bool(zip),
        overrides=fixed,
        out_dir=Path(out_dir).absolute(),
        cases=cases,
    )
    for case in cases:
        record = read_case(plan.case_dir(case))
        finished = record is not None and (record["status"] == STATUS_OK or not retry_failed)
        if finished:
            plan.records[case.case_id] = record
        else:
            plan.to_run.append(case)
    return plan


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
        ``{"friction.mu": [0.1, 0.2], "speed_kmh": [250, 300]}``. :func:`parse_param` reads the
        command line's ``KEY=start:stop:count`` / ``KEY=a,b,c``.
    out_dir : str or Path
        The sweep's folder (layout in the module docstring). On an existing cluster, a path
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
    table = plan.run(scheduler=scheduler, n_workers=n_workers, progress=progress)
    if plot:
        plan.plot(table)
    return table


__all__ = [
    "ALIASES",
    "STATISTICS",
    "Case",
    "SweepPlan",
    "dask_client",
    "parse_param",
    "parse_values",
    "plan_sweep",
    "read_case",
    "run_case",
    "run_sweep",
    "toml_value",
]
