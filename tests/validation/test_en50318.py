"""EN 50318:2002 validation of the en50318-2002 preset: the `pantodyn validate` run, in CI.

The preset is not tuned to pass (its inputs are provisional: shared/reference/en50318.md s.2).
Which cells fail, by how much and what moves them is documented in docs/validation.md. This test
checks that the validation runs end to end and reports honestly (exit code, JSON cells, ranges);
``test_every_cell_passes`` states the goal and is an expected failure until the model meets it
(strict: once it passes, the marker must go).
"""

from __future__ import annotations

import json

import pytest

from pantodyn.cli import main
from pantodyn.standards import EN50318_2002

#: the 16 numbers of docs/validation.md, table "The check (preset as it is)" (column pantodyn,
#: as printed there: 2 decimals). A deliberate physics change updates this table and the docs'
#: in the same commit, saying why; anything else that moves them is a regression.
RECORDED = {
    250.0: {
        "mean": 118.86,
        "std": 32.16,
        "stat_max": 215.35,
        "stat_min": 22.37,
        "max": 191.92,
        "min": 57.82,
        "uplift_max_mm": 41.35,
        "loss_pct": 0.13,
    },
    300.0: {
        "mean": 118.39,
        "std": 45.36,
        "stat_max": 254.49,
        "stat_min": -17.70,
        "max": 237.54,
        "min": 41.40,
        "uplift_max_mm": 42.34,
        "loss_pct": 4.86,
    },
}
#: 0.5 %: half the project's accuracy criterion (pantodyn.accuracy: 1 % of each statistic,
#: Fm-3σ 1 % of Fm, loss 0.1 point), so a change that moves a statistic by half of what the
#: numerics are allowed to err is seen; round-off (another summation order, the compiled loop
#: against the Python one) moves them by ~1e-8 and the docs' rounding by <= 0.005 (0.02 % of the
#: smallest force, 22.39 N). Fm-3σ crosses zero between the speeds, so its tolerance is 0.5 % of
#: Fm; the loss of contact is a share of time, so its tolerance is 0.05 percentage points.
RELATIVE = 0.005
LOSS_POINTS = 0.05

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def validation(tmp_path_factory):
    out = tmp_path_factory.mktemp("validate")
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["validate", "en50318-2002", "--json", "-o", str(out)])
    return code, json.loads(buf.getvalue()), out


def test_validation_reports_every_cell(validation):
    code, cells, out = validation
    assert {(c["speed_kmh"], c["statistic"]) for c in cells} == {
        (float(v), k) for v, ranges in EN50318_2002.items() for k in ranges
    }
    for c in cells:
        lo, hi = c["range"]
        assert (lo, hi) == EN50318_2002[int(c["speed_kmh"])][c["statistic"]]
        assert c["pass"] == (lo - 1e-9 <= c["value"] <= hi + 1e-9)
    # exit code 0 only if every cell passes
    assert (code == 0) == all(c["pass"] for c in cells)
    assert (out / "result_250kmh.nc").is_file() and (out / "result_300kmh.nc").is_file()


def test_statistics_are_physical(validation):
    # bounds any faithful model must meet, whatever its inputs: the mean contact force over a
    # section equals the static uplift (120 N) up to the frame spring's share of the mean head
    # height (50 N/m x a few cm) and inertial terms that average out: 10 % is generous
    _, cells, _ = validation
    by = {(c["speed_kmh"], c["statistic"]): c["value"] for c in cells}
    for v in (250.0, 300.0):
        assert 108.0 <= by[(v, "mean")] <= 132.0
        assert by[(v, "std")] > 0
        assert by[(v, "stat_max")] > by[(v, "max")] * 0.8
        assert 0.0 < by[(v, "uplift_max_mm")] < 200.0
        assert 0.0 <= by[(v, "loss_pct")] <= 100.0
    # the force varies more at the higher speed
    assert by[(300.0, "std")] > by[(250.0, "std")]


@pytest.mark.xfail(
    strict=True,
    raises=AssertionError,  # the failing cells, not a crash of the run
    reason="cells fail with the provisional preset: docs/validation.md",
)
def test_every_cell_passes(validation):
    _, cells, _ = validation
    failing = [
        f"{c['statistic']}@{c['speed_kmh']:g}={c['value']:.2f}" for c in cells if not c["pass"]
    ]
    assert not failing, "failing cells: " + ", ".join(failing)


def test_the_16_numbers_are_the_ones_in_docs_validation(validation):
    _, cells, _ = validation
    by = {(c["speed_kmh"], c["statistic"]): c["value"] for c in cells}
    moved = []
    for speed, recorded in RECORDED.items():
        for key, value in recorded.items():
            got = by[(speed, key)]
            if key == "loss_pct":
                tol = LOSS_POINTS
            elif key == "stat_min":
                tol = RELATIVE * abs(recorded["mean"])
            else:
                tol = RELATIVE * abs(value)
            if not abs(got - value) <= tol:
                moved.append(f"{key}@{speed:g} = {got:.4f} (docs {value:.2f}, tol {tol:.3g})")
    assert not moved, "moved from docs/validation.md: " + "; ".join(moved)
