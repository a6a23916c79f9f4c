"""The project's one accuracy criterion, and the converged solutions it is measured against.

"Within tolerance of the converged solution" (every default of the numerics is the cheapest
setting that meets it, by measurement: docs/performance.md):

- mean, σ, Fm+3σ, actual max and min within 1 % of their own converged value;
- Fm-3σ within 1 % of Fm (it is near zero, where a relative error means nothing);
- uplift at the steady arms within 1 %;
- loss of contact within 0.1 percentage points (a small share of time).

:func:`criterion_errors` gives each statistic's error in units of its tolerance (<= 1: within).
The converged references are data with their source, like the presets:

- ``en50318-b-free`` at 250 and 300 km/h: an independent code, converged in dt and h
  (shared/reference/independent-reference.md);
- ``en50318-2002`` at 300 km/h: pantodyn's own direct refinement study, the finest run
  (HHT-alpha -0.05, dt 0.03125 ms, h 0.0625 m; docs/validation.md, data
  docs/data/direct_convergence_hht.json);
- ``en50318-b-free`` at 350 km/h: the same study at 350 km/h, the finest run (dt 0.015625 ms,
  h 0.0625 m; data docs/data/direct_convergence_hht_350_b_free.json). ``en50318-2002`` at
  350 km/h has none: its statistics still move by up to 0.9 % (the minimum near zero by 3 N)
  from h 0.125 to 0.0625 m, and at h 0.03125 m the contact chatters (docs/validation.md).
"""

from __future__ import annotations

from collections.abc import Mapping

#: the statistics of a run the criterion covers (keys of ``Result.statistics``)
CRITERION_KEYS = ("mean", "std", "stat_max", "stat_min", "max", "min", "uplift_max_mm", "loss_pct")

#: short column labels of the statistics, for tables
SHORT_LABELS = {
    "mean": "mean",
    "std": "σ",
    "stat_max": "Fm+3σ",
    "stat_min": "Fm-3σ",
    "max": "max",
    "min": "min",
    "uplift_max_mm": "uplift",
    "loss_pct": "loss",
}

#: relative tolerance of the force statistics and the uplift [-]
RELATIVE = 0.01
#: tolerance of Fm-3σ, as a share of the mean force Fm [-]
STAT_MIN_OF_MEAN = 0.01
#: tolerance of the loss of contact [percentage points]
LOSS_POINTS = 0.1

#: converged statistics by (preset, speed [km/h]), each with its source
CONVERGED = {
    ("en50318-b-free", 250.0): {
        "statistics": {
            "mean": 118.3,
            "std": 30.7,
            "stat_max": 210.4,
            "stat_min": 26.2,
            "max": 184.9,
            "min": 58.6,
            "uplift_max_mm": 54.1,
            "loss_pct": 0.60,
        },
        "source": "shared/reference/independent-reference.md (h 0.125 m, dt 0.125 ms, an "
        "independent code)",
    },
    ("en50318-b-free", 300.0): {
        "statistics": {
            "mean": 116.7,
            "std": 31.9,
            "stat_max": 212.4,
            "stat_min": 21.0,
            "max": 192.6,
            "min": 54.3,
            "uplift_max_mm": 65.7,
            "loss_pct": 1.63,
        },
        "source": "shared/reference/independent-reference.md (h 0.125 m, dt 0.0625 ms, an "
        "independent code)",
    },
    ("en50318-2002", 300.0): {
        "statistics": {
            "mean": 118.60,
            "std": 45.45,
            "stat_max": 254.94,
            "stat_min": -17.74,
            "max": 237.87,
            "min": 41.44,
            "uplift_max_mm": 42.34,
            "loss_pct": 4.90,
        },
        "source": "pantodyn direct refinement study, finest run: HHT-alpha -0.05, dt 0.03125 ms, "
        "h 0.0625 m (docs/validation.md)",
    },
    ("en50318-b-free", 350.0): {
        "statistics": {
            "mean": 117.40,
            "std": 38.84,
            "stat_max": 233.92,
            "stat_min": 0.89,
            "max": 242.20,
            "min": 32.31,
            "uplift_max_mm": 78.01,
            "loss_pct": 6.83,
        },
        "source": "pantodyn direct refinement study at 350 km/h, finest run: HHT-alpha -0.05, "
        "dt 0.015625 ms, h 0.0625 m (docs/validation.md; halving h from 0.125 m moves every "
        "statistic by <= 0.1 % but the minimum, 1.0 %; data "
        "docs/data/direct_convergence_hht_350_b_free.json)",
    },
}


def criterion_errors(stats: Mapping[str, float], reference: Mapping[str, float]) -> dict:
    """Each statistic's error against ``reference`` in units of its tolerance (<= 1: within).

    Parameters
    ----------
    stats, reference : mappings with the keys of :data:`CRITERION_KEYS` — forces [N], uplift
        [mm], loss of contact [%]
    """
    out = {}
    for key in CRITERION_KEYS:
        a, b = float(stats[key]), float(reference[key])
        if key == "loss_pct":
            out[key] = abs(a - b) / LOSS_POINTS
        elif key == "stat_min":
            out[key] = abs(a - b) / (STAT_MIN_OF_MEAN * abs(float(reference["mean"])))
        else:
            out[key] = abs(a - b) / (RELATIVE * abs(b))
    return out


def within_criterion(stats: Mapping[str, float], reference: Mapping[str, float]) -> bool:
    """Whether every statistic is within its tolerance of the reference."""
    return max(criterion_errors(stats, reference).values()) <= 1.0
