"""The model commands: ``presets``, ``show``, ``statics`` and ``modes``.

They read a preset or a TOML file (with ``--set``) and print the model, its static
state or its natural frequencies; `_build` is the catenary build that ``statics`` and
``modes`` share.
"""

from __future__ import annotations

import math
import sys
import time

from rich.table import Table
from rich.text import Text

from ..config import load_config, preset_names, to_toml
from ..config.loader import read_source
from .common import UserError, _console, _print_json, _write_plot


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
    from ..fem import build_catenary

    cfg = load_config(args.config, args.overrides)
    t0 = time.perf_counter()
    cat = build_catenary(cfg)
    return cfg, cat, time.perf_counter() - t0


def cmd_statics(args) -> int:
    from ..summary import statics_summary

    cfg, cat, elapsed = _build(args)
    summary = statics_summary(cat)
    summary["config"] = cfg.meta.name
    summary["time_s"] = elapsed
    if args.plot:
        from ..plotting import plot_statics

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
    from ..fem.modes import compute_modes
    from ..summary import modes_summary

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
        from ..plotting import plot_modes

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
