"""The project's accuracy criterion (pantodyn.accuracy): each statistic's error in units of its
tolerance, and the converged references it is measured against."""

from __future__ import annotations

import pytest

from pantodyn.accuracy import (
    CONVERGED,
    CRITERION_KEYS,
    criterion_errors,
    within_criterion,
)
from pantodyn.config import preset_names

REF = CONVERGED[("en50318-b-free", 300.0)]["statistics"]


def test_the_reference_meets_itself():
    assert all(e == 0.0 for e in criterion_errors(REF, REF).values())
    assert within_criterion(REF, REF)


@pytest.mark.parametrize("key", [k for k in CRITERION_KEYS if k not in ("stat_min", "loss_pct")])
def test_one_percent_of_its_own_value_is_one_unit(key):
    moved = dict(REF, **{key: REF[key] * 1.01})
    assert criterion_errors(moved, REF)[key] == pytest.approx(1.0)
    assert within_criterion(dict(REF, **{key: REF[key] * 1.009}), REF)
    assert not within_criterion(dict(REF, **{key: REF[key] * 1.011}), REF)


def test_fm_minus_3_sigma_is_measured_against_the_mean():
    # 1 % of Fm = 1.167 N, whatever the size of Fm-3σ itself
    moved = dict(REF, stat_min=REF["stat_min"] + 0.01 * REF["mean"])
    assert criterion_errors(moved, REF)["stat_min"] == pytest.approx(1.0)


def test_loss_of_contact_is_measured_in_percentage_points():
    moved = dict(REF, loss_pct=REF["loss_pct"] + 0.1)
    assert criterion_errors(moved, REF)["loss_pct"] == pytest.approx(1.0)
    assert not within_criterion(dict(REF, loss_pct=REF["loss_pct"] + 0.11), REF)


def test_every_reference_is_complete_and_names_a_preset_and_its_source():
    for (preset, speed), ref in CONVERGED.items():
        assert preset in preset_names()
        assert 0 < speed < 438  # below the contact wire's wave speed of the presets [km/h]
        assert set(ref["statistics"]) == set(CRITERION_KEYS)
        assert ref["source"].strip()
