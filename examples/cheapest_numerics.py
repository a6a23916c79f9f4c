"""The cheapest direct-newmark numerics that meet the project's accuracy criterion.

Runs ``direct-newmark`` on the ``en50318-2002`` and ``en50318-b-free`` presets at 250, 300 and
350 km/h over a grid of integrators, time steps and element lengths, keeps every finished run
in ``docs/data/cheapest_numerics.json`` (resumable: a run already there is not redone) and prints,
per case, each run's cost (DOFs, steps, wall time) and each statistic's error against the
converged solution in units of its tolerance (pantodyn.accuracy: <= 1 meets the criterion).
Where pantodyn.accuracy has no converged solution for a case, the finest HHT-α run of the grid
(dt 0.0625 ms, h 0.125 m) stands in for it (marked in the table). Usage::

    python examples/cheapest_numerics.py [--out FILE] [--match TEXT] [--table-only]

``--match`` runs only the runs whose label contains TEXT (e.g. ``b-free 300``).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from pantodyn._files import write_atomic
from pantodyn.accuracy import CONVERGED, CRITERION_KEYS, SHORT_LABELS, criterion_errors
from pantodyn.config import load_config
from pantodyn.simulation import simulate

PRESETS = ("en50318-2002", "en50318-b-free")
SPEEDS = (250.0, 300.0, 350.0)
#: (integrator overrides, label); HHT-alpha -0.05 is the default integrator
INTEGRATORS = (
    (["simulation.integrator=hht-alpha", "simulation.hht_alpha=-0.05"], "HHT-α -0.05"),
    (
        [
            "simulation.integrator=newmark",
            "simulation.newmark_gamma=0.55",
            "simulation.newmark_beta=0.275625",
        ],
        "Newmark γ 0.55",
    ),
)
#: (time step [s], element length [m]) candidates, coarse to fine; a pair that breaks the floor
#: of 10 steps per element at a speed is skipped there (simulate refuses it)
GRID = (
    (5e-4, 0.5),
    (2.5e-4, 0.5),
    (2.5e-4, 0.25),
    (2e-4, 0.2),
    (1.5e-4, 0.15),
    (1.25e-4, 0.25),
    (1.25e-4, 0.125),
    (6.25e-5, 0.125),
)
#: the finest pair: the reference where pantodyn.accuracy has no converged solution (on the
#: en50318-2002 preset at 300 km/h it is within 0.05 N and 0.02 points of the converged one:
#: docs/validation.md)
FINEST = GRID[-1]


def label(preset, speed, integ, dt, h) -> str:
    return f"{preset} {speed:g} km/h, {integ}, dt {dt * 1e3:g} ms, h {h:g} m"


def allowed(speed: float, dt: float, h: float) -> bool:
    """The floor simulate applies to compatibility contact: 10 steps per element."""
    return speed / 3.6 * dt <= h / 10 * (1 + 1e-12)


def runs():
    for preset in PRESETS:
        for speed in SPEEDS:
            for over, integ in INTEGRATORS:
                for dt, h in GRID:
                    if integ != INTEGRATORS[0][1] and (h < 0.25 or h not in (0.25, 0.5)):
                        continue  # the first-order integrator only where it is cheap
                    if allowed(speed, dt, h):
                        yield preset, speed, integ, over, dt, h


def run_one(preset, speed, over, dt, h) -> dict:
    cfg = load_config(
        preset,
        [
            *over,
            f"simulation.speed_kmh={speed}",
            f"simulation.time_step={dt}",
            f"mesh.element_length={h}",
        ],
    )
    t0 = time.perf_counter()
    res = simulate(cfg, solver="direct-newmark")  # the study's solver (the presets' is 'auto')
    wall = time.perf_counter() - t0
    st = res.solver_settings
    return {
        "statistics": {k: float(res.statistics[k]) for k in CRITERION_KEYS},
        "free_dofs": st["n_free_dof"],
        "steps": res.counters["steps"],
        "separations": res.counters["contact_losses"],
        "wall_s": wall,
        "timings_s": st["timings_s"],
        "load_1min": os.getloadavg()[0],
        "settings": {k: st[k] for k in ("integrator", "hht_alpha", "newmark_gamma", "time_step_s")},
    }


def reference_for(done, preset, speed):
    """(statistics, note) of the case's converged solution, or of its finest run here."""
    if (preset, speed) in CONVERGED:
        return CONVERGED[(preset, speed)]["statistics"], "converged"
    key = label(preset, speed, INTEGRATORS[0][1], *FINEST)
    if key in done:
        return done[key]["statistics"], "finest run of this grid"
    return None, "no reference yet"


def table(done) -> str:
    lines = []
    for preset in PRESETS:
        for speed in SPEEDS:
            ref, note = reference_for(done, preset, speed)
            rows = [(k, v) for k, v in done.items() if k.startswith(f"{preset} {speed:g} km/h,")]
            if not rows:
                continue
            lines.append(f"\n**{preset}, {speed:g} km/h** (reference: {note})\n")
            head = ["run", "DOFs", "steps", "wall [s]", "load"]
            head += [SHORT_LABELS[k] for k in CRITERION_KEYS]
            head += ["worst", "meets"]
            lines.append("| " + " | ".join(head) + " |")
            lines.append("|" + "---|" * len(head))
            for k, v in rows:
                run_name = k.split(", ", 1)[1]
                cells = [run_name, str(v["free_dofs"]), str(v["steps"]), f"{v['wall_s']:.0f}"]
                cells.append(f"{v['load_1min']:.1f}")
                if ref is None:
                    cells += ["-"] * (len(CRITERION_KEYS) + 2)
                else:
                    err = criterion_errors(v["statistics"], ref)
                    cells += [f"{err[c]:.2f}" for c in CRITERION_KEYS]
                    worst = max(err, key=err.get)
                    cells += [SHORT_LABELS[worst], "yes" if err[worst] <= 1.0 else "no"]
                lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/data/cheapest_numerics.json")
    ap.add_argument("--match", default="")
    ap.add_argument("--table-only", action="store_true")
    args = ap.parse_args()
    out = Path(args.out)
    done = json.loads(out.read_text()) if out.exists() else {}
    if not args.table_only:
        for preset, speed, integ, over, dt, h in runs():
            key = label(preset, speed, integ, dt, h)
            if key in done or args.match not in key:
                continue
            print(f"running {key} ...", flush=True)
            done[key] = run_one(preset, speed, over, dt, h)
            write_atomic(out, lambda p: Path(p).write_text(json.dumps(done, indent=1)))
            print(f"  {done[key]['wall_s']:.1f} s", flush=True)
    print(table(done))


if __name__ == "__main__":
    main()
