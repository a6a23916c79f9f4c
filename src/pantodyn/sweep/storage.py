"""What a sweep writes to disk, and reads back to resume.

The file layout (the names below; see :mod:`pantodyn.sweep`), a case's ``case.json`` record
(:func:`read_case` reads one back: None if the case must run again), the results tables
``results.csv`` and ``results.parquet``, and the copy of the base TOML file the workers load.
Every file is written atomically (:func:`pantodyn._files.write_atomic`).
"""

from __future__ import annotations

import json
import math
import socket
import sys
from collections.abc import Iterable, Mapping
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._files import write_atomic
from ..config import ModelConfig, load_config, to_toml
from ..standards import STATISTIC_LABELS
from ..version import __version__

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

if TYPE_CHECKING:  # pandas is imported where it is used
    import pandas

#: the statistics of a run, in table order (``Result.statistics`` keys)
STATISTICS = tuple(STATISTIC_LABELS)
CASES_DIR = "cases"
CASE_FILE = "case.json"
RESULT_FILE = "result.nc"
SWEEP_FILE = "sweep.json"
#: the lock a running sweep holds on its folder (:func:`pantodyn._files.hold_lock`)
LOCK_FILE = "sweep.lock"
BASE_FILE = "base.toml"
TABLE_CSV = "results.csv"
TABLE_PARQUET = "results.parquet"
PLOTS_DIR = "plots"
STATUS_OK = "ok"
STATUS_FAILED = "failed"


def _plain(value: Any) -> Any:
    """numpy scalars and arrays -> Python values (for JSON and the tables)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray | tuple | list):
        return [_plain(v) for v in value]
    return value


def _write_json(path: Path, data: Any) -> Path:
    text = json.dumps(data, indent=2, allow_nan=False) + "\n"
    return write_atomic(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


def _finite_or_none(value: Any) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _utc_now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _case_record(case_id, params, overrides, status, error, statistics, wall_s) -> dict:
    return {
        "case_id": case_id,
        "params": _plain(dict(params)),
        "overrides": list(overrides),
        "status": status,
        "error": error,
        "statistics": {k: _finite_or_none(v) for k, v in statistics.items()},
        "wall_s": wall_s,
        "result": RESULT_FILE if status == STATUS_OK else None,
        "pantodyn_version": __version__,
        "host": socket.gethostname(),
        "finished_utc": _utc_now(),
    }


def read_case(case_dir: str | Path) -> dict | None:
    """The ``case.json`` of a finished case, or None (absent, unreadable, or 'ok' without its
    result file: then the case runs again)."""
    case_dir = Path(case_dir)
    try:
        record = json.loads((case_dir / CASE_FILE).read_text("utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("status") not in (STATUS_OK, STATUS_FAILED):
        return None
    if record["status"] == STATUS_OK and not (case_dir / RESULT_FILE).is_file():
        return None
    return record


def _table_cell(value: Any) -> Any:
    # lists (e.g. analysis.spans) as their JSON text: one type per column in CSV and Parquet
    return json.dumps(value) if isinstance(value, list) else value


def results_table(
    cases: Iterable[Any], params: Iterable[str], records: Mapping[str, dict]
) -> pandas.DataFrame:
    """One row per finished case, in grid order: case_id, status, each swept parameter
    (by dotted key), each statistic (NaN if failed), error (None if ok), wall_s.

    ``cases`` are the sweep's :class:`~pantodyn.sweep.plan.Case` objects, ``params`` its swept
    keys, ``records`` the ``case.json`` of each finished case by case id.
    """
    import pandas as pd

    params = list(params)
    extra = sorted(
        {k for r in records.values() for k in r.get("statistics") or {}} - set(STATISTICS)
    )
    stats = [*STATISTICS, *extra]
    rows = []
    for case in cases:
        record = records.get(case.case_id)
        if record is None:
            continue
        row = {"case_id": case.case_id, "status": record["status"]}
        row.update({k: _table_cell(case.params[k]) for k in params})
        values = record.get("statistics") or {}
        for k in stats:
            value = values.get(k)
            row[k] = float("nan") if value is None else float(value)
        row["error"] = record.get("error")
        row["wall_s"] = record.get("wall_s")
        rows.append(row)
    return pd.DataFrame(rows, columns=["case_id", "status", *params, *stats, "error", "wall_s"])


def write_tables(out_dir: Path, table: pandas.DataFrame) -> None:
    """Rewrite ``out_dir/results.csv`` and ``out_dir/results.parquet`` from ``table``,
    atomically."""
    write_atomic(out_dir / TABLE_CSV, lambda tmp: table.to_csv(tmp, index=False))
    write_atomic(
        out_dir / TABLE_PARQUET,
        lambda tmp: table.to_parquet(tmp, index=False, engine="pyarrow"),
    )


def worker_config(
    config: str | ModelConfig, base_file: Path | None, out_dir: Path
) -> str | ModelConfig:
    """The base as the workers load it: a file is read from its copy in ``out_dir``
    (``base.toml``, rewritten if it differs), which they must see anyway to write their
    results. A file built on another (a top-level ``base``) is copied resolved, as the full
    config it stands for, so the copy does not depend on the files it names."""
    if base_file is None:
        return config
    dest = out_dir / BASE_FILE
    text = base_file.read_bytes()
    if _names_a_base(text):
        text = to_toml(load_config(base_file)).encode("utf-8")
    if not dest.is_file() or dest.read_bytes() != text:
        write_atomic(dest, lambda tmp: Path(tmp).write_bytes(text))
    return str(dest)


def _names_a_base(text: bytes) -> bool:
    """Whether a config file's TOML has a top-level ``base`` (False if it is not TOML: the
    loader reports that)."""
    try:
        return "base" in tomllib.loads(text.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False
