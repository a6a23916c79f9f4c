"""Checks shared by test_fastmodal.py and test_fastdirect.py: a run with the compiled time loop
against the same run with the Python loop (``simulation.compiled = false``)."""

from __future__ import annotations

import types

import numpy as np
import pytest

import pantodyn
from pantodyn.simulation import simulate
from tolerances import COMPILED_LOOP_RTOL

RECORDS = (
    "time",
    "contact_force",
    "contact_impulse",
    "contact_force_step_mean",
    "pantograph_displacement",
    "support_uplift",
)


def hht(alpha):
    """The overrides of HHT-alpha's integrator with this alpha."""
    return ["simulation.integrator='hht-alpha'", f"simulation.hht_alpha={alpha!r}"]


def sliced(result, stop):
    """The records of a Result up to (not including) step ``stop``, for assert_records_agree."""
    return types.SimpleNamespace(
        in_contact=result.in_contact[:stop],
        **{key: getattr(result, key)[:stop] for key in RECORDS},
    )


def max_record_difference(a, b):
    """The largest difference of a's records from b's, each relative to b's scale (as in
    assert_records_agree)."""
    out = 0.0
    for key in RECORDS:
        scale = np.max(np.abs(getattr(b, key)))
        if key == "contact_impulse":
            scale = np.max(np.abs(b.contact_force)) * (b.time[1] - b.time[0])
        out = max(out, np.max(np.abs(getattr(a, key) - getattr(b, key))) / scale)
    return float(out)


def run_pair(base, extra):
    """(compiled, python) Results of the en50318-2002 preset with ``base + extra``."""
    runs = {}
    for compiled in (True, False):
        cfg = pantodyn.load_config(
            "en50318-2002", base + extra + [f"simulation.compiled={str(compiled).lower()}"]
        )
        runs[compiled] = simulate(cfg)
    return runs[True], runs[False]


def assert_exercises_events_and_slack_droppers(slow):
    c = slow.counters
    assert c["contact_losses"] >= 1 and c["contact_regains"] >= 1
    assert c["max_slack_droppers"] >= 1
    assert c["node_crossings"] >= 1


def assert_records_agree(name, fast, slow, rtol=COMPILED_LOOP_RTOL):
    assert np.array_equal(fast.in_contact, slow.in_contact)
    for key in RECORDS:
        a, b = getattr(fast, key), getattr(slow, key)
        assert a.shape == b.shape, key
        scale = np.max(np.abs(b))
        if key == "contact_impulse":
            # an impulse enters the results only as P / dt added to the force: measure it on
            # the force's scale (its own maximum comes from a difference of velocities)
            scale = np.max(np.abs(slow.contact_force)) * (slow.time[1] - slow.time[0])
        diff = np.max(np.abs(a - b)) / scale
        assert diff <= rtol, f"{name}: {key} differs by {diff:.2e}"


def assert_constraint_measures_agree(fast, slow):
    a, b = fast.solver_settings, slow.solver_settings
    # the head is on the wire to round-off on both paths (test_dynamics_constraint's bound)
    assert a["max_constraint_error_m"] < 1e-12 and b["max_constraint_error_m"] < 1e-12
    assert a["max_constraint_drift_m"] == pytest.approx(
        b["max_constraint_drift_m"], rel=COMPILED_LOOP_RTOL
    )


def assert_statistics_agree(fast, slow):
    for key, value in slow.statistics.items():
        if isinstance(value, float):
            assert fast.statistics[key] == pytest.approx(value, rel=1e-8, abs=1e-12), key


def assert_agree_to_the_event_sensitivity(name, fast, slow, rtol=1e-7):
    """One slack-dropper iteration flipped by round-off: every other counter and the contact
    flags equal, the records within ``rtol`` of their scale (1e-7; a wrong term gives >=
    1e-6)."""
    assert fast.solver_settings["time_loop"] == "compiled"
    same = {k: v for k, v in slow.counters.items() if k != "dropper_iterations"}
    assert {k: fast.counters[k] for k in same} == same
    assert abs(fast.counters["dropper_iterations"] - slow.counters["dropper_iterations"]) <= 2
    assert_records_agree(name, fast, slow, rtol=rtol)


# -- the pairwise tests both modules run on their own ``pair`` fixture (imported there) --------
def test_the_run_exercises_events_and_slack_droppers(pair):
    _, (_, slow) = pair
    assert_exercises_events_and_slack_droppers(slow)


def test_counters_are_identical(pair):
    _, (fast, slow) = pair
    assert fast.counters == slow.counters


def test_records_agree_to_round_off(pair):
    name, (fast, slow) = pair
    assert_records_agree(name, fast, slow)


def test_constraint_measures_agree(pair):
    _, (fast, slow) = pair
    assert_constraint_measures_agree(fast, slow)


def test_statistics_agree(pair):
    _, (fast, slow) = pair
    assert_statistics_agree(fast, slow)
