"""Speed against accuracy: wall time per stage, real-time factor and the statistics' error.

Usage::

    python benchmarks/bench_speed.py [--preset en50318-2002] [--speed 300]
                                     [--solvers direct-newmark,modal-newmark] [--spans 5,10,20,40]
                                     [--repeat 1] [--set section.key=value ...]

For every case (the preset as it is, or with ``line.spans=N`` for each N of ``--spans``, the
analysis section then being the two central spans) and every solver, prints one row: DOFs,
basis size, time step, steps, the wall time of build + statics, basis (modes and corrections),
dynamics and post-processing, the whole run's wall and CPU time, the real-time factor
(simulated seconds per wall second of the whole run, imports excluded), the largest relative
difference of any EN 50318 statistic from the case's direct-newmark run (the reference: the
first solver listed should be direct-newmark), and the machine's load average when the row was
measured (the machine is shared: a row is the fastest of ``--repeat`` runs, and its load and
CPU time say how much to trust it).

``--set`` applies to every run; ``--modal-set`` only to the modal ones (e.g.
``--modal-set modal.max_freq=40``).
"""

from __future__ import annotations

import argparse
import os
import time

import pantodyn
from pantodyn.simulation import simulate

#: the statistics compared (the keys of Result.statistics that are numbers)
STATISTICS = ("mean", "std", "stat_max", "stat_min", "max", "min", "uplift_max_mm", "loss_pct")


def relative_difference(stats: dict, reference: dict) -> tuple[float, str]:
    """Largest |a - b| / |b| over the statistics (absolute where the reference is 0)."""
    worst, name = 0.0, ""
    for key in STATISTICS:
        a, b = float(stats[key]), float(reference[key])
        d = abs(a - b) / abs(b) if b != 0.0 else abs(a - b)
        if d > worst:
            worst, name = d, key
    return worst, name


def run_once(cfg, speed: float, solver: str):
    """(wall [s], CPU [s], Result) of one whole run."""
    t0, c0 = time.perf_counter(), time.process_time()
    result = simulate(cfg, speed_kmh=speed, solver=solver)
    return time.perf_counter() - t0, time.process_time() - c0, result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="en50318-2002")
    ap.add_argument("--speed", type=float, default=300.0)
    ap.add_argument("--solvers", default="direct-newmark,modal-newmark")
    ap.add_argument("--spans", default="", help="comma-separated line.spans values")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--modal-set", dest="modal_overrides", action="append", default=[])
    args = ap.parse_args()
    cases = [("preset", [])]
    if args.spans:
        cases = [
            (f"{n} spans", [f"line.spans={n}", "analysis.spans=[]"])
            for n in (int(s) for s in args.spans.split(","))
        ]
    head = (
        "case",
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
        "CPU [s]",
        "RTF",
        "max rel. diff (statistic)",
        "sigma [N]",
        "load",
    )
    print(f"# {args.preset} at {args.speed:g} km/h, pantodyn {pantodyn.__version__}")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head), flush=True)
    for case, case_overrides in cases:
        reference = None
        for solver in args.solvers.split(","):
            extra = args.modal_overrides if solver.startswith("modal") else []
            cfg = pantodyn.load_config(args.preset, [*case_overrides, *args.overrides, *extra])
            wall, cpu, result = min(
                (run_once(cfg, args.speed, solver) for _ in range(args.repeat)),
                key=lambda run: run[0],
            )
            load = os.getloadavg()[0]
            stats = result.statistics
            if solver == "direct-newmark" and reference is None:
                reference = stats
            if reference is None:
                diff = "-"
            else:
                d, name = relative_difference(stats, reference)
                diff = f"{d:.2e} ({name})" if d > 0 else "0 (reference)"
            t = result.solver_settings["timings_s"]
            print(
                f"| {case} | {solver} | {result.solver_settings['n_free_dof']} | "
                f"{result.solver_settings['basis_size']} | {cfg.simulation.time_step:g} | "
                f"{result.counters['steps']} | {t['build_statics_s']:.2f} | {t['basis_s']:.2f} | "
                f"{t['dynamics_s']:.2f} | {t['post_s']:.2f} | {wall:.2f} | {cpu:.2f} | "
                f"{float(result.time[-1]) / wall:.3f} | {diff} | {stats['std']:.4f} | "
                f"{load:.1f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
