"""The grid commands: ``sweep`` (a parameter grid on Dask) and ``study``.

Holds `_sweep_progress` (the cases-done bar on stderr), `cmd_sweep` and `cmd_study`
(a published study end to end).
"""

from __future__ import annotations

import json
import sys

from rich.console import Console

from ..config import ConfigError
from .common import EXIT_FAILED, UserError, _console, _print_json, _stats_table


def _sweep_progress(args, total: int):
    """A rich bar of cases done on stderr (None with --quiet or --json), and its callback."""
    from contextlib import nullcontext

    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    if args.quiet or args.json or total == 0:
        return nullcontext(), None
    bar = Progress(
        TextColumn("cases"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[failed]}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=True,
    )
    task = bar.add_task("sweep", total=total, failed="")
    failed = [0]

    def progress(done, _total, record):
        failed[0] += record["status"] != "ok"
        bar.update(task, completed=done, failed=f"{failed[0]} failed" if failed[0] else "")

    return bar, progress


def cmd_sweep(args) -> int:
    from pathlib import Path

    from ..standards import STATISTIC_LABELS
    from ..sweep import TABLE_CSV, TABLE_PARQUET, parse_param, plan_sweep, short_names
    from ..sweep.run import run_plan

    if args.workers is not None and args.workers < 1:
        raise UserError(f"--workers = {args.workers}: must be >= 1")
    if args.workers is not None and args.scheduler:
        raise UserError("--workers: sizes the local cluster; --scheduler's cluster has its own")
    params: dict[str, list] = {}
    for text in args.params:
        key, values = parse_param(text)
        if key in params:
            raise UserError(f"--param {key}: given twice")
        params[key] = values
    overrides = list(args.overrides)
    if args.solver:
        overrides.append(f'simulation.solver="{args.solver}"')
    if args.contact:
        overrides.append(f'contact.law="{args.contact}"')
    plan = plan_sweep(
        args.config,
        params,
        args.out,
        zip=args.zip,
        overrides=overrides,
        retry_failed=args.retry_failed,
    )
    con = _console()
    n_cases, n_run = len(plan.cases), len(plan.to_run)
    if not args.json:
        shape = (" = " if args.zip else " x ").join(f"{len(v)} {k}" for k, v in params.items())
        con.print(f"sweep of {plan.label}: {n_cases} cases ({shape}) in {plan.out_dir}")
        if plan.n_skipped:
            n_old_failed = sum(r["status"] != "ok" for r in plan.records.values())
            con.print(
                f"skipped {plan.n_skipped} cases finished earlier"
                + (
                    f" ({n_old_failed} of them failed: --retry-failed runs those again)"
                    if n_old_failed
                    else ""
                )
                + f"; {n_run} to run"
            )
    bar, progress = _sweep_progress(args, n_run)
    try:
        with bar:
            table = run_plan(
                plan, scheduler=args.scheduler, n_workers=args.workers, progress=progress
            )
    except ConnectionError as exc:
        raise UserError(f"--scheduler: {exc}") from None
    except KeyboardInterrupt:
        sys.stderr.write(
            f"interrupted: {len(plan.records)} of {n_cases} cases are finished and saved; "
            "run the same command again to resume\n"
        )
        return 130
    plots = [] if args.no_plots else [str(p) for p in plan.plot(table)]
    n_failed = int((table["status"] != "ok").sum())
    n_ok = len(table) - n_failed
    if args.json:
        rows = json.loads(table.to_json(orient="records", double_precision=15))  # NaN: null
        _print_json(
            {
                "out": str(plan.out_dir),
                "n_cases": n_cases,
                "n_ok": n_ok,
                "n_failed": n_failed,
                "n_skipped": plan.n_skipped,
                "results": rows,
                "plots": plots,
            }
        )
        return EXIT_FAILED if n_failed else 0
    shown = 40
    stats = [k for k in STATISTIC_LABELS if k in table.columns]
    names = {"uplift_max_mm": "uplift", "loss_pct": "loss"}
    columns = [*short_names(params).values(), "status", *(names.get(k, k) for k in stats)]
    rows = []
    for _, row in table.head(shown).iterrows():
        values = ["-" if row["status"] != "ok" else f"{row[k]:.2f}" for k in stats]
        rows.append([*(str(row[k]) for k in params), row["status"], *values])
    # a row per case is wider than the other commands' tables: do not squeeze it below 120
    wide = Console(highlight=False, soft_wrap=False, markup=False, width=max(120, con.width))
    wide.print(
        _stats_table(f"sweep of {plan.label}: forces [N], uplift [mm], loss [%]", columns, rows)
    )
    if len(table) > shown:
        con.print(f"... {len(table) - shown} more rows in {TABLE_CSV}")
    for _, row in table[table["status"] != "ok"].iterrows():
        con.print(f"failed: {row['case_id']}: {row['error']}")
    con.print(
        f"{n_cases} cases: {n_ok} ok, {n_failed} failed ({n_run} run now, "
        f"{plan.n_skipped} skipped); wrote {plan.out_dir / TABLE_CSV}, {TABLE_PARQUET}"
        + (f" and {len(plots)} plots in {Path(plots[0]).parent}" if plots else "")
    )
    return EXIT_FAILED if n_failed else 0


def cmd_study(args) -> int:
    from ..studies import FRICTION_CASES, get_study
    from ..sweep import parse_param

    run = get_study(args.name)
    if args.workers is not None and args.workers < 1:
        raise UserError(f"--workers = {args.workers}: must be >= 1")
    kwargs = {}
    for flag, key, name in (
        ("mu", "friction.mu", "mu_values"),
        ("theta", "pantograph.frame.rising_angle_deg", "theta_values"),
    ):
        spec = getattr(args, flag)
        if spec is not None:
            try:
                _, values = parse_param(f"{key}={spec}")
                kwargs[name] = [float(v) for v in values]
            except (ConfigError, TypeError, ValueError) as exc:
                text = str(exc).split(": ", 1)[-1]
                raise UserError(
                    f"--{flag} {spec}: give start:stop:count or a comma list of numbers ({text})"
                ) from None
    err = Console(stderr=True)
    quiet = args.quiet or args.json

    def progress(part, done, total):
        if not quiet:
            err.print(f"  {part}: {done}/{total} cases done", highlight=False)

    try:
        study = run(
            args.out,
            config=args.config,
            overrides=args.overrides,
            scheduler=args.scheduler,
            n_workers=args.workers,
            progress=progress,
            **kwargs,
        )
    except ConnectionError as exc:
        raise UserError(f"--scheduler: {exc}") from None
    except KeyboardInterrupt:
        sys.stderr.write("interrupted: finished cases are saved; run again to resume\n")
        return 130
    cases = study["cases"]
    if args.json:
        _print_json({"cases": cases})
    else:
        from pathlib import Path

        _console().print((Path(args.out) / "tables.md").read_text(), highlight=False)
        _console().print(f"wrote {args.out}/study.json, tables.md and the figures")
    failed = [c for c in FRICTION_CASES if cases.get(c, {}).get("status") != "ok"]
    failed += [
        r["case_id"]
        for part in study["parts"].values()
        for r in part
        if r.get("status") != "ok" and r.get("case_id") not in failed
    ]
    return EXIT_FAILED if failed else 0
