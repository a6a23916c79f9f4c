"""Speed of the EN 50318:2002 reference case, per solver: wall time per stage, real-time factor.

Usage::

    python benchmarks/bench_en50318.py [--speed 300] [--solvers direct-newmark,modal-rk4]
                                      [--set section.key=value ...]

Prints, for each solver: DOFs, basis size, time step, steps, the wall time of build + statics,
basis (modes and corrections), dynamics and post-processing, and the real-time factor
(simulated seconds per wall second of the whole run, imports excluded).
"""

from __future__ import annotations

import argparse
import time

import pantodyn
from pantodyn.simulation import simulate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="en50318-2002")
    ap.add_argument("--speed", type=float, default=300.0)
    ap.add_argument("--solvers", default="direct-newmark,modal-rk4")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    args = ap.parse_args()
    rows = []
    for solver in args.solvers.split(","):
        cfg = pantodyn.load_config(args.preset, args.overrides)
        t0 = time.perf_counter()
        result = simulate(cfg, speed_kmh=args.speed, solver=solver)
        wall = time.perf_counter() - t0
        t = result.solver_settings["timings_s"]
        simulated = float(result.time[-1])
        rows.append(
            (
                solver,
                result.solver_settings["n_free_dof"],
                result.solver_settings["basis_size"],
                cfg.simulation.time_step,
                result.counters["steps"],
                t["build_statics_s"],
                t["basis_s"],
                t["dynamics_s"],
                t["post_s"],
                wall,
                simulated / wall,
                result.statistics["std"],
            )
        )
    head = (
        "solver",
        "free DOFs",
        "basis",
        "dt [s]",
        "steps",
        "build+statics [s]",
        "basis [s]",
        "dynamics [s]",
        "post [s]",
        "total [s]",
        "real-time factor",
        "sigma [N]",
    )
    print(f"# {args.preset} at {args.speed:g} km/h, pantodyn {pantodyn.__version__}")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        print(
            f"| {r[0]} | {r[1]} | {r[2]} | {r[3]:g} | {r[4]} | {r[5]:.2f} | {r[6]:.2f} | "
            f"{r[7]:.1f} | {r[8]:.2f} | {r[9]:.1f} | {r[10]:.3f} | {r[11]:.2f} |"
        )


if __name__ == "__main__":
    main()
