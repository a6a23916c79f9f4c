"""Filter, analysis window and contact statistics (pantodyn.analysis)."""

import numpy as np
import pytest

from pantodyn.analysis import (
    STATISTICS_KEYS,
    analysis_window,
    centred_step_means,
    contact_statistics,
    lowpass,
    statistics_from_record,
)

DT = 2.5e-4  # [s]
FC = 20.0  # [Hz]


def _amplitude_phase(t, y, f):
    """Amplitude and phase [rad] of the f-Hz component of y, fitted by least squares."""
    basis = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)])
    (a_sin, a_cos), *_ = np.linalg.lstsq(basis, y, rcond=None)
    return np.hypot(a_sin, a_cos), np.arctan2(a_cos, a_sin)


def _middle(n):
    """The central half of a record, away from the filter's edge padding."""
    return slice(n // 4, 3 * n // 4)


@pytest.fixture
def time():
    return np.arange(0.0, 4.0, DT)


def test_lowpass_passes_5hz_with_zero_phase(time):
    y = lowpass(time, np.sin(2 * np.pi * 5.0 * time), cutoff_hz=FC, order=4)
    mid = _middle(time.size)
    amp, phase = _amplitude_phase(time[mid], y[mid], 5.0)
    assert abs(amp - 1.0) < 0.005
    assert abs(phase) < 1e-9  # zero phase lag: forward-backward filtering
    # and pointwise: the peak is where the input's peak is
    assert np.argmax(y[mid]) == np.argmax(np.sin(2 * np.pi * 5.0 * time[mid]))


@pytest.mark.parametrize("order", [2, 4])
def test_lowpass_attenuates_60hz_as_forward_backward_butterworth(time, order):
    f = 60.0
    y = lowpass(time, np.sin(2 * np.pi * f * time), cutoff_hz=FC, order=order)
    mid = _middle(time.size)
    amp, phase = _amplitude_phase(time[mid], y[mid], f)
    # two passes: amplitude ratio |H|^2 = 1 / (1 + (f/fc)^(2n)) of the analog Butterworth ...
    expected = 1.0 / (1.0 + (f / FC) ** (2 * order))
    assert amp == pytest.approx(expected, rel=0.01)
    # ... exactly so once the bilinear transform's frequency warping is included
    warp = np.tan(np.pi * f * DT) / np.tan(np.pi * FC * DT)
    assert amp == pytest.approx(1.0 / (1.0 + warp ** (2 * order)), rel=1e-4)
    assert abs(phase) < 1e-6


def test_lowpass_filters_columns_independently(time):
    cols = np.column_stack([np.sin(2 * np.pi * 5.0 * time), np.sin(2 * np.pi * 60.0 * time)])
    out = lowpass(time, cols)
    assert out.shape == cols.shape
    np.testing.assert_allclose(out[:, 0], lowpass(time, cols[:, 0]))
    np.testing.assert_allclose(out[:, 1], lowpass(time, cols[:, 1]))


def test_lowpass_keeps_a_constant(time):
    np.testing.assert_allclose(lowpass(time, np.full(time.size, 120.0)), 120.0, rtol=1e-10)


def test_lowpass_rejects_nonuniform_step(time):
    t = time.copy()
    t[100:] += 0.3 * DT
    with pytest.raises(ValueError, match="uniform time step"):
        lowpass(t, np.zeros_like(t))


@pytest.mark.parametrize(
    ("t", "y", "kwargs", "match"),
    [
        (np.arange(10.0)[::-1], np.zeros(10), {}, "increasing"),
        (np.arange(0, 1, DT), np.zeros(5), {}, "shape"),
        (np.arange(0, 1, DT), np.zeros(4000), {"cutoff_hz": 3000.0}, "Nyquist"),
        (np.arange(0, 1, DT), np.full(4000, np.nan), {}, "non-finite"),
        (np.arange(0, 5 * DT, DT), np.zeros(5), {}, "too short"),
    ],
)
def test_lowpass_errors(t, y, kwargs, match):
    with pytest.raises(ValueError, match=match):
        lowpass(t, y, **kwargs)


# --- analysis window ---------------------------------------------------------------------------

SUPPORTS_10 = 55.0 * np.arange(11)


def test_window_default_is_the_two_central_spans_of_ten():
    assert analysis_window(SUPPORTS_10, []) == (SUPPORTS_10[4], SUPPORTS_10[6])
    assert analysis_window(SUPPORTS_10, [5, 6]) == (220.0, 330.0)


def test_window_odd_and_single_span():
    supports_5 = 60.0 * np.arange(6)
    assert analysis_window(supports_5, ()) == (120.0, 240.0)  # central span 3 and span 4
    assert analysis_window([0.0, 55.0], ()) == (0.0, 55.0)
    assert analysis_window(SUPPORTS_10, [3]) == (110.0, 165.0)
    assert analysis_window(SUPPORTS_10, [8, 6, 7]) == (275.0, 440.0)


@pytest.mark.parametrize(
    ("spans", "match"),
    [([0], "out of range"), ([11], "out of range"), ([4, 6], "contiguous"), ([5, 5], "repeats")],
)
def test_window_rejects_bad_spans(spans, match):
    with pytest.raises(ValueError, match=match):
        analysis_window(SUPPORTS_10, spans)


def test_window_rejects_bad_supports():
    with pytest.raises(ValueError, match="increasing"):
        analysis_window([0.0, 55.0, 50.0], [1])


# --- statistics ----------------------------------------------------------------------------------


def _record(nt=20001, x_end=550.0):
    position = np.linspace(0.0, x_end, nt)
    supports = SUPPORTS_10
    return position, supports, np.zeros((nt, supports.size)), np.ones(nt, dtype=bool)


def test_statistics_of_known_signal():
    position, supports, uplift, contact = _record()
    window = (220.0, 330.0)
    inside = (position >= window[0]) & (position <= window[1])
    # square wave of +-30 N about 115 N inside (population sigma 30 N), 500 N outside
    wave = np.where(np.arange(int(inside.sum())) % 2 == 0, 30.0, -30.0)
    force = np.full(position.size, 500.0)
    force[inside] = 115.0 + wave
    force[np.flatnonzero(inside)[10]] = 170.0  # one known maximum
    force[np.flatnonzero(inside)[11]] = 60.0  # and minimum
    stats = contact_statistics(position, force, force, contact, uplift, supports, window)
    assert tuple(stats) == STATISTICS_KEYS
    assert all(isinstance(v, float) for v in stats.values())
    f_in = force[inside]
    assert stats["mean"] == pytest.approx(f_in.mean(), rel=1e-12)
    assert stats["std"] == pytest.approx(np.sqrt(np.mean((f_in - f_in.mean()) ** 2)), rel=1e-12)
    assert stats["std"] == pytest.approx(30.0, rel=0.01)
    assert stats["stat_max"] == pytest.approx(stats["mean"] + 3 * stats["std"])
    assert stats["stat_min"] == pytest.approx(stats["mean"] - 3 * stats["std"])
    assert stats["max"] == 170.0
    assert stats["min"] == 60.0
    assert stats["loss_pct"] == 0.0


def test_statistics_sine_population_sigma():
    position, supports, uplift, contact = _record()
    # whole periods inside the window: sigma = A / sqrt(2) with ddof = 0
    window = (0.0, 550.0)
    phase = 2 * np.pi * 25 * np.arange(position.size - 1) / (position.size - 1)
    force = np.append(110.0 + 20.0 * np.sin(phase), 110.0)
    stats = contact_statistics(position, force, force, contact, uplift, supports, window)
    assert stats["mean"] == pytest.approx(110.0, abs=1e-3)
    assert stats["std"] == pytest.approx(20.0 / np.sqrt(2), rel=1e-4)
    assert stats["max"] == pytest.approx(130.0, rel=1e-6)
    assert stats["min"] == pytest.approx(90.0, rel=1e-6)


def test_loss_of_contact_share_uses_raw_force_and_contact_flag():
    position, supports, uplift, contact = _record(nt=11001)
    window = (220.0, 330.0)
    inside = np.flatnonzero((position >= window[0]) & (position <= window[1]))
    raw = np.full(position.size, 100.0)
    raw[: inside[0]] = 0.0  # losses outside the window do not count
    raw[inside[:100]] = 0.0  # 100 samples at zero force
    raw[inside[100:150]] = -5.0  # 50 below
    contact[inside[150:200]] = False  # 50 flagged lost by the solver
    raw[inside[200:210]] = 2.0  # above the default threshold: in contact
    filtered = np.full(position.size, 100.0)  # the filtered force does not decide losses
    stats = contact_statistics(position, raw, filtered, contact, uplift, supports, window)
    assert stats["loss_pct"] == pytest.approx(100.0 * 200 / inside.size)
    stats = contact_statistics(
        position, raw, filtered, contact, uplift, supports, window, loss_threshold=2.0
    )
    assert stats["loss_pct"] == pytest.approx(100.0 * 210 / inside.size)


def test_uplift_max_at_supports_in_window_while_pantograph_inside():
    position, supports, uplift, contact = _record()
    force = np.full(position.size, 100.0)
    window = (220.0, 330.0)  # supports 5, 6, 7 (x = 220, 275, 330), both ends included
    inside = (position >= window[0]) & (position <= window[1])
    bump = np.exp(-(((position - 275.0) / 20.0) ** 2))
    uplift[:, 5] = 0.040 * bump  # central support: 40 mm peak with the pantograph at x = 275
    uplift[:, 6] = np.where(position > 300, 0.052, 0.0)  # window end: 52 mm once x > 300
    uplift[:, 4] = np.where(inside, -0.010, 0.0)  # moved down only
    uplift[:, 3] = 0.090  # support 4, x = 165: outside the window, ignored
    uplift[~inside, 5] = 0.200  # pantograph outside the window: ignored
    stats = contact_statistics(position, force, force, contact, uplift, supports, window)
    assert stats["uplift_max_mm"] == pytest.approx(52.0)
    uplift[:, 6] = 0.0
    stats = contact_statistics(position, force, force, contact, uplift, supports, window)
    assert stats["uplift_max_mm"] == pytest.approx(40.0, rel=1e-6)


def test_uplift_nan_without_support_in_window():
    position, supports, uplift, contact = _record()
    force = np.full(position.size, 100.0)
    stats = contact_statistics(position, force, force, contact, uplift, supports, (230.0, 260.0))
    assert np.isnan(stats["uplift_max_mm"])


def test_statistics_errors():
    position, supports, uplift, contact = _record(nt=101)
    force = np.full(position.size, 100.0)
    with pytest.raises(ValueError, match="no sample"):
        contact_statistics(position, force, force, contact, uplift, supports, (600.0, 700.0))
    with pytest.raises(ValueError, match="x_lo < x_hi"):
        contact_statistics(position, force, force, contact, uplift, supports, (300.0, 200.0))
    with pytest.raises(ValueError, match="support_uplift"):
        contact_statistics(position, force, force, contact, uplift[:, :3], supports, (0, 550))
    with pytest.raises(ValueError, match="force_raw"):
        contact_statistics(position, force[:-1], force, contact, uplift, supports, (0, 550))


def test_statistics_from_record_filters_whole_record_then_windows():
    speed = 300.0 / 3.6
    time = np.arange(0.0, 550.0 / speed, DT)
    position = speed * time
    # 5 Hz passes, 200 Hz is removed; a step at x = 200 m (outside the window [220, 330])
    # ripples only near it, while filtering the window alone would start on its own transient
    raw = 115.0 + 25.0 * np.sin(2 * np.pi * 5.0 * time) + 40.0 * np.sin(2 * np.pi * 200.0 * time)
    raw = raw + np.where(position < 200.0, 60.0, 0.0)
    contact = np.ones(time.size, dtype=bool)
    uplift = np.zeros((time.size, SUPPORTS_10.size))
    stats = statistics_from_record(time, position, raw, contact, uplift, SUPPORTS_10)
    window = analysis_window(SUPPORTS_10, [])
    filtered = lowpass(time, raw)
    assert stats == contact_statistics(
        position, raw, filtered, contact, uplift, SUPPORTS_10, window
    )
    inside = (position >= window[0]) & (position <= window[1])
    ideal = 115.0 + 25.0 * np.sin(2 * np.pi * 5.0 * time[inside])
    assert stats["mean"] == pytest.approx(ideal.mean(), abs=0.05)
    assert stats["std"] == pytest.approx(ideal.std(), rel=0.005)
    assert stats["max"] == pytest.approx(140.0, abs=0.2)
    assert stats["min"] == pytest.approx(90.0, abs=0.2)


def test_centred_step_means_keep_every_steps_momentum():
    dt = 2.5e-4
    rng = np.random.default_rng(3)
    step_mean = 100.0 + rng.normal(0.0, 20.0, 400)  # step n: the step ending at sample n
    step_mean[[10, 200]] += (0.05 / dt, 0.02 / dt)  # two impacts' impulses [N s] / dt
    out = centred_step_means(step_mean)
    # each interior sample is the mean of the two steps around it ...
    np.testing.assert_allclose(out[1:-1], 0.5 * (step_mean[1:-1] + step_mean[2:]), rtol=1e-15)
    assert (out[0], out[-1]) == (step_mean[0], step_mean[-1])
    # ... so the samples' sum keeps the steps' momentum up to half a step at each end
    assert np.sum(out[1:]) == pytest.approx(
        np.sum(step_mean[1:]) - 0.5 * step_mean[1] + 0.5 * step_mean[-1], rel=1e-13
    )
    # a smooth force is reproduced to second order: the step means of sin are centred back
    t = np.arange(400) * dt
    w = 2 * np.pi * 20.0
    means = np.concatenate([[0.0], (np.cos(w * t[:-1]) - np.cos(w * t[1:])) / (w * dt)])
    err = np.max(np.abs(centred_step_means(means)[1:-1] - np.sin(w * t[1:-1])))
    assert err < (w * dt) ** 2  # second order: the leading term is (w dt)^2 / 6 sin
