"""An EN 50367 / TSI Energy assessment: a speed sweep, each case held to the limits.

:func:`plan_assessment` validates the speeds and every case (the config, the run checks) and
plans them as a sweep over ``simulation.speed_kmh`` (:func:`pantodyn.sweep.plan_sweep`: the
sweep's folder layout, ids, resume and atomic files; the modal basis built once per line);
:func:`run_assessment` runs what is not finished, compares each speed's and pantograph's
statistics with the limits (:mod:`pantodyn.limits`), writes ``DIR/assessment.json`` and
``DIR/report.html`` (atomically) and returns the assessment as a dict.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Callable, Iterable, Sequence
from datetime import datetime, timezone
from pathlib import Path

from .._files import write_atomic
from ..config import ConfigError, ModelConfig, load_config
from ..limits import FAIL, NA, PASS, Limits, evaluate, load_limits, overall
from ..results import load_result
from ..simulation import check_run
from ..sweep import parse_values, plan_sweep
from ..sweep.params import _one_line
from ..sweep.plan import SweepPlan
from ..sweep.run import run_plan
from ..sweep.storage import CASES_DIR, RESULT_FILE, STATUS_OK, SWEEP_FILE, TABLE_CSV
from ..version import __version__
from .pantographs import pantograph_statistics, pantograph_traces

SPEED_KEY = "simulation.speed_kmh"
ASSESSMENT_FILE = "assessment.json"
#: one row per speed, pantograph and criterion (the per-pantograph table)
ROWS_FILE = "assessment.csv"
ROW_COLUMNS = (
    "speed_kmh",
    "case_id",
    "status",
    "pantograph",
    "offset_m",
    "criterion",
    "statistic",
    "value",
    "lower",
    "upper",
    "verdict",
    "reason",
    "confidence",
)
REPORT_FILE = "report.html"
FORMAT = "pantodyn-assessment-1"
#: the whole assessment's verdict when a case did not run (a failed case is no evidence)
INCOMPLETE = "INCOMPLETE"
NOT_RUN = "NOT RUN"


def parse_speeds(spec: str) -> list[float | int]:
    """The speeds of ``--speeds``: ``start:stop:count`` or a comma list, as ``sweep --param``
    (:func:`pantodyn.sweep.parse_values`); each a finite number > 0 km/h, none twice."""
    try:
        values = parse_values(SPEED_KEY, str(spec))
    except ConfigError as exc:
        text = _one_line(exc).split(": ", 1)[-1]
        raise ConfigError(f"--speeds {spec}: {text}") from None
    for v in values:
        if not (isinstance(v, int | float) and not isinstance(v, bool)) or not (
            math.isfinite(v) and v > 0
        ):
            raise ConfigError(
                f"--speeds {spec}: {v!r} is not a speed; allowed: numbers > 0 [km/h], as "
                "start:stop:count (200:320:7) or a comma list (250,300)"
            )
    repeated = sorted({float(v) for v in values if [float(w) for w in values].count(float(v)) > 1})
    if repeated:
        raise ConfigError(f"--speeds {spec}: {repeated[0]:g} km/h is given more than once")
    return values


def _speed_error(exc: ConfigError) -> ConfigError:
    text = _one_line(exc)
    return ConfigError(text.replace(f"--param {SPEED_KEY}", "--speeds", 1))


def plan_assessment(
    config: str | Path | ModelConfig,
    speeds: Sequence[float],
    out_dir: str | Path,
    overrides: Iterable[str] = (),
    retry_failed: bool = False,
) -> SweepPlan:
    """Validate and plan the speed sweep of an assessment; writes nothing.

    Raises
    ------
    ConfigError
        One line naming the option or field: a bad --set, a speed the schema rejects, a speed
        the run's checks reject (the wave speed, steps per element, ...), a speed also given
        by --set.
    """
    overrides = [str(o) for o in overrides]
    if any(o.partition("=")[0].strip() in (SPEED_KEY, "speed_kmh") for o in overrides):
        raise ConfigError(f"--set {SPEED_KEY}: the speeds come from --speeds; give them there")
    try:
        plan = plan_sweep(
            config,
            {SPEED_KEY: list(speeds)},
            out_dir,
            overrides=overrides,
            retry_failed=retry_failed,
        )
    except ConfigError as exc:
        raise _speed_error(exc) from None
    for case in plan.cases:
        try:
            check_run(load_config(plan.config, list(case.overrides)))
        except ConfigError as exc:
            speed = case.params[SPEED_KEY]
            raise ConfigError(f"--speeds: at {speed:g} km/h: {_one_line(exc)}") from None
    return plan


def config_hash(cfg: ModelConfig) -> str:
    """SHA-256 of every model value (``meta`` and ``sources`` left out, as the sweep's case
    ids: a citation's correction does not change what is computed)."""
    data = cfg.model_dump(mode="json", exclude={"meta", "sources"})
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _finite(stats: dict) -> dict:
    out = {}
    for k, v in stats.items():
        v = None if v is None else float(v)
        out[k] = v if v is not None and math.isfinite(v) else None
    return out


def _json_safe(value):
    """NaN and infinities as None, recursively (assessment.json is strict JSON)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    return value


def _case_entry(plan: SweepPlan, case, limits: Limits) -> tuple[dict, object | None]:
    speed = float(case.params[SPEED_KEY])
    record = plan.records.get(case.case_id) or {}
    entry = {
        "case_id": case.case_id,
        "speed_kmh": speed,
        "status": record.get("status", "not run"),
        "error": record.get("error"),
        "result": None,
        "config_hash": case.case_id.rsplit("-", 1)[-1],
        "wall_s": record.get("wall_s"),
        "solver_settings": None,
        "pantographs": [],
        "verdict": NOT_RUN,
    }
    if record.get("status") != STATUS_OK:
        return entry, None
    path = plan.case_dir(case) / RESULT_FILE
    result = load_result(path)
    entry["result"] = f"{CASES_DIR}/{case.case_id}/{RESULT_FILE}"
    entry["solver_settings"] = result.solver_settings
    for i, (offset, stats) in enumerate(pantograph_statistics(result)):
        stats = _finite(stats)
        rows = evaluate(limits, speed, stats)
        entry["pantographs"].append(
            {
                "index": i,
                "offset_m": offset,
                "statistics": stats,
                "criteria": rows,
                "verdict": overall(r["verdict"] for r in rows),
            }
        )
    entry["verdict"] = overall(p["verdict"] for p in entry["pantographs"])
    return entry, result


def assessment_of(
    plan: SweepPlan, limits: Limits, limits_label: str, wall_s: float | None = None
) -> tuple[dict, dict]:
    """The assessment of a planned (and run) sweep as a JSON-able dict, and the loaded
    results by case id (for the report's figures)."""
    cfg = load_config(plan.config, list(plan.overrides))
    cases, results = [], {}
    for case in plan.cases:
        entry, result = _case_entry(plan, case, limits)
        cases.append(entry)
        if result is not None:
            results[case.case_id] = result
    verdicts = [c["verdict"] for c in cases]
    rows = [r for c in cases for p in c["pantographs"] for r in p["criteria"]]
    if FAIL in verdicts:
        verdict = FAIL
    elif NOT_RUN in verdicts:
        verdict = INCOMPLETE
    else:
        verdict = overall(verdicts)
    first = next((c["solver_settings"] for c in cases if c["solver_settings"]), {}) or {}
    settings = {k: v for k, v in first.items() if k not in ("timings_s", "speed_m_s")}
    assessment = {
        "format": FORMAT,
        "pantodyn_version": __version__,
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "verdict": verdict,
        "summary": {
            "n_cases": len(cases),
            "n_run": sum(c["status"] == STATUS_OK for c in cases),
            "n_not_run": sum(c["verdict"] == NOT_RUN for c in cases),
            "n_pass": sum(r["verdict"] == PASS for r in rows),
            "n_fail": sum(r["verdict"] == FAIL for r in rows),
            "n_na": sum(r["verdict"] == NA for r in rows),
            "wall_s": wall_s,
        },
        "config": {
            "label": plan.label,
            "name": cfg.meta.name,
            "description": cfg.meta.description,
            "source": cfg.meta.source,
            "overrides": list(plan.overrides),
            "hash": config_hash(cfg),
            "resolved": cfg.model_dump(mode="json"),
        },
        "solver": {
            "solver": settings.get("solver", cfg.simulation.solver),
            "contact_law": cfg.contact.law,
            "time_step_s": cfg.simulation.time_step,
            "element_length_m": cfg.mesh.element_length,
            "settings": settings,
        },
        "limits": {
            "label": limits_label,
            "name": limits.meta.name,
            "title": limits.meta.title,
            "system": limits.meta.system,
            "note": limits.meta.note,
            "inputs": dict(limits.inputs),
            "criteria": [c.model_dump(mode="json") for c in limits.active],
        },
        "speeds_kmh": [float(c.params[SPEED_KEY]) for c in plan.cases],
        "cases": cases,
        "files": {
            "sweep": SWEEP_FILE,
            "results_table": TABLE_CSV,
            "rows": ROWS_FILE,
            "report": REPORT_FILE,
        },
    }
    return _json_safe(assessment), results


def traces_of(results: dict) -> dict:
    """The report's traces of each loaded result, by case id."""
    return {
        case_id: {
            "traces": pantograph_traces(r),
            "window": tuple(r.analysis_window),
            "support_x": [float(x) for x in r.support_x],
        }
        for case_id, r in results.items()
    }


def assessment_rows(assessment: dict) -> list[dict]:
    """One row per speed, pantograph and criterion (a speed that did not run: one row with
    its status and error), the columns of :data:`ROW_COLUMNS`."""
    rows = []
    for case in assessment["cases"]:
        base = {
            "speed_kmh": case["speed_kmh"],
            "case_id": case["case_id"],
            "status": case["status"],
        }
        if not case["pantographs"]:
            rows.append(
                {**dict.fromkeys(ROW_COLUMNS), **base, "verdict": NOT_RUN, "reason": case["error"]}
            )
        for p in case["pantographs"]:
            for r in p["criteria"]:
                rows.append(
                    {
                        **base,
                        "pantograph": p["index"],
                        "offset_m": p["offset_m"],
                        "criterion": r["id"],
                        **{
                            k: r[k]
                            for k in (
                                "statistic",
                                "value",
                                "lower",
                                "upper",
                                "verdict",
                                "reason",
                                "confidence",
                            )
                        },
                    }
                )
    return rows


def write_assessment(out_dir: Path, assessment: dict) -> Path:
    """``out_dir/assessment.csv`` (:func:`assessment_rows`) and ``out_dir/assessment.json``,
    each atomically; the JSON last (it is the mark that the assessment is complete)."""
    import pandas as pd

    table = pd.DataFrame(assessment_rows(assessment), columns=list(ROW_COLUMNS))
    write_atomic(Path(out_dir) / ROWS_FILE, lambda tmp: table.to_csv(tmp, index=False))
    text = json.dumps(assessment, indent=2, allow_nan=False) + "\n"
    return write_atomic(
        Path(out_dir) / ASSESSMENT_FILE, lambda tmp: Path(tmp).write_text(text, encoding="utf-8")
    )


def run_assessment(
    config: str | Path | ModelConfig,
    speeds: Sequence[float],
    out_dir: str | Path,
    overrides: Iterable[str] = (),
    limits: str | Path | None = None,
    scheduler=None,
    n_workers: int | None = None,
    progress: Callable[[int, int, dict], None] | None = None,
    retry_failed: bool = False,
    report: bool = True,
    plan: SweepPlan | None = None,
) -> dict:
    """Run an assessment (resuming one in ``out_dir``) and write its files; return it.

    Parameters as :func:`pantodyn.sweep.run_sweep`, and ``limits``: a limits TOML file (None:
    the built-in EN 50367 / TSI Energy file). ``plan``: one made by :func:`plan_assessment`
    with the same arguments (else it is made here).

    Raises
    ------
    ConfigError
        Before anything runs, for a bad option, limits file or config value.
    ConnectionError
        The scheduler cannot be reached.
    """
    t0 = time.perf_counter()
    table = load_limits(limits)
    label = "built-in en50367.toml" if limits is None else str(Path(limits).absolute())
    if plan is None:
        plan = plan_assessment(config, speeds, out_dir, overrides, retry_failed)
    run_plan(plan, scheduler=scheduler, n_workers=n_workers, progress=progress)
    assessment, results = assessment_of(plan, table, label, time.perf_counter() - t0)
    if report:
        from ..report import write_report

        write_report(plan.out_dir / REPORT_FILE, assessment, traces_of(results))
    assessment["summary"]["wall_s"] = time.perf_counter() - t0
    write_assessment(plan.out_dir, assessment)
    return assessment
