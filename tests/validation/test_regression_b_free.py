"""Regression guard of the whole model: the independent reference case (the ``en50318-b-free``
preset) at the presets' default numerics against its converged statistics, in CI.

``pantodyn.accuracy.CONVERGED[("en50318-b-free", v)]`` holds the converged statistics of an
independent code (shared/reference/independent-reference.md) at 250 and 300 km/h;
:func:`pantodyn.accuracy.criterion_errors` gives each statistic's error in units of the
project's tolerance (1 % of the statistic; Fm-3σ: 1 % of Fm; loss of contact: 0.1 percentage
points). Every error must be <= 1: a change that moves any statistic of the whole model by more
than the accuracy criterion fails here. Run with the preset's solver ('auto': direct-imex) and
with direct-newmark, the reference, which must meet the criterion at its own defaults too
(about 5-10 s a run, compiled loop, HHT-alpha -0.05, dt 0.2 ms, h 0.2 m).
"""

from __future__ import annotations

import pytest

from pantodyn.accuracy import CONVERGED, CRITERION_KEYS, SHORT_LABELS, criterion_errors
from pantodyn.simulation import simulate

pytestmark = pytest.mark.slow

PRESET = "en50318-b-free"


@pytest.mark.parametrize("solver", [None, "direct-newmark"], ids=["preset", "direct-newmark"])
@pytest.mark.parametrize("speed", [250.0, 300.0], ids=["250kmh", "300kmh"])
def test_b_free_meets_the_accuracy_criterion_against_the_independent_reference(speed, solver):
    reference = CONVERGED[(PRESET, speed)]
    result = simulate(PRESET, speed_kmh=speed, solver=solver)
    errors = criterion_errors(result.statistics, reference["statistics"])
    failing = {k: e for k, e in errors.items() if not e <= 1.0}
    table = "; ".join(
        f"{SHORT_LABELS[k]} {result.statistics[k]:.3f} vs {reference['statistics'][k]:g} "
        f"({errors[k]:.2f} tolerances)"
        for k in CRITERION_KEYS
    )
    assert not failing, (
        f"{PRESET} at {speed:g} km/h ({result.solver_settings['solver']}) is outside the "
        "accuracy criterion in "
        f"{', '.join(SHORT_LABELS[k] for k in failing)} against {reference['source']}: {table}"
    )
