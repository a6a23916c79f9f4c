"""Acceptance ranges of standards, and published results to compare with (data only).

EN 50318:2002 ranges: confirmed by two independent sources (shared/reference/en50318.md s.1);
the seed paper's Table 2 prints the same ranges. The seed's own results are for comparison,
never a gate.
"""

from __future__ import annotations

#: statistic key -> (label, unit)
STATISTIC_LABELS = {
    "mean": ("mean contact force Fm", "N"),
    "std": ("standard deviation", "N"),
    "stat_max": ("statistical maximum Fm + 3 sigma", "N"),
    "stat_min": ("statistical minimum Fm - 3 sigma", "N"),
    "max": ("actual maximum", "N"),
    "min": ("actual minimum", "N"),
    "uplift_max_mm": ("maximum uplift at support", "mm"),
    "loss_pct": ("loss of contact", "%"),
}

#: EN 50318:2002 reference-model acceptance ranges, by speed [km/h]
EN50318_2002 = {
    250: {
        "mean": (110.0, 120.0),
        "std": (26.0, 31.0),
        "stat_max": (190.0, 210.0),
        "stat_min": (20.0, 40.0),
        "max": (175.0, 210.0),
        "min": (50.0, 75.0),
        "uplift_max_mm": (48.0, 55.0),
        "loss_pct": (0.0, 0.0),
    },
    300: {
        "mean": (110.0, 120.0),
        "std": (32.0, 40.0),
        "stat_max": (210.0, 230.0),
        "stat_min": (-5.0, 20.0),
        "max": (190.0, 225.0),
        "min": (30.0, 55.0),
        "uplift_max_mm": (55.0, 65.0),
        "loss_pct": (0.0, 0.0),
    },
}

#: Chen, Yang & Yang (2017), Table 2: their results for the EN 50318 reference model
SEED_TABLE2 = {
    300: {
        "mean": 115.85,
        "std": 32.84,
        "stat_max": 214.37,
        "stat_min": 17.33,
        "max": 213.47,
        "min": 41.48,
        "uplift_max_mm": 61.77,
        "loss_pct": 0.0,
    },
    250: {
        "mean": 117.41,
        "std": 26.33,
        "stat_max": 196.4,
        "stat_min": 38.42,
        "max": 181.95,
        "min": 57.58,
        "uplift_max_mm": 54.5,
        "loss_pct": 0.0,
    },
}


def validation_cells(statistics_by_speed: dict) -> list[dict]:
    """Cells of the EN 50318:2002 check: one per speed and statistic.

    Each cell: ``{"speed_kmh", "statistic", "range": [lo, hi], "value", "pass"}`` (plus the
    seed's value as ``"seed"`` for comparison).
    """
    cells = []
    for speed, stats in statistics_by_speed.items():
        ranges = EN50318_2002[int(speed)]
        for key, (lo, hi) in ranges.items():
            value = float(stats[key])
            ok = bool(lo - 1e-9 <= value <= hi + 1e-9)
            cells.append(
                {
                    "speed_kmh": float(speed),
                    "statistic": key,
                    "range": [lo, hi],
                    "value": value,
                    "pass": ok,
                    "seed": SEED_TABLE2.get(int(speed), {}).get(key),
                }
            )
    return cells
