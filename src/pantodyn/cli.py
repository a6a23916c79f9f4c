"""Command-line interface: ``pantodyn presets | show | statics | modes``.

Every command that reads a model takes a preset name or a TOML path, ``--set a.b=value``
(repeatable) and ``--json``. Bad input gets one line per problem on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

from rich.console import Console
from rich.table import Table
from rich.text import Text

from . import __version__
from .config import ConfigError, load_config, preset_names, to_toml
from .config.loader import read_source

EXIT_BAD_INPUT = 2
EXIT_FAILED = 1
EXIT_INTERNAL = 3


class UserError(Exception):
    """A failure to report in one line (not a bug)."""


def _write_plot(path: str, draw) -> str:
    """Run ``draw()`` (which writes ``path``); a path that cannot be written is a user error."""
    try:
        return str(draw())
    except OSError as exc:
        raise UserError(f"--plot {path}: cannot write the figure: {exc}") from None


def _console() -> Console:
    # markup off: "[m]" in "x [m]" is a unit, not a style tag (rich would swallow it)
    return Console(highlight=False, soft_wrap=False, markup=False, width=max(100, Console().width))


def _add_model_args(p: argparse.ArgumentParser, json_flag: bool = True) -> None:
    p.add_argument("config", help="preset name (see 'pantodyn presets') or path to a TOML file")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override a config value (repeatable), e.g. --set line.spans=5",
    )
    if json_flag:
        p.add_argument("--json", action="store_true", help="print machine-readable JSON")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pantodyn",
        description="Pantograph-catenary dynamic interaction: catenary model, statics, modes.",
    )
    parser.add_argument("--version", action="version", version=f"pantodyn {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("presets", help="list the built-in models with their source")
    p.add_argument("--json", action="store_true", help="print machine-readable JSON")

    p = sub.add_parser("show", help="print the full resolved config as TOML (units in comments)")
    _add_model_args(p, json_flag=False)

    p = sub.add_parser("statics", help="dropper lengths and tensions, heights, messenger sag")
    _add_model_args(p)
    p.add_argument("--plot", metavar="FILE.png", help="draw both wires and the droppers")

    p = sub.add_parser("modes", help="natural frequencies of the line about its static state")
    _add_model_args(p)
    group = p.add_mutually_exclusive_group()
    group.add_argument(
        "--max-freq",
        type=float,
        metavar="HZ",
        help="all modes below this frequency [Hz] (default 20)",
    )
    group.add_argument("--n-modes", type=int, metavar="N", help="the lowest N modes")
    p.add_argument("--plot", metavar="FILE.png", help="draw the first mode shapes")
    p.add_argument(
        "--plot-count",
        type=int,
        default=4,
        metavar="N",
        help="how many mode shapes --plot draws (default 4)",
    )
    p = sub.add_parser("run", help="run a pantograph along the line; statistics, result.nc, plots")
    _add_model_args(p)
    _add_run_args(p)
    p.add_argument(
        "-o",
        "--out",
        default="out",
        metavar="DIR",
        help="folder for result.nc and the plots (default: out)",
    )
    p.add_argument("--no-plots", action="store_true", help="write result.nc only")

    p = sub.add_parser("validate", help="EN 50318:2002 check at 250 and 300 km/h (PASS/FAIL)")
    _add_model_args(p)
    _add_run_args(p, speed=False)
    p.add_argument(
        "--speeds",
        default="250,300",
        metavar="KMH,KMH",
        help="speeds to check, from the standard's table (default: 250,300)",
    )
    p.add_argument("-o", "--out", metavar="DIR", help="also write each run's result.nc here")

    p = sub.add_parser(
        "frame", help="pantograph frame: head path and friction transfer coefficient A/M"
    )
    _add_model_args(p)
    p.add_argument(
        "--theta",
        metavar="DEG|START:STOP:COUNT",
        help="rising angle(s) [deg]: one value or start:stop:count, e.g. 10:50:41 "
        "(default: pantograph.frame.rising_angle_deg)",
    )
    p.add_argument("--plot", metavar="FILE.png", help="draw A/M against the angle and the linkage")

    p = sub.add_parser("plot", help="redraw the figures from a results file")
    p.add_argument("result", help="a result.nc written by 'pantodyn run'")
    p.add_argument("-o", "--out", metavar="DIR", help="folder for the plots (default: beside it)")

    p = sub.add_parser(
        "sweep", help="run a grid of cases on Dask, resumably; results table and plots"
    )
    _add_model_args(p)
    p.add_argument(
        "--param",
        dest="params",
        action="append",
        required=True,
        metavar="KEY=SPEC",
        help="a swept value (repeatable): KEY a dotted config key (or speed_kmh), SPEC "
        "start:stop:count (inclusive) or a comma list, e.g. --param friction.mu=0.1:0.8:8",
    )
    p.add_argument(
        "--zip",
        action="store_true",
        help="take the lists side by side (equal lengths), not every combination",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on an existing Dask cluster, e.g. tcp://host:8786 (its workers must see DIR)",
    )
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help="processes of the local cluster (default: all cores)",
    )
    p.add_argument(
        "-o", "--out", default="sweep", metavar="DIR", help="folder of the sweep (default: sweep)"
    )
    p.add_argument(
        "--retry-failed",
        action="store_true",
        help="run again the cases that failed before (finished ones are always skipped)",
    )
    p.add_argument("--no-plots", action="store_true", help="write the tables only")
    _add_run_args(p, speed=False)

    p = sub.add_parser("study", help="a published study end to end, e.g. chen2017-friction")
    p.add_argument("name", help="the study: chen2017-friction (the seed's Section 5)")
    p.add_argument(
        "--config", default="chen2017", help="base model (preset or TOML; default: chen2017)"
    )
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="override a config value in every case (repeatable), e.g. --set line.spans=7",
    )
    p.add_argument("--mu", metavar="SPEC", help="mu sweep: start:stop:count or a list (0.1:0.8:8)")
    p.add_argument(
        "--theta", metavar="SPEC", help="rising-angle sweep [deg]: start:stop:count (10:50:9)"
    )
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask cluster")
    p.add_argument("--workers", type=int, metavar="N", help="local cluster size (all cores)")
    p.add_argument("-o", "--out", default="study", metavar="DIR", help="folder (default: study)")
    p.add_argument("--json", action="store_true", help="print the cases as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return parser


def _add_run_args(p: argparse.ArgumentParser, speed: bool = True) -> None:
    if speed:
        p.add_argument(
            "--speed",
            type=float,
            metavar="KMH",
            help="running speed [km/h] (default: simulation.speed_kmh)",
        )
    p.add_argument(
        "--solver",
        choices=["direct-newmark", "modal-rk4", "modal-newmark"],
        help="time integrator (default: simulation.solver)",
    )
    p.add_argument(
        "--contact", choices=["compatibility", "penalty"], help="contact law (default: contact.law)"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _print_json(data) -> None:
    sys.stdout.write(json.dumps(data, indent=2) + "\n")


def cmd_presets(args) -> int:
    rows = []
    for name in preset_names():
        data, _ = read_source(name)
        meta = data.get("meta", {})
        rows.append(
            {
                "name": name,
                "description": meta.get("description", ""),
                "source": meta.get("source", ""),
            }
        )
    if args.json:
        _print_json(rows)
        return 0
    table = Table(title="pantodyn presets", show_lines=True)
    for col in ("name", "description", "source"):
        table.add_column(col, overflow="fold")
    for r in rows:
        table.add_row(r["name"], r["description"], r["source"])
    _console().print(table)
    return 0


def cmd_show(args) -> int:
    cfg = load_config(args.config, args.overrides)
    sys.stdout.write(to_toml(cfg))
    return 0


def _build(args):
    from .fem import build_catenary

    cfg = load_config(args.config, args.overrides)
    t0 = time.perf_counter()
    cat = build_catenary(cfg)
    return cfg, cat, time.perf_counter() - t0


def cmd_statics(args) -> int:
    from .summary import statics_summary

    cfg, cat, elapsed = _build(args)
    summary = statics_summary(cat)
    summary["config"] = cfg.meta.name
    summary["time_s"] = elapsed
    if args.plot:
        from .plotting import plot_statics

        summary["plot"] = _write_plot(
            args.plot, lambda: plot_statics(cat, args.plot, title=f"{cfg.meta.name}: statics")
        )
    if args.json:
        _print_json(summary)
        return 0
    con = _console()
    m = summary["model"]
    con.print(
        Text.assemble(
            (cfg.meta.name, "bold"),
            f": {m['n_spans']} spans, {m['length_m']:.1f} m, "
            f"{m['n_droppers']} droppers, {m['n_dof']} DOFs ({m['n_free_dof']} free); "
            f"z up from the contact wire's design height at the supports",
        )
    )
    t = Table(title="Droppers", header_style="bold")
    for col in (
        "#",
        "span",
        "x [m]",
        "length to cut [m]",
        "length [m]",
        "tension [N]",
        "contact wire z [mm]",
        "design z [mm]",
    ):
        t.add_column(col, justify="right")
    for d in summary["droppers"]:
        t.add_row(
            str(d["index"]),
            str(d["span"] + 1),
            f"{d['x_m']:.3f}",
            f"{d['unstretched_length_m']:.4f}",
            f"{d['length_m']:.4f}",
            f"{d['tension_n']:.2f}",
            f"{1e3 * d['contact_wire_z_m']:.2f}",
            f"{1e3 * d['design_z_m']:.2f}",
        )
    con.print(t)
    t = Table(title="Supports (masts)", header_style="bold")
    for col in (
        "#",
        "x [m]",
        "contact wire z [mm]",
        "messenger z [m]",
        "support force [N]",
        "steady-arm force [N]",
    ):
        t.add_column(col, justify="right")
    for s in summary["supports"]:
        t.add_row(
            str(s["index"]),
            f"{s['x_m']:.2f}",
            f"{1e3 * s['contact_wire_z_m']:.2f}",
            f"{s['messenger_z_m']:.4f}",
            f"{s['support_force_n']:.1f}",
            f"{s['steady_arm_force_n']:.1f}",
        )
    con.print(t)
    sags = summary["messenger_sag"]
    con.print(
        "Messenger sag per span [m]: " + ", ".join(f"{s['messenger_sag_m']:.4f}" for s in sags)
    )
    con.print(
        f"Largest contact-wire height error (check solve vs design): "
        f"{summary['max_height_error_m']:.3e} m; relative residual {summary['residual']:.2e} "
        f"after {summary['iterations']} Newton iteration(s); built in {elapsed:.2f} s"
    )
    if args.plot:
        con.print(f"plot written to {summary['plot']}")
    return 0


def cmd_modes(args) -> int:
    from .fem.modes import compute_modes
    from .summary import modes_summary

    # check the options before the (slow) build
    if args.n_modes is not None and args.n_modes < 1:
        raise UserError(f"--n-modes = {args.n_modes}: must be >= 1")
    if args.max_freq is not None and not (math.isfinite(args.max_freq) and args.max_freq > 0):
        raise UserError(f"--max-freq = {args.max_freq}: must be a finite number > 0 Hz")
    if args.plot and args.plot_count < 1:
        raise UserError(f"--plot-count = {args.plot_count}: must be >= 1")
    cfg, cat, _ = _build(args)
    max_freq = None if args.n_modes is not None else (args.max_freq or 20.0)
    t0 = time.perf_counter()
    try:
        modes = compute_modes(cat, n_modes=args.n_modes, max_freq=max_freq)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    elapsed = time.perf_counter() - t0
    summary = modes_summary(cat, modes)
    summary["config"] = cfg.meta.name
    summary["max_freq_hz"] = max_freq
    summary["time_s"] = elapsed
    if args.plot:
        from .plotting import plot_modes

        if modes.n_modes == 0:
            raise UserError(f"--plot: no modes below {max_freq:g} Hz to draw")
        summary["plot"] = _write_plot(
            args.plot,
            lambda: plot_modes(
                cat,
                modes,
                args.plot,
                count=args.plot_count,
                title=f"{cfg.meta.name}: first mode shapes",
            ),
        )
    if args.json:
        _print_json(summary)
        return 0
    con = _console()
    what = f"below {max_freq:g} Hz" if max_freq else f"lowest {modes.n_modes}"
    con.print(
        Text.assemble(
            (cfg.meta.name, "bold"),
            f": {modes.n_modes} modes {what} ({summary['n_free_dof']} free DOFs, {elapsed:.2f} s)",
        )
    )
    t = Table(header_style="bold")
    cols = 6
    for _ in range(cols):
        t.add_column("mode", justify="right")
        t.add_column("f [Hz]", justify="right")
    f = modes.frequencies_hz
    for r in range(0, len(f), cols):
        row = []
        for k in range(r, min(r + cols, len(f))):
            row += [str(k + 1), f"{f[k]:.4f}"]
        row += [""] * (2 * cols - len(row))
        t.add_row(*row)
    con.print(t)
    if args.plot:
        con.print(f"plot written to {summary['plot']}")
    return 0


def _simulate(cfg, speed, args, label: str):
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    from .simulation import simulate

    if args.quiet or args.json:
        return simulate(cfg, speed_kmh=speed, solver=args.solver, contact=args.contact)
    err = Console(stderr=True)
    solver = args.solver or cfg.simulation.solver
    if cfg.simulation.compiled and solver in ("direct-newmark", "modal-newmark"):
        from .solvers.fastmodal import cache_present

        if not cache_present():
            err.print(
                "note: the first run after an install compiles the time loop (numba), "
                "about 2-3 minutes, once; later runs load it"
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


def _stats_table(title: str, columns: list[str], rows: list[list[str]]) -> Table:
    t = Table(title=title, header_style="bold")
    for i, col in enumerate(columns):
        t.add_column(col, justify="left" if i == 0 else "right")
    for r in rows:
        t.add_row(*r)
    return t


def cmd_run(args) -> int:
    from pathlib import Path

    from .standards import STATISTIC_LABELS

    cfg = load_config(args.config, args.overrides)
    speed = args.speed if args.speed is not None else cfg.simulation.speed_kmh
    result = _simulate(cfg, speed, args, f"{cfg.meta.name} at {speed:g} km/h")
    out = Path(args.out)
    path = result.write_netcdf(out / "result.nc")
    plots = []
    if not args.no_plots:
        from .plotting import plot_result

        plots = [str(p) for p in plot_result(result, out)]
    timings = result.solver_settings.get("timings_s", {})
    simulated = float(result.time[-1])
    wall = sum(timings.values())
    if args.json:
        _print_json(
            {
                "statistics": result.statistics,
                "result": str(path),
                "plots": plots,
                "counters": result.counters,
                "solver_settings": result.solver_settings,
            }
        )
        return 0
    con = _console()
    rows = [
        [STATISTIC_LABELS[k][0], STATISTIC_LABELS[k][1], f"{v:.2f}"]
        for k, v in result.statistics.items()
    ]
    lo, hi = result.solver_settings["analysis_window_m"]
    con.print(
        _stats_table(
            f"{cfg.meta.name}, {speed:g} km/h, {result.solver_settings['solver']}, "
            f"{result.solver_settings['contact_law']} contact; 0-{cfg.analysis.cutoff_hz:g} Hz, "
            f"x = {lo:g}..{hi:g} m",
            ["statistic", "unit", "value"],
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

    from .standards import EN50318_2002, STATISTIC_LABELS, validation_cells

    cfg = load_config(args.config, args.overrides)
    try:
        speeds = [float(s) for s in args.speeds.split(",") if s.strip()]
    except ValueError:
        raise UserError(f"--speeds = {args.speeds!r}: give speeds in km/h like 250,300") from None
    bad = [s for s in speeds if int(s) not in EN50318_2002 or s != int(s)]
    if bad or not speeds:
        raise UserError(
            f"--speeds = {args.speeds!r}: EN 50318:2002 gives ranges at "
            f"{', '.join(str(k) for k in EN50318_2002)} km/h only"
        )
    by_speed = {}
    for speed in speeds:
        result = _simulate(cfg, speed, args, f"{cfg.meta.name} at {speed:g} km/h")
        by_speed[int(speed)] = result.statistics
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
            f"EN 50318:2002 check of {cfg.meta.name} ({args.solver or cfg.simulation.solver})",
            ["statistic", "km/h", "range", "pantodyn", "", "seed Table 2"],
            rows,
        )
    )
    n_fail = sum(not c["pass"] for c in cells)
    con.print("all cells PASS" if passed else f"{n_fail} of {len(cells)} cells FAIL")
    return 0 if passed else EXIT_FAILED


def _parse_theta(spec: str | None, default_deg: float) -> list[float]:
    """Rising angles [deg] from --theta: one value or start:stop:count (inclusive)."""
    if spec is None:
        return [default_deg]
    usage = (
        f"--theta = {spec!r}: give a rising angle in degrees (e.g. 45) or start:stop:count "
        "(e.g. 10:50:41), angles in (0, 90)"
    )
    parts = spec.split(":")
    try:
        if len(parts) == 1:
            values = [float(parts[0])]
        elif len(parts) == 3:
            count = int(parts[2])
            if count < 1:
                raise ValueError
            start, stop = float(parts[0]), float(parts[1])
            values = [start + (stop - start) * k / max(count - 1, 1) for k in range(count)]
        else:
            raise ValueError
    except ValueError:
        raise UserError(usage) from None
    if not all(math.isfinite(v) and 0.0 < v < 90.0 for v in values):
        raise UserError(usage)
    return values


def cmd_frame(args) -> int:
    from .pantograph.frame import (
        friction_vertical_factor,
        head_position,
        pantograph_frame,
        transfer_coefficient,
        transfer_coefficient_virtual_work,
    )

    cfg = load_config(args.config, args.overrides)
    section = cfg.pantograph.frame
    frame = pantograph_frame(section)
    thetas = _parse_theta(args.theta, section.rising_angle_deg)
    rows = []
    for deg in thetas:
        theta = math.radians(deg)
        try:
            x, z = head_position(frame, theta)
            rows.append(
                {
                    "theta_deg": deg,
                    "head_z_m": z,
                    "head_x_m": x,
                    "transfer_coefficient_equilibrium": transfer_coefficient(frame, theta),
                    "transfer_coefficient_virtual_work": transfer_coefficient_virtual_work(
                        frame, theta
                    ),
                }
            )
        except ValueError as exc:  # FrameAssemblyError, or a head that does not rise there
            raise UserError(f"--theta {deg:g}: {exc}") from None
    plot = None
    if args.plot:
        from .plotting import plot_frame

        plot = _write_plot(
            args.plot,
            lambda: plot_frame(
                frame,
                [math.radians(d) for d in thetas],
                math.radians(section.rising_angle_deg),
                args.plot,
                title=f"{cfg.meta.name}: pantograph frame",
            ),
        )
    if args.json:
        _print_json(rows)
        return 0
    con = _console()
    t = Table(
        title=f"{cfg.meta.name}: pantograph frame",
        caption="head from the lower arm's hinge: x toward the knuckle, z up",
        header_style="bold",
    )
    for col in ("θ [deg]", "head z [m]", "head x [m]", "A/M equilibrium", "A/M virtual work"):
        t.add_column(col, justify="right")
    for r in rows:
        t.add_row(
            f"{r['theta_deg']:g}",
            f"{r['head_z_m']:.4f}",
            f"{r['head_x_m']:.4f}",
            f"{r['transfer_coefficient_equilibrium']:+.5f}",
            f"{r['transfer_coefficient_virtual_work']:+.5f}",
        )
    con.print(t)
    fr = cfg.friction
    if fr.transfer_coefficient is not None:
        used = f"A/M = {fr.transfer_coefficient:g} (given: friction.transfer_coefficient)"
    else:
        theta0 = math.radians(section.rising_angle_deg)
        used = (
            f"A/M = {transfer_coefficient(frame, theta0):+.5f} (the frame at "
            f"{section.rising_angle_deg:g} deg)"
        )
    con.print(f"friction: mu = {fr.mu:g}, {fr.direction}, {used}")
    con.print(
        f"strip friction acts on the head as c * F_pw, c = {friction_vertical_factor(cfg):+.5f} "
        "(z up)"
    )
    if plot:
        con.print(f"plot written to {plot}")
    return 0


def cmd_plot(args) -> int:
    from pathlib import Path

    from .plotting import plot_result
    from .results import load_result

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

    from .standards import STATISTIC_LABELS
    from .sweep import TABLE_CSV, TABLE_PARQUET, parse_param, plan_sweep, short_names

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
            table = plan.run(scheduler=args.scheduler, n_workers=args.workers, progress=progress)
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
    from .studies import FRICTION_CASES, get_study
    from .sweep import parse_param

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


COMMANDS = {
    "study": cmd_study,
    "presets": cmd_presets,
    "show": cmd_show,
    "statics": cmd_statics,
    "modes": cmd_modes,
    "run": cmd_run,
    "validate": cmd_validate,
    "plot": cmd_plot,
    "frame": cmd_frame,
    "sweep": cmd_sweep,
}


def main(argv: list[str] | None = None) -> int:
    from .fem.statics import StaticsError
    from .solvers.base import SimulationError

    args = build_parser().parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except ConfigError as exc:
        sys.stderr.write(f"{exc}\n")
        return EXIT_BAD_INPUT
    except UserError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return EXIT_BAD_INPUT
    except (StaticsError, SimulationError) as exc:
        sys.stderr.write(f"error: {exc}\n")
        return EXIT_FAILED
    except BrokenPipeError:  # e.g. piped into head
        return 0
    except Exception as exc:  # a bug: say so in one line; the traceback on request
        if os.environ.get("PANTODYN_DEBUG"):
            raise
        sys.stderr.write(
            f"internal error: {type(exc).__name__}: {exc} "
            "(set PANTODYN_DEBUG=1 for the traceback, and please report it)\n"
        )
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
