"""Speed of the EN 50318:2002 reference case, per solver (the first benchmark's entry point).

Usage::

    python benchmarks/bench_en50318.py [--speed 300] [--solvers ...] [--set section.key=value ...]

The same table as ``bench_speed.py`` (wall time of build + statics, basis, dynamics and
post-processing, CPU time, real-time factor, largest statistic difference from direct-newmark),
for every solver by default; any option of ``bench_speed.py`` works here too.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_speed  # noqa: E402

if __name__ == "__main__":
    if not any(a.startswith("--solvers") for a in sys.argv[1:]):
        sys.argv += ["--solvers", "direct-newmark,modal-newmark,modal-rk4"]
    bench_speed.main()
