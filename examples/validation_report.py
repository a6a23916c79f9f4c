"""Markdown tables for docs/validation.md from the sensitivity study's JSON.

Usage::

    python examples/validation_report.py [docs/data/en50318_sensitivity.json]
"""

from __future__ import annotations

import json
import sys

from pantodyn.standards import EN50318_2002, SEED_TABLE2, STATISTIC_LABELS

KEYS = list(STATISTIC_LABELS)


def main() -> None:
    path = sys.argv[1] if len(sys.argv) > 1 else "docs/data/en50318_sensitivity.json"
    data = json.load(open(path))
    print("### The check (preset as it is)\n")
    print("| statistic | km/h | EN 50318 range | pantodyn | | seed Table 2 |")
    print("|---|---|---|---|---|---|")
    for speed in (250, 300):
        base = data.get(f"baseline@{speed}")
        if not base or "statistics" not in base:
            continue
        for k in KEYS:
            lo, hi = EN50318_2002[speed][k]
            v = base["statistics"][k]
            ok = "PASS" if lo - 1e-9 <= v <= hi + 1e-9 else "FAIL"
            label, unit = STATISTIC_LABELS[k]
            print(
                f"| {label} [{unit}] | {speed} | {lo:g} - {hi:g} | {v:.2f} | {ok} | "
                f"{SEED_TABLE2[speed][k]:.2f} |"
            )
    for speed in (250, 300):
        print(f"\n### Sensitivity at {speed} km/h (change from the preset)\n")
        print("| case | " + " | ".join(KEYS) + " | cells failing |")
        print("|---|" + "---|" * (len(KEYS) + 1))
        base = data.get(f"baseline@{speed}", {}).get("statistics")
        for key, res in data.items():
            if not key.endswith(f"@{speed}"):
                continue
            name = res["case"]
            if "statistics" not in res:
                print(f"| {name}: {res['description']} | {res.get('error', '')} |")
                continue
            st = res["statistics"]
            fails = sum(
                not (EN50318_2002[speed][k][0] - 1e-9 <= st[k] <= EN50318_2002[speed][k][1] + 1e-9)
                for k in KEYS
            )
            cells = []
            for k in KEYS:
                if base is None or name == "baseline":
                    cells.append(f"{st[k]:.1f}")
                else:
                    cells.append(f"{st[k]:.1f} ({st[k] - base[k]:+.1f})")
            print(f"| {name}: {res['description']} | " + " | ".join(cells) + f" | {fails} |")


if __name__ == "__main__":
    main()
