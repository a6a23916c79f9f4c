"""Speed against accuracy: wall time per stage, real-time factor cold and in a sweep, peak memory
and each statistic's error in units of the project's accuracy criterion.

Usage::

    python benchmarks/bench_speed.py [--preset en50318-2002,en50318-b-free] [--speed 300]
                                     [--solvers direct-newmark,modal-newmark] [--spans 5,10,20,40]
                                     [--set section.key=value ...] [--modal-set ...]
                                     [--no-sweep] [--json FILE]

Every (preset, speed, spans, solver) runs in a fresh subprocess (so its peak memory is its own)
with an empty on-disk cache: the numba loop is warmed first on a two-span line (imports and JIT
excluded from the figures), then

- **cold**: config -> statistics with the line's basis or factorisation built inside the run;
- **in a sweep** (unless ``--no-sweep``): a further case on the same line (uplift force +10 N),
  which reuses the basis the cold run cached, as every case of a sweep on that line does.

A row gives DOFs and basis size, dt, steps, the wall time of each stage of the cold run (build +
statics, basis, dynamics, post), its total, its real-time factor (simulated seconds per wall
second), the cold run's CPU time (process time: less disturbed by other jobs on a shared machine
than wall time) and its real-time factor, the sweep case's total and real-time factor, the worker's
peak memory (max RSS), and, where ``pantodyn.accuracy`` has the case's converged solution, each
statistic's error in units of its tolerance (<= 1 meets the criterion) and the worst. Elsewhere
(``--spans``) the errors are against the first solver's run of that case (say direct-newmark
first). The machine is shared: each row says the load average (1 min) when it was measured.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

import pantodyn
from pantodyn.accuracy import CONVERGED, CRITERION_KEYS, SHORT_LABELS, criterion_errors


def worker(spec: dict) -> dict:
    """One case in this process: warm-up, the cold run and the sweep run (see the docstring)."""
    from pantodyn.simulation import simulate

    over = spec["overrides"]
    # the same solver and integrator on a short, coarse line: compiles the loop (if its cache is
    # cold) without the figures paying for it
    coarse = ["mesh.element_length=0.5", "simulation.time_step=2.5e-4"]
    if "modal.coordinates=craig-bampton" in over:  # (the component basis' own coordinates)
        coarse += ["modal.component_max_freq=100"]
    else:
        coarse += ["modal.basis=global", "modal.max_freq=100"]
    warm = pantodyn.load_config(
        spec["preset"], [*over, "line.spans=2", "analysis.spans=[1]", *coarse]
    )
    simulate(warm, speed_kmh=spec["speed"], solver=spec["solver"])
    cfg = pantodyn.load_config(spec["preset"], over)
    t0, c0 = time.perf_counter(), time.process_time()
    cold = simulate(cfg, speed_kmh=spec["speed"], solver=spec["solver"])
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    out = {
        "statistics": {k: float(cold.statistics[k]) for k in CRITERION_KEYS},
        "free_dofs": cold.solver_settings["n_free_dof"],
        "basis_size": cold.solver_settings["basis_size"],
        "time_step_s": cold.solver_settings["time_step_s"],
        "steps": cold.counters["steps"],
        "timings_s": cold.solver_settings["timings_s"],
        "wall_s": wall,
        "cpu_s": cpu,
        "simulated_s": float(cold.time[-1]),
        "time_loop": cold.solver_settings["time_loop"],
    }
    if spec["sweep"]:
        uplift = cfg.pantograph.static_uplift_force + 10.0
        again = pantodyn.load_config(cfg, {"pantograph.static_uplift_force": uplift})
        t0 = time.perf_counter()
        res = simulate(again, speed_kmh=spec["speed"], solver=spec["solver"])
        out["sweep_wall_s"] = time.perf_counter() - t0
        out["sweep_simulated_s"] = float(res.time[-1])
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    out["load_1min"] = os.getloadavg()[0]
    return out


def run_case(spec: dict) -> dict:
    """Run :func:`worker` in a fresh interpreter with an empty cache folder."""
    with tempfile.TemporaryDirectory(prefix="pantodyn-bench-") as cache:
        env = dict(os.environ, PANTODYN_CACHE="on", PANTODYN_CACHE_DIR=cache)
        proc = subprocess.run(
            [sys.executable, __file__, "--worker", json.dumps(spec)],
            capture_output=True,
            text=True,
            env=env,
            check=False,
        )
    if proc.returncode != 0:
        raise SystemExit(f"case {spec} failed:\n{proc.stderr[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="en50318-2002")
    ap.add_argument("--speed", default="300")
    ap.add_argument("--solvers", default="direct-newmark,modal-newmark")
    ap.add_argument("--spans", default="", help="comma-separated line.spans values")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--modal-set", dest="modal_overrides", action="append", default=[])
    ap.add_argument("--no-sweep", action="store_true")
    ap.add_argument("--json", default="", help="also write every row to this file")
    ap.add_argument("--worker", default="", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        print(json.dumps(worker(json.loads(args.worker))))
        return
    spans = [int(s) for s in args.spans.split(",")] if args.spans else [None]
    head = ["case", "solver", "free DOFs", "basis", "dt [ms]", "steps"]
    head += ["build+statics [s]", "basis [s]", "dynamics [s]", "post [s]", "total [s]", "RTF cold"]
    head += ["CPU [s]", "RTF cold (CPU)"]
    head += ["sweep case [s]", "RTF sweep", "peak RSS [MB]", "load"]
    head += [SHORT_LABELS[k] for k in CRITERION_KEYS] + ["worst"]
    print(f"# pantodyn {pantodyn.__version__}; errors in units of the accuracy criterion")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head), flush=True)
    rows = []
    for preset in args.preset.split(","):
        for speed in (float(s) for s in args.speed.split(",")):
            for n in spans:
                case_over = [] if n is None else [f"line.spans={n}", "analysis.spans=[]"]
                reference = (
                    CONVERGED.get((preset, speed), {}).get("statistics") if n is None else None
                )
                first = None
                for solver in args.solvers.split(","):
                    extra = args.modal_overrides if solver.startswith("modal") else []
                    spec = {
                        "preset": preset,
                        "speed": speed,
                        "solver": solver,
                        "overrides": [*case_over, *args.overrides, *extra],
                        "sweep": not args.no_sweep,
                    }
                    r = run_case(spec)
                    r.update(spec)
                    rows.append(r)
                    ref = reference if reference is not None else first
                    first = first or r["statistics"]
                    t = r["timings_s"]
                    case = f"{preset} {speed:g} km/h" + ("" if n is None else f", {n} spans")
                    cells = [case, solver, str(r["free_dofs"]), str(r["basis_size"])]
                    cells += [f"{r['time_step_s'] * 1e3:g}", str(r["steps"])]
                    cells += [f"{t[k]:.2f}" for k in ("build_statics_s", "basis_s", "dynamics_s")]
                    cells += [f"{t['post_s']:.2f}", f"{r['wall_s']:.2f}"]
                    cells.append(f"{r['simulated_s'] / r['wall_s']:.3f}")
                    cells += [f"{r['cpu_s']:.2f}", f"{r['simulated_s'] / r['cpu_s']:.3f}"]
                    if "sweep_wall_s" in r:
                        cells.append(f"{r['sweep_wall_s']:.2f}")
                        cells.append(f"{r['sweep_simulated_s'] / r['sweep_wall_s']:.3f}")
                    else:
                        cells += ["-", "-"]
                    cells += [f"{r['peak_rss_mb']:.0f}", f"{r['load_1min']:.1f}"]
                    if ref is None or ref is r["statistics"]:
                        cells += ["-"] * len(CRITERION_KEYS) + ["(reference)"]
                    else:
                        err = criterion_errors(r["statistics"], ref)
                        r["criterion_errors"] = err
                        cells += [f"{err[k]:.2f}" for k in CRITERION_KEYS]
                        worst = max(err, key=err.get)
                        cells.append(f"{SHORT_LABELS[worst]} {err[worst]:.2f}")
                    print("| " + " | ".join(cells) + " |", flush=True)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
