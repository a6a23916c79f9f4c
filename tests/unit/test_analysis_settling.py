"""Where a run may stop: the zero-phase filter's end transient (analysis.filter_settling_time)
and the default end of the run that follows from it (simulation.run_extent).

A run's state up to a time does not depend on what comes later (the solvers step forward), so a
run cut short gives the same raw record up to its end; only the filter's backward pass sees the
record's end. These tests check that the settling time keeps that transient out of the analysed
samples, and that the default run ends there.
"""

from __future__ import annotations

import numpy as np
import pytest

from pantodyn.analysis import filter_settling_time, lowpass
from pantodyn.config import load_config
from pantodyn.constants import KMH
from pantodyn.simulation import run_extent


@pytest.mark.parametrize("order", [1, 2, 4, 8])
@pytest.mark.parametrize("cutoff_hz", [5.0, 20.0])
def test_filtering_a_record_cut_after_the_settling_time_changes_nothing_before(order, cutoff_hz):
    """Filter a noisy record (a contact-force-like signal: a mean, a few tones, white noise)
    whole and cut ``filter_settling_time`` after a point: up to the point the outputs agree to
    the settling tolerance (1e-6) of the signal's scale. The transient's start is at most about
    the signal's local jump at the cut, so 1e-6 of its range is the bound; 1e-5 allows for
    the padding of sosfiltfilt, which the pole-decay argument does not model."""
    dt = 2e-4
    t = np.arange(0.0, 6.0, dt)
    rng = np.random.default_rng(1)
    f = 120.0 + 40.0 * np.sin(2 * np.pi * 1.4 * t) + 15.0 * np.sin(2 * np.pi * 11.0 * t)
    f = f + 30.0 * rng.standard_normal(t.size)
    whole = lowpass(t, f, cutoff_hz, order)
    point = 3.0
    k_point = int(np.searchsorted(t, point, side="right"))
    k_end = int(np.searchsorted(t, point + filter_settling_time(cutoff_hz, order), side="right"))
    cut = lowpass(t[: k_end + 1], f[: k_end + 1], cutoff_hz, order)
    scale = np.ptp(f)
    err = np.max(np.abs(cut[:k_point] - whole[:k_point])) / scale
    assert err < 1e-5, err
    # and it is not loose by orders of magnitude: a quarter of the time leaves a visible error
    k_short = int(
        np.searchsorted(t, point + 0.25 * filter_settling_time(cutoff_hz, order), side="right")
    )
    short = lowpass(t[: k_short + 1], f[: k_short + 1], cutoff_hz, order)
    assert np.max(np.abs(short[:k_point] - whole[:k_point])) / scale > 1e-5


def test_settling_time_formula():
    """ln(1e6) / (sin(pi/2n) 2 pi fc): 0.287 s at 20 Hz, order 4; inversely with the cut-off."""
    assert filter_settling_time(20.0, 4) == pytest.approx(
        np.log(1e6) / (np.sin(np.pi / 8) * 2 * np.pi * 20.0), rel=1e-12
    )
    assert filter_settling_time(5.0, 4) == pytest.approx(4 * filter_settling_time(20.0, 4))
    with pytest.raises(ValueError):
        filter_settling_time(0.0, 4)


def test_default_run_ends_when_the_section_is_settled():
    """en50318-2002 at 300 km/h: section 220..330 m, the run ends 0.287 s x 83.3 m/s past it."""
    cfg = load_config("en50318-2002")
    x0, x1, window = run_extent(cfg)
    v = cfg.simulation.speed_kmh * KMH
    assert x0 == 0.0
    assert window == (220.0, 330.0)
    assert x1 == pytest.approx(330.0 + v * filter_settling_time(20.0, 4), rel=1e-12)


def test_explicit_end_and_the_last_support_cap():
    cfg = load_config("en50318-2002", overrides={"simulation.end_x": 550.0})
    assert run_extent(cfg)[1] == 550.0
    # a section ending at the last support: the run ends there (the line's end)
    cfg = load_config("en50318-2002", overrides={"analysis.spans": [9, 10]})
    assert run_extent(cfg)[1] == 550.0


def test_a_train_runs_until_its_last_pantograph_has_settled():
    cfg = load_config(
        "en50318-2002", overrides={"train.pantograph_offsets": [0.0, 40.0], "line.spans": 12}
    )
    _, x1, window = run_extent(cfg)
    v = cfg.simulation.speed_kmh * KMH
    assert x1 == pytest.approx(window[1] + 40.0 + v * filter_settling_time(20.0, 4))


def test_a_train_whose_leading_pantograph_starts_late_is_told_so():
    """The default start puts the last pantograph at the first support: with 200 m of train the
    leading one starts 20 m before the section (one pantograph: 220 m), and the run says so."""
    import warnings

    from pantodyn.simulation import ShortRunIn, _note_short_run_in

    cfg = load_config("en50318-2002", overrides={"train.pantograph_offsets": [0.0, 200.0]})
    x0, _, window = run_extent(cfg)
    with pytest.warns(ShortRunIn, match=r"starts 20 m before the analysis section .* 220 m"):
        _note_short_run_in(cfg, x0, window, 0.0)
    one = load_config("en50318-2002")
    with warnings.catch_warnings():
        warnings.simplefilter("error", ShortRunIn)
        _note_short_run_in(one, *run_extent(one)[::2], 0.0)
