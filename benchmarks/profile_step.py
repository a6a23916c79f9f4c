"""Where a direct-newmark step's time goes: the compiled loop's per-step cost against the cost
of its band-algebra kernels on the same structure.

Usage::

    python benchmarks/profile_step.py [--preset en50318-2002] [--speed 300] [--set KEY=VALUE ...]

Builds the preset's FE structure at its numerics, times (best of several repeats, after a
warm-up) one band product (M, C or K), one banded solve with the step's factor and one banded
Cholesky factorisation (what a step cut by a node crossing or an event pays), then runs the
compiled loop for a stretch of steps and prints the time per step beside them, with the
counts of node crossings per step. A compiled step in contact does two band products (HHT-alpha
with Rayleigh damping: M and K, integrator._hht_rayleigh; three with other damping; Newmark: M
and C), one solve per active-set iteration, and a few tens of vector passes; the print-out says
how much of the measured step that accounts for.
The machine is shared: the load is printed, and only ratios within one run mean much.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import pantodyn
from pantodyn.contact import CompatibilityContact
from pantodyn.pantograph.lumped import lumped_pantograph
from pantodyn.solvers.compiled import band, cholesky
from pantodyn.solvers.compiled.solver import FastNewmarkSolver
from pantodyn.solvers.structure import fe_structure


def best_of(fn, repeats: int = 7, inner: int = 20) -> float:
    """Smallest mean wall time of ``inner`` calls [s] over ``repeats`` tries."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(inner):
            fn()
        times.append((time.perf_counter() - t0) / inner)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="en50318-2002")
    ap.add_argument("--speed", type=float, default=300.0)
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--steps", type=int, default=4000)
    args = ap.parse_args()
    cfg = pantodyn.load_config(args.preset, [f"simulation.speed_kmh={args.speed}", *args.overrides])
    cat = pantodyn.build_catenary(cfg)
    st = fe_structure(cat, cfg.damping)
    sim = cfg.simulation
    x0 = cat.geometry.support_x[4]
    v = args.speed / 3.6
    solver = FastNewmarkSolver(
        st,
        lumped_pantograph(cfg.pantograph, sim.speed_kmh),
        CompatibilityContact(imposition="lagrange"),
        speed=v,
        time_step=sim.time_step,
        x_start=x0,
        x_end=x0 + v * sim.time_step * args.steps,
        integrator=sim.integrator,
        alpha=sim.hht_alpha,
        beta=sim.newmark_beta,
        gamma=sim.newmark_gamma,
    )
    model = solver._model()
    abM, abK = model[0], model[2]
    n, u = abK.shape[1], abK.shape[0] - 1
    x = np.random.default_rng(1).standard_normal(n)
    fac = cholesky.banded_cholesky(abK + 1e6 * abM)
    t_mv = best_of(lambda: band._band_mv(abK, x))
    t_solve = best_of(lambda: cholesky.banded_solve(fac, x))
    t_fac = best_of(lambda: cholesky.banded_cholesky(abK + 1e6 * abM), repeats=3, inner=3)
    solver.run_recorded(args.steps + 1)  # compile / warm
    t0 = time.perf_counter()
    solver.run_recorded(args.steps + 1)
    per_step = (time.perf_counter() - t0) / args.steps
    crossings = solver.counters["node_crossings"] / max(solver.counters["steps"], 1)
    iters = solver.counters["dropper_iterations"] / max(solver.counters["steps"], 1)
    # HHT-alpha: M, C and K for r_n, or M and K where C = alpha M + beta K (Rayleigh damping:
    # integrator._hht_rayleigh); Newmark: M and C
    n_mv = 3 if sim.integrator == "hht-alpha" and st.rayleigh is None else 2
    # each node crossing cuts the step: two pieces of other lengths, each a fresh factorisation
    accounted = n_mv * t_mv + iters * t_solve + 2 * crossings * t_fac
    print(
        f"# {args.preset} at {args.speed:g} km/h, {sim.integrator}, dt {sim.time_step * 1e3:g} ms,"
    )
    print(f"# h {cfg.mesh.element_length:g} m: {n} free DOFs, band half-width {u}")
    print(f"# load {os.getloadavg()[0]:.1f}; pantodyn {pantodyn.__version__}")
    print("| what | µs | per step | µs per step |")
    print("|---|---|---|---|")
    print(f"| band product (M, C or K) | {t_mv * 1e6:.1f} | {n_mv} | {n_mv * t_mv * 1e6:.1f} |")
    print(f"| banded solve | {t_solve * 1e6:.1f} | {iters:.2f} | {iters * t_solve * 1e6:.1f} |")
    print(
        f"| banded Cholesky (node crossings) | {t_fac * 1e6:.1f} | {2 * crossings:.3f} | "
        f"{2 * crossings * t_fac * 1e6:.1f} |"
    )
    print(f"| **the compiled step, measured** | | 1 | **{per_step * 1e6:.1f}** |")
    print(
        f"| accounted for by the kernels above | | | {accounted * 1e6:.1f} "
        f"({accounted / per_step:.0%}) |"
    )


if __name__ == "__main__":
    main()
