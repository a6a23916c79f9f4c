"""The component (Craig-Bampton) basis against the global one and the direct solver.

Usage::

    python benchmarks/bench_components.py CASE [--preset en50318-2002] [--speed 300]
                                          [--set section.key=value ...] [--out FILE.json]

CASE is ``direct`` (direct-newmark), ``global`` (modal-newmark on the global basis) or
``components:F[:S]`` (modal-newmark on the component basis with the fixed-interface modes below
F Hz and a contact correction at every S-th contact-wire node of the analysis section, S = 1 by
default). Each case should run in its own process (``ru_maxrss`` is the process's peak): the
basis is built first and timed, with the peak resident memory up to then, and the run then
takes that basis (no cache). Prints and writes one JSON record: the basis's build time [s],
peak memory [MB] and size m, the run's time [s] and statistics, the machine's load average.
``--reference FILE.json`` (a direct record) adds each statistic's error in units of the
criterion (:func:`pantodyn.accuracy.criterion_errors`).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import time

import pantodyn
from pantodyn.accuracy import criterion_errors
from pantodyn.fem.components import component_basis
from pantodyn.simulation import simulate
from pantodyn.solvers import registry
from pantodyn.solvers.modal import _compute_modal_basis


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case")
    ap.add_argument("--preset", default="en50318-2002")
    ap.add_argument("--speed", type=float, default=300.0)
    ap.add_argument("--set", action="append", default=[], dest="overrides")
    ap.add_argument("--reference", default=None)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    os.environ["PANTODYN_CACHE"] = "off"
    cfg = pantodyn.load_config(args.preset, args.overrides)
    rec: dict = {"case": args.case, "preset": args.preset, "speed_kmh": args.speed}
    rec["overrides"] = args.overrides
    solver = "direct-newmark" if args.case == "direct" else "modal-newmark"
    if solver == "modal-newmark":
        built = {}

        def basis(cat, max_freq, correction, window, **_):
            t0 = time.perf_counter()
            if args.case == "global":
                vec, omega = _compute_modal_basis(cat, max_freq, correction, window)
            else:
                parts = args.case.split(":")
                stride = int(parts[2]) if len(parts) > 2 else 1
                cb = component_basis(cat, float(parts[1]), correction, window, stride)
                vec, omega = cb.vectors, cb.omega
                rec["eigensolves"] = cb.n_eigensolves
                rec["groups"] = cb.groups.tolist()
                rec["modes_per_component"] = cb.n_modes.tolist()
                rec["corrections_per_component"] = cb.n_corrections.tolist()
                rec["stage_s"] = cb.info["seconds"]
            rec["basis_s"] = time.perf_counter() - t0
            rec["basis_peak_mb"] = _peak_mb()
            rec["m"] = int(vec.shape[1])
            rec["n_free"] = int(vec.shape[0])
            rec["load_after_basis"] = os.getloadavg()
            built["b"] = (vec, omega)
            return vec, omega

        registry.modal_basis = basis
    t0 = time.perf_counter()
    res = simulate(cfg, speed_kmh=args.speed, solver=solver)
    rec["run_s"] = time.perf_counter() - t0
    rec["peak_mb"] = _peak_mb()
    rec["timings_s"] = res.solver_settings.get("timings_s")
    rec["time_loop"] = res.solver_settings.get("time_loop")
    rec["counters"] = {k: int(v) for k, v in (res.counters or {}).items()}
    rec["load"] = os.getloadavg()
    rec["statistics"] = {k: float(v) for k, v in res.statistics.items() if _number(v)}
    if args.reference:
        with open(args.reference) as fh:
            ref = json.load(fh)["statistics"]
        rec["criterion_errors"] = criterion_errors(rec["statistics"], ref)
        rec["worst"] = max(rec["criterion_errors"].values())
    text = json.dumps(rec, indent=1)
    print(text)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(text)
    return rec


def _number(v) -> bool:
    try:
        float(v)
    except (TypeError, ValueError):
        return False
    return True


if __name__ == "__main__":
    main()
