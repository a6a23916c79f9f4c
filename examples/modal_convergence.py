"""How the modal statistics converge to direct-newmark as modes (and corrections) are added.

Runs a shortened en50318-2002 line (4 spans, analysis in spans 2-3) at 300 km/h, where droppers
slacken, with the direct FE solver as the reference and the modal solvers (modal-rk4, the
seed's; modal-newmark, the same basis integrated as the direct solver) at several basis sizes,
with and without static correction vectors, all at the preset's time step and element length.
Writes docs/data/modal_convergence.json (resumable: finished cases are kept) and prints a
Markdown table with each statistic's value and the largest relative difference of any
statistic from the reference. Usage::

    python examples/modal_convergence.py [--out FILE] [--freqs 20,40,80,100,150,200]
        [--corrections none,droppers,droppers+contact] [--solvers modal-rk4,modal-newmark]
        [--set KEY=VALUE ...]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import pantodyn
from pantodyn._files import write_atomic
from pantodyn.simulation import simulate

BASE = ["line.spans=4", "analysis.spans=[2, 3]", "simulation.speed_kmh=300"]
KEYS = ("mean", "std", "stat_max", "stat_min", "max", "min", "uplift_max_mm", "loss_pct")


def run(overrides):
    cfg = pantodyn.load_config("en50318-2002", overrides)
    t0 = time.perf_counter()
    try:
        r = simulate(cfg)
    except Exception as exc:  # recorded: e.g. an RK4 step too coarse for a stiff basis
        return {"error": f"{type(exc).__name__}: {exc}"}
    return {
        "statistics": r.statistics,
        "basis_size": r.solver_settings.get("basis_size"),
        "counters": r.counters,
        "timings_s": r.solver_settings["timings_s"],
        "wall_s": time.perf_counter() - t0,
    }


def largest_difference(st, ref):
    rel = {k: abs(st[k] - ref[k]) / max(abs(ref[k]), 1e-9) for k in KEYS}
    worst = max(rel, key=rel.get)
    return worst, rel[worst]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/data/modal_convergence.json")
    ap.add_argument("--freqs", default="20,40,80,100,150,200")
    ap.add_argument("--corrections", default="none,droppers,droppers+contact")
    ap.add_argument("--solvers", default="modal-rk4,modal-newmark")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args()
    base = BASE + args.set
    out = Path(args.out)
    done = json.loads(out.read_text()) if out.exists() else {}
    cases = [("direct", ["simulation.solver=direct-newmark"])]
    for solver in args.solvers.split(","):
        for corr in args.corrections.split(","):
            for f in args.freqs.split(","):
                cases.append(
                    (
                        f"{solver}-{f}Hz-{corr}",
                        [
                            f"simulation.solver={solver}",
                            "modal.basis=global",
                            f"modal.max_freq={f}",
                            f"modal.correction={corr}",
                        ],
                    )
                )
    for name, over in cases:
        if name not in done:
            done[name] = run(base + over) | {"overrides": base + over}
            text = json.dumps(done, indent=1)
            write_atomic(out, lambda tmp, text=text: Path(tmp).write_text(text))
            print(name, done[name].get("statistics", done[name].get("error")), flush=True)
    ref = done["direct"]["statistics"]
    print("| case | basis | " + " | ".join(KEYS) + " | largest rel. diff |")
    print("|---|---|" + "---|" * (len(KEYS) + 1))
    for name, res in done.items():
        if "statistics" not in res:
            print(f"| {name} | - | {res['error']} |")
            continue
        st = res["statistics"]
        worst, rel = largest_difference(st, ref)
        print(
            f"| {name} | {res['basis_size'] or '-'} | "
            + " | ".join(f"{st[k]:.2f}" for k in KEYS)
            + f" | {100 * rel:.2f} % ({worst}) |"
        )


if __name__ == "__main__":
    main()
