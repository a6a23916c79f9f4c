"""The first run's compile cost: one small case run twice, each in a fresh process, with numba's
cache in a new empty folder (the first run compiles the time loop and writes the cache, the
second loads it); the difference of their wall times is what the first run after an install
costs more.

Usage::

    python benchmarks/bench_first_run.py [--solvers direct-newmark,modal-newmark]
                                         [--preset en50318-2002] [--speed 300] [--spans 2]
                                         [--python PATH] [--set section.key=value ...]

Each solver gets its own empty cache folder (``NUMBA_CACHE_DIR``, which numba reads when it is
imported: it is set in the subprocess' environment), so that a row is the compile cost of that
solver alone. The case is ``pantodyn run PRESET --set line.spans=N --set analysis.spans=[]
--speed V --quiet --no-plots``; the modal solver also gets ``--modal-set`` (by default a coarse
mesh and basis, ``mesh.element_length=0.5`` and ``modal.max_freq=100``, so that its basis is
quick). Prints, per solver, the wall and CPU time (user + system, of the subprocess) of both
runs [s], their differences, the load average before and after the pair, the numba and Python
versions. The machine may be shared: the difference of two runs of the same case is meaningful,
not the runs' absolute times; the load says how far to trust the wall times (the CPU times
depend on it less).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: the modal solver's overrides by default: a coarse mesh and basis, a quick basis
MODAL_SET = ["mesh.element_length=0.5", "modal.basis=global", "modal.max_freq=100"]


def run(python: str, args: list[str], cache_dir: str, out: str) -> tuple[float, float]:
    """Wall and CPU time [s] of one ``pantodyn run`` in a fresh process, numba's cache in
    ``cache_dir``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    cmd = [python, "-m", "pantodyn.cli", "run", *args, "--quiet", "--no-plots", "-o", out]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({done.returncode}):\n{done.stderr[-3000:]}")
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def versions(python: str) -> str:
    code = "import numba, numpy, sys; print(numba.__version__, numpy.__version__, sys.version)"
    out = subprocess.run([python, "-c", code], capture_output=True, text=True, check=True)
    numba_v, numpy_v, py_v = out.stdout.split(maxsplit=2)
    return f"numba {numba_v}, numpy {numpy_v}, Python {py_v.split()[0]}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--solvers", default="direct-newmark,modal-newmark")
    ap.add_argument("--preset", default="en50318-2002")
    ap.add_argument("--speed", type=float, default=300.0)
    ap.add_argument("--spans", type=int, default=2, help="line.spans (0: the preset's)")
    ap.add_argument("--python", default=sys.executable, help="the interpreter to run")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--modal-set", dest="modal_overrides", action="append", default=None)
    args = ap.parse_args()
    modal_set = MODAL_SET if args.modal_overrides is None else args.modal_overrides
    case = [args.preset, "--speed", f"{args.speed:g}"]
    if args.spans:
        case += ["--set", f"line.spans={args.spans}", "--set", "analysis.spans=[]"]
    for o in args.overrides:
        case += ["--set", o]
    spans = f"{args.spans} spans" if args.spans else "as preset"
    print(f"# {args.preset} ({spans}) at {args.speed:g} km/h; {versions(args.python)}")
    head = (
        "solver",
        "first [s]",
        "second [s]",
        "difference [s]",
        "CPU first [s]",
        "CPU second [s]",
        "CPU difference [s]",
        "load before",
        "load after",
    )
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head), flush=True)
    for solver in args.solvers.split(","):
        extra = [a for o in modal_set for a in ("--set", o)] if solver.startswith("modal") else []
        cmd = [*case, *extra, "--solver", solver]
        with (
            tempfile.TemporaryDirectory(prefix="numba-cache-") as cache,
            tempfile.TemporaryDirectory(prefix="pantodyn-out-") as tmp,
        ):
            out = str(Path(tmp) / "out")
            load0 = os.getloadavg()
            (first, cpu1), (second, cpu2) = (run(args.python, cmd, cache, out) for _ in "12")
            load1 = os.getloadavg()
        fmt = lambda load: "/".join(f"{x:.1f}" for x in load)  # noqa: E731
        print(
            f"| {solver} | {first:.1f} | {second:.1f} | {first - second:.1f} | {cpu1:.1f} | "
            f"{cpu2:.1f} | {cpu1 - cpu2:.1f} | {fmt(load0)} | {fmt(load1)} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
