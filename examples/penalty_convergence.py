"""Penalty contact converging to displacement compatibility as the stiffness grows: a figure.

Uses the set-up of tests/verification/test_dynamics_penalty.py (EN 50318 line cut to two spans,
150 km/h, dt = 0.1 ms) and draws the largest difference of the 20 Hz contact force between the
penalty law and the compatibility law against the penalty stiffness, with the 1/k slope.
Writes docs/img/penalty_convergence.png. Usage::

    python examples/penalty_convergence.py [--out docs/img/penalty_convergence.png]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from pantodyn.contact import CompatibilityContact, PenaltyContact  # noqa: E402
from verification.test_dynamics_penalty import line, run  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/img/penalty_convergence.png")
    args = ap.parse_args()
    st, pan = line()
    ref, _, _ = run(st, pan, CompatibilityContact())
    ks = np.array([1e4, 3e4, 1e5, 3e5, 1e6, 3e6, 1e7])
    diff = []
    for k in ks:
        g, _, _ = run(st, pan, PenaltyContact(k))
        diff.append(float(np.abs(g - ref).max()))
        print(f"k = {k:.0e} N/m: max |F_penalty - F_compatibility| (20 Hz) = {diff[-1]:.4g} N")
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    ax.loglog(ks, diff, "o-", label="penalty vs compatibility, 20 Hz force")
    ax.loglog(ks, diff[0] * ks[0] / ks, "k--", lw=0.8, label="slope 1/k")
    ax.set_xlabel("penalty stiffness k [N/m]")
    ax.set_ylabel("largest difference of the 20 Hz contact force [N]")
    ax.set_title("Penalty contact tends to displacement compatibility", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=130, bbox_inches="tight")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
