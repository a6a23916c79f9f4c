r"""A frame of the kind the seed's friction results imply: a search of the stand-in's family.

The seed's Table 5 (theta = 45 deg, mu = 0.3) implies, through the mean contact force's
1/(1 - c) law, A/M(45 deg) = +0.14 (from its 'opening' case) and +0.10 (from 'closing') in our
convention, and its Fig. 14 text (mean and sigma rise slightly over 10-25 deg and fall over
25-50 deg, read as 'opening' = knuckle-trailing, c = +mu A/M) an A/M(theta) with its maximum
near 25 deg (docs/friction.md). No published geometry of a real high-speed single-arm frame was
found, so this script searches the four-bar family of ``pantograph.frame``
(:mod:`pantodyn.linkage`) for a frame with that A/M(theta): a documented stand-in, not a real
pantograph.

Unknowns (the Frame config keys) and their bounds::

    lower_arm, upper_arm        1.4 .. 2.2 m
    knuckle_lever               0.2 .. 0.6 m
    knuckle_lever_angle_deg     -90 .. 90 deg (the config's range)
    link_base_x, link_base_z    -0.8 .. 0.8 m, and |P| <= 0.8 m (within 0.8 m of the hinge)
    link_length                 1.0 .. 2.6 m

Constraints (each violation adds a penalty of 100 per unit of violation, in m or deg; a frame
that does not assemble at some angle of 5..60 deg gets 1000 + 10 per such angle):

- it assembles, with the head rising with theta, at every theta = 5:60:1 deg;
- head height above the base hinge z_H(20 deg) in 1.2 .. 1.8 m and z_H(45 deg) in 2.2 .. 2.9 m
  (a roof pantograph's working range, the stand-in's 1.45 and 2.54 m within it);
- the head path over theta = 10..50 deg stays within 0.3 m of a vertical line
  (max x_H - min x_H <= 0.3 m) and within 1.0 m of the hinge horizontally (over the base);
- the shape of the seed's Fig. 14 text: A/M does not fall from one grid angle to the next over
  10..25 deg and does not rise over 25..50 deg (penalty 1000 per unit of A/M against it).

Objective (minimised, on A/M at theta = 10:50:1 deg, the virtual-work form dx_H/dz_H, which
equals the equilibrium form to round-off, tests/verification/test_frame_transfer.py)::

    J = ((A/M(45) - 0.12) / 0.02)^2 + ((theta_peak - 25) / 2.5)^2 + penalties

theta_peak the angle of the largest A/M on the grid (refined by a parabola through the grid's
three best points). The targets are the middles of the implied bands, A/M(45) in 0.10 .. 0.14
(the two values from Table 5) and theta_peak in 22.5 .. 27.5 deg; J <= 2 (without penalties)
puts both inside their bands. scipy.optimize.differential_evolution with a fixed seed, so the
result is deterministic. The geometry is then rounded to the millimetre (0.1 deg for the lever
angle) and A/M is computed again, by the upper arm's equilibrium
(pantodyn.pantograph.frame.transfer_coefficient), for the table.

Prints the geometry and the A/M table at theta = 10:50:5 deg, writes docs/data/implied_frame.json.
Usage::

    python examples/implied_frame.py [--out docs/data/implied_frame.json] [--workers N]
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
from scipy.optimize import differential_evolution

from pantodyn.linkage import (
    FrameAssemblyError,
    PantographFrame,
    head_position,
    head_velocity,
    working_position_problem,
)
from pantodyn.pantograph.frame import transfer_coefficient

SEED = 20170814
KEYS = (
    "lower_arm",
    "upper_arm",
    "knuckle_lever",
    "knuckle_lever_angle_deg",
    "link_base_x",
    "link_base_z",
    "link_length",
)
BOUNDS = [(1.4, 2.2), (1.4, 2.2), (0.2, 0.6), (-90.0, 90.0), (-0.8, 0.8), (-0.8, 0.8), (1.0, 2.6)]
PIVOT_RADIUS = 0.8  # [m] link pivot within this distance of the lower arm's hinge
TARGET_AM45, TOL_AM45 = 0.12, 0.02  # [-] the implied band 0.10 .. 0.14
TARGET_PEAK, TOL_PEAK = 25.0, 2.5  # [deg] the implied band 22.5 .. 27.5 deg
ASSEMBLY_DEG = np.arange(5.0, 60.0 + 1e-9, 1.0)
GRID_DEG = np.arange(10.0, 50.0 + 1e-9, 1.0)
HEAD_Z = {20.0: (1.2, 1.8), 45.0: (2.2, 2.9)}  # [m] head height above the base hinge
PATH_WIDTH = 0.3  # [m] max x_H - min x_H over 10..50 deg
PATH_REACH = 1.0  # [m] |x_H| over 10..50 deg
POPSIZE, MAXITER = 15, 200
TABLE_DEG = np.arange(10.0, 50.0 + 1e-9, 5.0)


def frame_of(x) -> PantographFrame:
    """The linkage of a parameter vector in the order of KEYS (lever angle in degrees)."""
    values = dict(zip(KEYS, (float(v) for v in x), strict=True))
    values["knuckle_lever_angle"] = math.radians(values.pop("knuckle_lever_angle_deg"))
    return PantographFrame(**values)


def am_curve(frame: PantographFrame, degrees) -> np.ndarray:
    """A/M [-] by virtual work at each angle [deg] (dx_H/dz_H)."""
    out = []
    for deg in degrees:
        dx, dz = head_velocity(frame, math.radians(deg))
        out.append(dx / dz)
    return np.array(out)


def peak_deg(degrees: np.ndarray, am: np.ndarray) -> float:
    """Angle [deg] of the largest A/M on the grid, refined by a parabola through three points."""
    i = int(np.argmax(am))
    if 0 < i < len(am) - 1:
        y0, y1, y2 = am[i - 1], am[i], am[i + 1]
        denom = y0 - 2.0 * y1 + y2
        step = degrees[1] - degrees[0]
        if denom < 0.0:
            return float(degrees[i] + 0.5 * step * (y0 - y2) / denom)
    return float(degrees[i])


def penalties(x) -> float:
    """Sum of the constraint violations' penalties (0 for an admissible frame)."""
    pivot = math.hypot(x[4], x[5])
    total = 100.0 * max(0.0, pivot - PIVOT_RADIUS)
    frame = frame_of(x)
    bad = sum(working_position_problem(frame, math.radians(d)) is not None for d in ASSEMBLY_DEG)
    if bad:
        return 1000.0 + 10.0 * bad + total
    for deg, (lo, hi) in HEAD_Z.items():
        z = head_position(frame, math.radians(deg))[1]
        total += 100.0 * (max(0.0, lo - z) + max(0.0, z - hi))
    xs = np.array([head_position(frame, math.radians(d))[0] for d in GRID_DEG])
    total += 100.0 * max(0.0, xs.max() - xs.min() - PATH_WIDTH)
    total += 100.0 * max(0.0, np.abs(xs).max() - PATH_REACH)
    am = am_curve(frame, GRID_DEG)
    step = np.diff(am)
    rising = GRID_DEG[1:] <= TARGET_PEAK
    total += 1000.0 * (np.maximum(0.0, -step[rising]).sum() + np.maximum(0.0, step[~rising]).sum())
    return total


