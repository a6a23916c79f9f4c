"""The ``frame`` command: the pantograph linkage's head path and A/M.

Holds `_parse_theta` (the ``--theta`` angle or range) and `cmd_frame`.
"""

from __future__ import annotations

import math

from rich.table import Table

from ..config import load_config
from .common import UserError, _console, _print_json, _write_plot

#: the most angles one --theta range may ask for
MAX_ANGLES = 10_000


def _parse_theta(spec: str | None, default_deg: float) -> list[float]:
    """Rising angles [deg] from --theta: one value or start:stop:count (inclusive)."""
    if spec is None:
        return [default_deg]
    usage = (
        f"--theta = {spec!r}: give a rising angle in degrees (e.g. 45) or start:stop:count "
        f"(e.g. 10:50:41), angles in (0, 90), count 1..{MAX_ANGLES}"
    )
    parts = spec.split(":")
    try:
        if len(parts) == 1:
            values = [float(parts[0])]
        elif len(parts) == 3:
            count = int(parts[2])
            if not 1 <= count <= MAX_ANGLES:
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
    from ..pantograph.frame import (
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
        from ..plotting import plot_frame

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
