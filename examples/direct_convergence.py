"""How the direct-newmark statistics converge with the time step and the element length.

Runs a preset (en50318-2002 by default) at 300 km/h (or ``--set simulation.speed_kmh=...``)
with direct-newmark at the refinements below, keeps each finished case in --out
(docs/data/direct_convergence.json by default; resumable) and prints a Markdown table with the
first-order extrapolation in dt (Newmark gamma = 0.55 is first order). Usage::

    python examples/direct_convergence.py [--preset NAME] [--out FILE] [--set KEY=VALUE ...]
                                          [--match TEXT]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import pantodyn
from pantodyn._files import write_atomic
from pantodyn.simulation import simulate

KEYS = ("mean", "std", "stat_max", "stat_min", "max", "min", "uplift_max_mm", "loss_pct")
HHT = "simulation.integrator=hht-alpha"
#: (name, time step [s], element length [m], further overrides...)
CASES = (
    ("dt 0.25 ms, h 0.5 m (default)", 2.5e-4, 0.5),
    ("dt 0.125 ms, h 0.5 m", 1.25e-4, 0.5),
    ("dt 0.0625 ms, h 0.5 m", 6.25e-5, 0.5),
    ("dt 0.125 ms, h 0.25 m", 1.25e-4, 0.25),
    ("dt 0.0625 ms, h 0.25 m", 6.25e-5, 0.25),
    ("dt 0.0625 ms, h 0.125 m", 6.25e-5, 0.125),
    ("dt 0.0625 ms, h 0.0625 m", 6.25e-5, 0.0625),
    ("dt 0.03125 ms, h 0.125 m", 3.125e-5, 0.125),
    ("dt 0.03125 ms, h 0.0625 m", 3.125e-5, 0.0625),
    ("HHT-α −0.05, dt 0.25 ms, h 0.5 m", 2.5e-4, 0.5, HHT),
    ("HHT-α −0.05, dt 0.125 ms, h 0.5 m", 1.25e-4, 0.5, HHT),
    ("HHT-α −0.05, dt 0.125 ms, h 0.25 m", 1.25e-4, 0.25, HHT),
    ("HHT-α −0.05, dt 0.125 ms, h 0.125 m", 1.25e-4, 0.125, HHT),
    ("HHT-α −0.05, dt 0.0625 ms, h 0.25 m", 6.25e-5, 0.25, HHT),
    ("HHT-α −0.05, dt 0.0625 ms, h 0.125 m", 6.25e-5, 0.125, HHT),
    ("HHT-α −0.05, dt 0.03125 ms, h 0.125 m", 3.125e-5, 0.125, HHT),
    ("HHT-α −0.05, dt 0.03125 ms, h 0.0625 m", 3.125e-5, 0.0625, HHT),
    ("HHT-α −0.05, dt 0.015625 ms, h 0.0625 m", 1.5625e-5, 0.0625, HHT),
    ("HHT-α −0.05, dt 0.03125 ms, h 0.03125 m", 3.125e-5, 0.03125, HHT),
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="en50318-2002")
    ap.add_argument("--out", default="docs/data/direct_convergence.json")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--match", default="", help="run only the cases whose name starts with this")
    args = ap.parse_args()
    out = Path(args.out)
    done = json.loads(out.read_text()) if out.exists() else {}
    for name, dt, h, *extra in CASES:
        if name in done or not name.startswith(args.match):
            continue
        over = [
            "simulation.solver=direct-newmark",
            "simulation.speed_kmh=300",
            f"simulation.time_step={dt}",
            f"mesh.element_length={h}",
            *extra,
            *args.set,
        ]
        t0 = time.perf_counter()
        r = simulate(pantodyn.load_config(args.preset, over))
        done[name] = {
            "preset": args.preset,
            "overrides": over,
            "statistics": r.statistics,
            "counters": r.counters,
            "n_free_dof": r.solver_settings["n_free_dof"],
            "solver_settings": r.solver_settings,
            "version": pantodyn.__version__,
            "wall_s": time.perf_counter() - t0,
        }
        text = json.dumps(done, indent=1)
        write_atomic(out, lambda tmp, text=text: Path(tmp).write_text(text))
        print(name, r.statistics, flush=True)
    print_table(done)


def print_table(done: dict) -> None:
    print("| run | DOFs | " + " | ".join(KEYS) + " | separations | wall [s] |")
    print("|---|---|" + "---|" * (len(KEYS) + 2))
    for name, res in done.items():
        st = res["statistics"]
        print(
            f"| {name} | {res['n_free_dof']} | "
            + " | ".join(f"{st[k]:.2f}" for k in KEYS)
            + f" | {res['counters']['contact_losses']} | {res['wall_s']:.0f} |"
        )
    a, b = (done.get(CASES[i][0]) for i in (1, 2))
    if a and b:
        lim = {k: 2 * b["statistics"][k] - a["statistics"][k] for k in KEYS}
        print(
            "| dt → 0 (first order, h 0.5 m) | | "
            + " | ".join(f"{lim[k]:.2f}" for k in KEYS)
            + " |"
        )


if __name__ == "__main__":
    main()
