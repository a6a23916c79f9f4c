"""EN 50318:2002 validation of the en50318-2002 preset: the `pantodyn validate` run, in CI.

The preset is not tuned to pass (its inputs are provisional: shared/reference/en50318.md s.2).
Which cells fail, by how much and what moves them is documented in docs/validation.md. This test
checks that the validation runs end to end and reports honestly (exit code, JSON cells, ranges);
``test_every_cell_passes`` states the goal and is an expected failure until the model meets it
(strict: once it passes, the marker must go). The check runs as a user runs it, with the
preset's solver ('auto': direct-imex); docs/validation.md's 16 numbers are the reference's
(direct-newmark), run here too, and the two must give the same verdict in every cell.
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


def _validate(out, *extra):
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["validate", "en50318-2002", "--json", "-o", str(out), *extra])
    return code, json.loads(buf.getvalue()), out


@pytest.fixture(scope="module")
def validation(tmp_path_factory):
    """The check as a user runs it: the preset's solver."""
    return _validate(tmp_path_factory.mktemp("validate"))


@pytest.fixture(scope="module")
def reference_validation(tmp_path_factory):
    """The check with the reference solver, whose numbers docs/validation.md records."""
    return _validate(tmp_path_factory.mktemp("validate_ref"), "--solver", "direct-newmark")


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


def test_the_16_numbers_are_the_ones_in_docs_validation(reference_validation):
    _, cells, _ = reference_validation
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


def test_the_presets_solver_gives_the_references_verdict_in_every_cell(
    validation, reference_validation
):
    # direct-imex (the preset's 'auto') against direct-newmark: the same PASS/FAIL in all 16
    # cells, and every statistic within the project's accuracy criterion of the reference's
    # (measured: at most 0.8 of a tolerance, the loss of contact at 300 km/h, 4.94 against
    # 4.86 %; each solver is within 0.4 of a tolerance of the converged solution there,
    # docs/imex.md), so a change that makes the default drift from the reference fails here
    from pantodyn.accuracy import criterion_errors

    _, cells, _ = validation
    _, ref_cells, _ = reference_validation
    key = lambda c: (c["speed_kmh"], c["statistic"])  # noqa: E731
    ref = {key(c): c for c in ref_cells}
    assert {key(c): c["pass"] for c in cells} == {k: c["pass"] for k, c in ref.items()}
    for v in (250.0, 300.0):
        got = {c["statistic"]: c["value"] for c in cells if c["speed_kmh"] == v}
        want = {c["statistic"]: c["value"] for c in ref_cells if c["speed_kmh"] == v}
        errors = criterion_errors(got, want)
        assert all(e <= 1.0 for e in errors.values()), (v, errors)