def shape_terms(frame: PantographFrame) -> tuple[float, float]:
    """(A/M(45 deg), theta_peak [deg]) of a frame that assembles over the grid."""
    am = am_curve(frame, GRID_DEG)
    am45 = float(am[np.argmin(np.abs(GRID_DEG - 45.0))])
    return am45, peak_deg(GRID_DEG, am)


def objective(x) -> float:
    """J of the module docstring."""
    pen = penalties(x)
    if pen >= 1000.0:
        return pen
    try:
        am45, peak = shape_terms(frame_of(x))
    except (FrameAssemblyError, ZeroDivisionError):
        return 2000.0
    return ((am45 - TARGET_AM45) / TOL_AM45) ** 2 + ((peak - TARGET_PEAK) / TOL_PEAK) ** 2 + pen


def rounded(x) -> list[float]:
    """Lengths to the millimetre, the lever angle to 0.1 deg."""
    return [
        round(float(v), 1) if k.endswith("_deg") else round(float(v), 3)
        for k, v in zip(KEYS, x, strict=True)
    ]


def table(frame: PantographFrame, degrees) -> list[dict]:
    """A/M by the upper arm's equilibrium, with the head position, at each angle [deg]."""
    rows = []
    for deg in degrees:
        xh, zh = head_position(frame, math.radians(deg))
        am = transfer_coefficient(frame, math.radians(deg))
        rows.append(
            {
                "theta_deg": float(deg),
                "head_x_m": xh,
                "head_z_m": zh,
                "A_over_M": am,
                "c_knuckle_trailing_mu0.3": 0.3 * am,
            }
        )
    return rows


