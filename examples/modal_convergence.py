"""How the modal-rk4 statistics converge to direct-newmark as modes (and corrections) are added.

Runs a shortened en50318-2002 line (4 spans, analysis in spans 2-3) at 300 km/h, where droppers
slacken, with the direct FE solver as the reference and the modal solver at several basis
sizes, with and without static correction vectors. Writes docs/data/modal_convergence.json and
prints a Markdown table of the largest relative difference of any statistic. Usage::

    python examples/modal_convergence.py [--out FILE] [--freqs 10,20,40,80]
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import pantodyn
from pantodyn.simulation import simulate

BASE = ["line.spans=4", "analysis.spans=[2, 3]", "simulation.speed_kmh=300"]
KEYS = ("mean", "std", "stat_max", "stat_min", "max", "min", "uplift_max_mm")


def run(overrides):
    cfg = pantodyn.load_config("en50318-2002", BASE + overrides)
    t0 = time.perf_counter()
    try:
        r = simulate(cfg)
    except Exception as exc:  # recorded: e.g. an RK4 step too coarse for a stiff basis
        return {"error": f"{type(exc).__name__}: {exc}"}
    return {
        "statistics": r.statistics,
        "basis_size": r.solver_settings["basis_size"],
        "counters": r.counters,
        "wall_s": time.perf_counter() - t0,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/data/modal_convergence.json")
    ap.add_argument("--freqs", default="10,20,40,80")
    ap.add_argument("--corrections", default="none,droppers,droppers+contact")
    ap.add_argument("--dt", default="2.5e-4")
    args = ap.parse_args()
    out = Path(args.out)
    done = json.loads(out.read_text()) if out.exists() else {}
    cases = [("direct", ["simulation.solver=direct-newmark", f"simulation.time_step={args.dt}"])]
    for corr in args.corrections.split(","):
        for f in args.freqs.split(","):
            cases.append(
                (
                    f"modal-{f}Hz-{corr}",
                    [
                        "simulation.solver=modal-rk4",
                        f"modal.max_freq={f}",
                        f"modal.correction={corr}",
                        f"simulation.time_step={args.dt}",
                    ],
                )
            )
    for name, over in cases:
        if name not in done:
            done[name] = run(over) | {"overrides": BASE + over}
            fd, tmp = tempfile.mkstemp(dir=out.parent, suffix=".tmp")
            with os.fdopen(fd, "w") as fh:
                json.dump(done, fh, indent=1)
            os.replace(tmp, out)
            print(name, done[name].get("statistics", done[name].get("error")), flush=True)
    ref = done["direct"]["statistics"]
    print("| case | basis | " + " | ".join(KEYS) + " | largest rel. diff |")
    print("|---|---|" + "---|" * (len(KEYS) + 1))
    for name, res in done.items():
        if "statistics" not in res:
            print(f"| {name} | - | {res['error']} |")
            continue
        st = res["statistics"]
        rel = [abs(st[k] - ref[k]) / max(abs(ref[k]), 1e-9) for k in KEYS]
        print(
            f"| {name} | {res['basis_size']} | "
            + " | ".join(f"{st[k]:.2f}" for k in KEYS)
            + f" | {100 * max(rel):.1f} % |"
        )


if __name__ == "__main__":
    main()
