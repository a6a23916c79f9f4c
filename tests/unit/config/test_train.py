"""The [train] section (several pantographs): defaults, the one-line errors, the run's extent."""

from __future__ import annotations

import pytest

from pantodyn.analysis import filter_settling_time
from pantodyn.config import ConfigError, load_config
from pantodyn.simulation import check_run, run_extent


def test_default_is_one_pantograph():
    cfg = load_config("en50318-2002")
    assert cfg.train.pantograph_offsets == [0.0]
    assert cfg.train.pantographs is None
    assert cfg.train_pantographs == [cfg.pantograph]
    # one pantograph: from the first support until the filter has settled past the section
    # (tests/unit/test_analysis_settling.py); no train length added
    x0, x1, window = run_extent(cfg)
    assert x0 == 0.0
    assert x1 == pytest.approx(window[1] + 300.0 / 3.6 * filter_settling_time(20.0, 4))


@pytest.mark.parametrize(
    "value, words",
    [
        ([1.0], "the first (the leading pantograph) must be 0.0 m"),
        ([], "the first (the leading pantograph) must be 0.0 m"),
        ([0.0, -5.0], "must be strictly increasing"),
        ([0.0, 20.0, 20.0], "must be strictly increasing"),
        ("200", "train.pantograph_offsets"),
    ],
)
def test_bad_offsets_are_one_line_errors(value, words):
    with pytest.raises(ConfigError) as err:
        load_config("en50318-2002", {"train.pantograph_offsets": value})
    text = str(err.value)
    assert "train.pantograph_offsets" in text and words in text and "\n" not in text


def test_pantographs_need_one_per_offset():
    with pytest.raises(ConfigError, match=r"train.pantographs has 1 entries: needs 2"):
        load_config(
            "en50318-2002",
            {
                "train.pantograph_offsets": [0.0, 100.0],
                "train.pantographs": [{"masses": [7.0], "stiffness": [4200.0], "damping": [10.0]}],
            },
        )
    with pytest.raises(ConfigError, match="train.pantographs"):  # each a [pantograph] section
        load_config(
            "en50318-2002",
            {"train.pantograph_offsets": [0.0], "train.pantographs": [{"masses": [-1.0]}]},
        )


def test_a_check_across_a_train_pantographs_fields_names_where_it_is():
    # the per-mass lists' lengths are checked across fields; in the model list the message
    # names the entry, not [pantograph]
    one = {"masses": [7.2, 15.0], "stiffness": [4200.0, 50.0], "damping": [10.0, 90.0]}
    bad = {"masses": [7.2], "stiffness": [4200.0, 50.0], "damping": [10.0, 90.0]}
    with pytest.raises(ConfigError) as info:
        load_config(
            "en50318-2002",
            {"train.pantograph_offsets": [0.0, 20.0], "train.pantographs": [one, bad]},
        )
    text = str(info.value)
    assert "train.pantographs[1].stiffness = [4200.0, 50.0]" in text and "\n" not in text
    with pytest.raises(ConfigError, match=r"error: pantograph\.stiffness = \[4200.0, 50.0\]"):
        load_config("en50318-2002", {"pantograph.masses": [7.2]})


def test_each_pantograph_model_is_its_own():
    cfg = load_config(
        "en50318-2002",
        {
            "train.pantograph_offsets": [0.0, 100.0],
            "train.pantographs": [{"static_uplift_force": 100.0}, {"static_uplift_force": 90.0}],
        },
    )
    assert [p.static_uplift_force for p in cfg.train_pantographs] == [100.0, 90.0]


def test_a_train_starts_on_the_line_and_passes_the_section():
    cfg = load_config("en50318-2002", {"train.pantograph_offsets": [0.0, 200.0]})
    # the last pantograph starts at the first support, the leading one 200 m on
    assert run_extent(cfg)[:2] == (200.0, 550.0)
    check_run(cfg)


@pytest.mark.parametrize("offsets", [[0.0, 221.0], [0.0, 100.0, 300.0]])
def test_a_line_too_short_for_the_train_is_a_one_line_error(offsets):
    cfg = load_config("en50318-2002", {"train.pantograph_offsets": offsets})
    with pytest.raises(ConfigError) as err:
        check_run(cfg)
    text = str(err.value)
    assert text.startswith(f"train.pantograph_offsets = {offsets}") and "\n" not in text