def assembly_range_deg(frame: PantographFrame) -> tuple[float, float]:
    """The interval of theta [deg] around 45 deg where the frame works (to 0.01 deg)."""
    ok = [
        working_position_problem(frame, math.radians(d)) is None
        for d in np.arange(0.01, 90.0, 0.01)
    ]
    degs = np.arange(0.01, 90.0, 0.01)
    i = int(np.argmin(np.abs(degs - 45.0)))
    lo = i
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    hi = i
    while hi < len(ok) - 1 and ok[hi + 1]:
        hi += 1
    return float(degs[lo]), float(degs[hi])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/data/implied_frame.json")
    ap.add_argument("--workers", type=int, default=1, help="processes (the result is the same)")
    args = ap.parse_args()
    res = differential_evolution(
        objective,
        BOUNDS,
        seed=SEED,
        popsize=POPSIZE,
        maxiter=MAXITER,
        tol=1e-8,
        polish=True,
        init="sobol",
        updating="deferred",  # the same result for any number of workers
        workers=args.workers,
    )
    x = rounded(res.x)
    frame = frame_of(x)
    pen = penalties(x)
    am45, peak = shape_terms(frame)
    j = objective(x)
    rows = table(frame, TABLE_DEG)
    fine = am_curve(frame, GRID_DEG)
    lo, hi = assembly_range_deg(frame)
    xs = [head_position(frame, math.radians(d))[0] for d in GRID_DEG]
    print(f"differential_evolution: J = {res.fun:.4g} ({res.nfev} evaluations, {res.message})")
    print("geometry (rounded):")
    for k, v in zip(KEYS, x, strict=True):
        print(f"  {k} = {v:g}")
    print(
        f"after rounding: J = {j:.4g}, penalties = {pen:.3g}, A/M(45) = {am45:+.4f}, "
        f"peak at {peak:.2f} deg (A/M = {fine.max():+.4f}); assembles {lo:.2f}..{hi:.2f} deg; "
        f"head x over 10-50 deg {min(xs):+.3f}..{max(xs):+.3f} m"
    )
    print("| θ [deg] | head z [m] | head x [m] | A/M | c at μ = 0.3, knuckle-trailing |")
    print("| ---: | ---: | ---: | ---: | ---: |")
    for r in rows:
        print(
            f"| {r['theta_deg']:g} | {r['head_z_m']:.3f} | {r['head_x_m']:+.3f} | "
            f"{r['A_over_M']:+.4f} | {r['c_knuckle_trailing_mu0.3']:+.4f} |"
        )
    out = {
        "script": "examples/implied_frame.py",
        "objective": (
            "J = ((A/M(45 deg) - 0.12)/0.02)^2 + ((theta_peak - 25 deg)/2.5 deg)^2 + penalties; "
            "A/M by virtual work on theta = 10:50:1 deg; constraints and bounds in the "
            "script's docstring"
        ),
        "optimizer": {
            "method": "scipy.optimize.differential_evolution",
            "seed": SEED,
            "popsize": POPSIZE,
            "maxiter": MAXITER,
            "updating": "deferred",
            "init": "sobol",
            "polish": True,
            "J_unrounded": float(res.fun),
            "nfev": int(res.nfev),
            "message": str(res.message),
        },
        "bounds": dict(zip(KEYS, BOUNDS, strict=True)),
        "geometry": dict(zip(KEYS, x, strict=True)),
        "J_rounded": j,
        "penalties_rounded": pen,
        "A_over_M_45": am45,
        "peak_deg": peak,
        "peak_A_over_M": float(fine.max()),
        "assembles_deg": [lo, hi],
        "head_x_10_50_m": [float(min(xs)), float(max(xs))],
        "table": rows,
    }
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
