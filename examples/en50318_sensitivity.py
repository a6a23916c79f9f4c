"""Sensitivity of the EN 50318:2002 statistics to numerics and to the preset's provisional inputs.

Runs the en50318-2002 preset at 250 and 300 km/h with one change at a time and writes the
statistics of every case to a JSON file (default docs/data/en50318_sensitivity.json), then
prints a Markdown table. Usage::

    python examples/en50318_sensitivity.py [--out FILE] [--cases name,name,...]

Cases already in the output file are not run again (delete it to start over).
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

#: name -> (what it changes, overrides)
CASES = {
    "baseline": ("the preset as it is", []),
    "dt-0.0625ms": ("time step 0.0625 ms", ["simulation.time_step=6.25e-5"]),
    "dt-0.25ms": (
        "time step 0.25 ms, element length 0.25 m",
        ["simulation.time_step=2.5e-4", "mesh.element_length=0.25"],
    ),
    "h-0.25m": ("element length 0.25 m", ["mesh.element_length=0.25"]),
    "h-0.5m": ("element length 0.5 m", ["mesh.element_length=0.5"]),
    "newmark": ("Newmark gamma = 0.55 instead of HHT-alpha", ["simulation.integrator=newmark"]),
    "old-defaults": (
        "the third session's numerics: Newmark gamma = 0.55, dt 0.25 ms, h 0.5 m",
        [
            "simulation.integrator=newmark",
            "simulation.time_step=2.5e-4",
            "mesh.element_length=0.5",
        ],
    ),
    "no-beta": ("no stiffness-proportional damping (beta = 0)", ["damping.beta=0.0"]),
    "modal-0.5pct": (
        "Rayleigh fitted to 0.5 % at 1 and 20 Hz (set B's modal 0.5 %)",
        ["damping.alpha=0.0595", "damping.beta=7.58e-5"],
    ),
    "penalty-5e4": ("penalty contact, k = 50 kN/m", ["contact.law=penalty"]),
    "T-22kN": ("contact-wire tension 22 kN (set A's other value)", ["contact_wire.tension=22000"]),
    "span-60m": (
        "set B geometry: 60 m spans, droppers 5..55 m, no pre-sag",
        [
            "line.span_length=60.0",
            "line.dropper_positions=[5.0, 11.25, 17.5, 23.75, 30.0, 36.25, 42.5, 48.75, 55.0]",
            "line.presag.kind=none",
        ],
    ),
    "no-presag": ("no pre-sag", ["line.presag.kind=none"]),
    "support-500k": ("messenger support 500 kN/m", ["supports.stiffness=5e5"]),
    "dropper-100k": (
        "set B droppers: 100 kN/m tension-only",
        ["droppers.tension_stiffness=1e5", "droppers.axial_rigidity=0"],
    ),
    "steady-arm-free": ("steady arms hanging free (no preload)", ["steady_arms.mode=free"]),
    "no-clamps": (
        "no dropper clamp masses",
        ["droppers.clamp_mass_messenger=0", "droppers.clamp_mass_contact_wire=0"],
    ),
    "uplift-on-head": ("uplift force on the head (F0 on m1)", ["pantograph.uplift_mass=0"]),
}


def run_case(overrides, speed):
    over = list(overrides)
    if "droppers.axial_rigidity=0" in over:  # switch the dropper law to a fixed stiffness
        over.remove("droppers.axial_rigidity=0")
        stiff = [o for o in over if o.startswith("droppers.tension_stiffness=")]
        over = [o for o in over if o not in stiff]
        data = pantodyn.load_config("en50318-2002").model_dump()
        data["droppers"]["axial_rigidity"] = None
        data["droppers"]["tension_stiffness"] = float(stiff[0].split("=")[1])
        cfg = pantodyn.load_config(pantodyn.config.config_from_dict(data), over)
    else:
        cfg = pantodyn.load_config("en50318-2002", over)
    t0 = time.perf_counter()
    # the study's solver, whose numbers docs/validation.md records (the preset's is 'auto')
    result = simulate(cfg, speed_kmh=speed, solver="direct-newmark")
    return {
        "statistics": result.statistics,
        "counters": result.counters,
        "wall_s": time.perf_counter() - t0,
    }


def write_atomic(path: Path, data) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        json.dump(data, fh, indent=1)
    os.replace(tmp, path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/data/en50318_sensitivity.json")
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--speeds", default="250,300")
    args = ap.parse_args()
    out = Path(args.out)
    done = json.loads(out.read_text()) if out.exists() else {}
    for name in args.cases.split(","):
        desc, overrides = CASES[name]
        for speed in [float(s) for s in args.speeds.split(",")]:
            key = f"{name}@{speed:g}"
            if key in done:
                continue
            try:
                res = run_case(overrides, speed)
            except Exception as exc:  # record and go on
                res = {"error": f"{type(exc).__name__}: {exc}"}
            res.update(
                {
                    "case": name,
                    "description": desc,
                    "speed_kmh": speed,
                    "overrides": overrides,
                    "pantodyn_version": pantodyn.__version__,
                }
            )
            done[key] = res
            write_atomic(out, done)
            print(key, res.get("statistics", res.get("error")), flush=True)


if __name__ == "__main__":
    main()
