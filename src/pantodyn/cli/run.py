"""The simulation commands: ``run``, ``validate`` (EN 50318:2002) and ``check``.

``run`` and ``validate`` go through `_simulate`, which runs one pantograph passage with a
progress bar on stderr (none with ``--quiet`` or ``--json``); ``check`` makes every check a run
makes before the line is built, and builds nothing.
"""

from __future__ import annotations

import math
import sys

from rich.console import Console

from ..config import load_config
from .common import EXIT_FAILED, UserError, _console, _print_json, _stats_table


def _simulate(cfg, speed, args, label: str):
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    from ..simulation import resolve_run, simulate

    if args.quiet or args.json:
        return simulate(cfg, speed_kmh=speed, solver=args.solver, contact=args.contact)
    err = Console(stderr=True)
    # the solver the run will take ('auto' resolved, as simulate resolves it)
    solver = resolve_run(cfg, speed, args.solver, args.contact).simulation.solver
    if solver == "direct-imex" or (
        cfg.simulation.compiled and solver in ("direct-newmark", "modal-newmark")
    ):
        from ..solvers.compiled import jit
        from ..solvers.compiled.solver import cache_present

        if not cache_present() and jit.uncached is None:  # else jit's note says it all
            err.print(
                "note: the first run after an install compiles the time loop (numba), "
                "about 30-50 s (it depends on the machine), once; later runs load it"
            )
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.percentage:>3.0f}%"),
        TimeRemainingColumn(),
        console=err,
        transient=True,
    ) as bar:
        task = bar.add_task(label, total=100)
        last = [-1]

        def progress(done, total):
            pct = int(100 * done / total)
            if pct != last[0]:
                last[0] = pct
                bar.update(task, completed=pct)

        return simulate(
            cfg, speed_kmh=speed, solver=args.solver, contact=args.contact, progress=progress
        )


def cmd_run(args) -> int:
    from pathlib import Path

    from ..standards import STATISTIC_LABELS

    cfg = load_config(args.config, args.overrides)
    speed = args.speed if args.speed is not None else cfg.simulation.speed_kmh
    result = _simulate(cfg, speed, args, f"{cfg.meta.name} at {speed:g} km/h")
    out = Path(args.out)
    path = result.write_netcdf(out / "result.nc")
    plots = []
    if not args.no_plots:
        from ..plotting import plot_result

        plots = [str(p) for p in plot_result(result, out)]
    timings = result.solver_settings.get("timings_s", {})
    simulated = float(result.time[-1])
    wall = sum(timings.values())
    if args.json:
        _print_json(
            {
                "statistics": result.statistics,
                # every pantograph of the train, leading first (one: the statistics above)
                "pantographs": [
                    {"offset_m": p.offset_m, "statistics": p.statistics} for p in result.pantographs
                ],
                "result": str(path),
                "plots": plots,
                "counters": result.counters,
                "solver_settings": result.solver_settings,
            }
        )
        return 0
    con = _console()
    pans = result.pantographs
    rows = [
        [STATISTIC_LABELS[k][0], STATISTIC_LABELS[k][1], *(f"{p.statistics[k]:.2f}" for p in pans)]
        for k in result.statistics
    ]
    values = ["value"]
    if len(pans) > 1:  # one column per pantograph of the train, leading first
        values = [f"pantograph {j + 1} ({p.offset_m:g} m)" for j, p in enumerate(pans)]
    lo, hi = result.solver_settings["analysis_window_m"]
    con.print(
        _stats_table(
            f"{cfg.meta.name}, {speed:g} km/h, {result.solver_settings['solver']}, "
            f"{result.solver_settings['contact_law']} contact; 0-{cfg.analysis.cutoff_hz:g} Hz, "
            f"x = {lo:g}..{hi:g} m",
            ["statistic", "unit", *values],
            rows,
        )
    )
    c = result.counters
    con.print(
        f"{c['steps']} steps of {cfg.simulation.time_step:g} s; contact lost "
        f"{c['contact_losses']} times; up to {c['max_slack_droppers']} slack droppers; "
        f"wall {wall:.1f} s for {simulated:.2f} s simulated "
        f"(real-time factor {simulated / max(wall, 1e-9):.3f})"
    )
    con.print(f"wrote {path}" + (f" and {len(plots)} plots" if plots else ""))
    return 0


def cmd_validate(args) -> int:
    from pathlib import Path

    from ..standards import EN50318_2002, STATISTIC_LABELS, validation_cells

    cfg = load_config(args.config, args.overrides)
    try:
        speeds = [float(s) for s in args.speeds.split(",") if s.strip()]
    except ValueError:
        raise UserError(f"--speeds = {args.speeds!r}: give speeds in km/h like 250,300") from None
    bad = [s for s in speeds if not math.isfinite(s) or s != int(s) or int(s) not in EN50318_2002]
    if bad or not speeds:
        raise UserError(
            f"--speeds = {args.speeds!r}: allowed {', '.join(str(k) for k in EN50318_2002)} "
            "km/h, comma-separated (EN 50318:2002 gives ranges at these speeds only)"
        )
    by_speed = {}
    for speed in speeds:
        result = _simulate(cfg, speed, args, f"{cfg.meta.name} at {speed:g} km/h")
        by_speed[int(speed)] = result.statistics
        ran = result.solver_settings["solver"]
        if args.out:
            result.write_netcdf(Path(args.out) / f"result_{int(speed)}kmh.nc")
    cells = validation_cells(by_speed)
    passed = all(c["pass"] for c in cells)
    if args.json:
        _print_json(cells)
        return 0 if passed else EXIT_FAILED
    con = _console()
    rows = []
    for c in cells:
        label, unit = STATISTIC_LABELS[c["statistic"]]
        lo, hi = c["range"]
        seed = "" if c["seed"] is None else f"{c['seed']:.2f}"
        rows.append(
            [
                f"{label} [{unit}]",
                f"{c['speed_kmh']:g}",
                f"{lo:g} - {hi:g}",
                f"{c['value']:.2f}",
                "PASS" if c["pass"] else "FAIL",
                seed,
            ]
        )
    con.print(
        _stats_table(
            f"EN 50318:2002 check of {cfg.meta.name} ({ran})",
            ["statistic", "km/h", "range", "pantodyn", "", "seed Table 2"],
            rows,
        )
    )
    n_fail = sum(not c["pass"] for c in cells)
    con.print("all cells PASS" if passed else f"{n_fail} of {len(cells)} cells FAIL")
    return 0 if passed else EXIT_FAILED


def cmd_check(args) -> int:
    from ..simulation import resolve_run

    cfg = load_config(args.config, args.overrides)
    cfg = resolve_run(cfg, speed_kmh=args.speed, solver=args.solver, contact=args.contact)
    sim, line = cfg.simulation, cfg.line
    summary = {
        "config": cfg.meta.name,
        "ok": True,
        "speed_kmh": sim.speed_kmh,
        "solver": sim.solver,
        "contact_law": cfg.contact.law,
        "spans": line.spans,
        "length_m": float(sum(line.span_lengths)),
    }
    if args.json:
        _print_json(summary)
        return 0
    sys.stdout.write(
        f"ok: {cfg.meta.name} at {sim.speed_kmh:g} km/h, {sim.solver}, {cfg.contact.law} "
        f"contact, {line.spans} spans ({summary['length_m']:g} m): every check before the "
        "build passes (nothing was built)\n"
    )
    return 0
