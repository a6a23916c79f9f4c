"""Filtering and statistics of a run's contact force (EN 50317 / EN 50318 practice).

How the statistics are taken (shared/reference/en50318.md, section 1):

0. What is filtered.  Contact is lost and regained inside steps, and with rigid contact
   (displacement compatibility) a regain is an inelastic impact: an impulse ``P`` [N s], not a
   force.  The solver therefore also records each step's momentum, the integral of the force
   over the pieces the step is cut into plus the impulses, as a step-mean force; the series
   filtered is those step means centred on the sample times (:func:`centred_step_means`), so
   the filtered force carries all the momentum the head gave the wire and its mean closes the
   pantograph's momentum balance.  The loss of contact (point 4) looks at the sampled force
   and contact state.
1. The contact force is low-pass filtered at ``cutoff_hz`` (20 Hz by default) with a zero-phase
   Butterworth filter: a ``order``-th order design in second-order sections run forward and
   backward (:func:`scipy.signal.sosfiltfilt`), so the effective magnitude response is

   .. math:: |H(f)|^2 = \\frac{1}{1 + (f / f_c)^{2n}}

   (the square of the single-pass Butterworth response, with bilinear-transform warping) and the
   phase is zero.  The whole record is filtered and only then cut to the analysis section, so the
   filter's start-up and end transients stay outside the statistics.
2. Analysis section: the central spans of the line, away from both ends (two central spans of ten),
   or the spans the config names (``analysis.spans``).
3. Statistics of the filtered force over the samples where the pantograph is in the section:
   mean :math:`F_m`, standard deviation :math:`\\sigma` (population, ``ddof = 0``), statistical
   maximum :math:`F_m + 3\\sigma` and minimum :math:`F_m - 3\\sigma`, actual maximum and minimum.
4. Loss of contact: share of the section's samples (= share of time, the step being uniform) where
   the *unfiltered* force is at or below ``loss_threshold`` or the solver reports no contact.
5. Uplift at support: the contact wire's largest upward displacement from its static position at
   the steady arms (supports) inside the section, while the pantograph is in the section.

All functions are pure (numpy/scipy only) and take SI arrays; the results are plain floats.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import signal as _signal

#: Keys of the dict returned by :func:`contact_statistics`, in reporting order.
STATISTICS_KEYS: tuple[str, ...] = (
    "mean",
    "std",
    "stat_max",
    "stat_min",
    "max",
    "min",
    "uplift_max_mm",
    "loss_pct",
)

# Relative spread of the time step tolerated as "uniform": far above the rounding of t = k*dt or of
# a running sum over 1e6 steps, far below any deliberate change of step.
_UNIFORM_STEP_RTOL = 1e-6


def _uniform_step(time: np.ndarray) -> float:
    """The time step [s] of a uniformly sampled, increasing time vector (else ValueError)."""
    if time.ndim != 1 or time.size < 2:
        raise ValueError(f"time must be a 1-D array of at least 2 samples, got shape {time.shape}")
    if not np.all(np.isfinite(time)):
        raise ValueError("time contains non-finite values")
    steps = np.diff(time)
    dt = (time[-1] - time[0]) / (time.size - 1)
    if dt <= 0 or np.any(steps <= 0):
        raise ValueError("time must be strictly increasing")
    spread = np.max(np.abs(steps - dt))
    if spread > _UNIFORM_STEP_RTOL * dt:
        raise ValueError(
            f"the filter needs a uniform time step: steps range from {steps.min():.6g} s to "
            f"{steps.max():.6g} s (mean {dt:.6g} s); resample the record first"
        )
    return float(dt)


def lowpass(
    time: np.ndarray, signal: np.ndarray, cutoff_hz: float = 20.0, order: int = 4
) -> np.ndarray:
    """Zero-phase Butterworth low-pass filter of a uniformly sampled record.

    Parameters
    ----------
    time : (nt,) array [s]
        Sample times; the step must be uniform (relative spread below 1e-6).
    signal : (nt,) or (nt, k) array
        Signal(s) to filter along axis 0, in any unit (the output has the same unit).
    cutoff_hz : float [Hz]
        Cut-off frequency (-3 dB of the single pass, -6 dB of the forward-backward pair);
        must be below the Nyquist frequency 1 / (2 dt).
    order : int [-]
        Order of the Butterworth design; forward and backward passes double it, giving the
        magnitude response ``1 / (1 + (f / cutoff_hz)**(2 * order))`` and zero phase.

    Returns
    -------
    (nt,) or (nt, k) array
        The filtered signal, same shape and unit as ``signal``.

    Raises
    ------
    ValueError
        For a non-uniform or non-increasing time step, mismatched shapes, non-finite values,
        a cut-off at or above Nyquist, or a record too short for the filter's edge padding.
    """
    time = np.asarray(time, dtype=float)
    values = np.asarray(signal, dtype=float)
    dt = _uniform_step(time)
    if values.ndim not in (1, 2) or values.shape[0] != time.size:
        raise ValueError(
            f"signal must have shape (nt,) or (nt, k) with nt = {time.size} (len(time)), "
            f"got {values.shape}"
        )
    if not np.all(np.isfinite(values)):
        raise ValueError("signal contains non-finite values (NaN or inf): cannot filter")
    order = int(order)
    if order < 1:
        raise ValueError(f"order = {order}: must be >= 1")
    nyquist = 0.5 / dt
    if not 0 < cutoff_hz < nyquist:
        raise ValueError(
            f"cutoff_hz = {cutoff_hz:g} Hz: must be in (0, {nyquist:g}) Hz, the Nyquist "
            f"frequency of the time step {dt:.6g} s"
        )
    sos = _signal.butter(order, cutoff_hz, btype="low", fs=1.0 / dt, output="sos")
    # sosfiltfilt pads each end by this many samples (its default rule); say so if too short.
    ntaps = 2 * len(sos) + 1 - min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    padlen = 3 * ntaps
    if values.shape[0] <= padlen:
        raise ValueError(
            f"record of {values.shape[0]} samples is too short for a zero-phase filter of "
            f"order {order}: needs more than {padlen} samples"
        )
    return _signal.sosfiltfilt(sos, values, axis=0, padlen=padlen)


#: how far below its start the end transient of the filter's backward pass must have decayed
#: where the statistics end (:func:`filter_settling_time`)
SETTLING_RTOL = 1e-6


def filter_settling_time(cutoff_hz: float, order: int, rtol: float = SETTLING_RTOL) -> float:
    """How long [s] the zero-phase filter of :func:`lowpass` needs after the last analysed
    sample for the record's end not to reach into it, to ``rtol`` of its end transient.

    The backward pass starts at the record's end; its transient decays as the filter's least
    damped pole pair, :math:`e^{-\\zeta\\omega_c t}` with :math:`\\omega_c = 2\\pi f_c` and, for a
    Butterworth design of order n, :math:`\\zeta = \\sin(\\pi / 2n)` (its poles lie on a circle,
    the closest to the imaginary axis at :math:`\\pi / 2n` from it). It is below ``rtol``
    after :math:`t = \\ln(1/\\mathrm{rtol}) / (\\zeta\\omega_c)`: 0.287 s at 20 Hz, order 4 (on the
    EN 50318 preset a record cut 0.3 s after the section gives every statistic within 1e-6 of
    the whole record's, 0.2 s within 1e-4; tests/unit/test_analysis_settling.py).

    A run need not go further than this past the section: the state up to a time does not
    depend on what comes after it, so a shorter run gives the same force in the section.
    """
    if cutoff_hz <= 0 or order < 1 or not 0 < rtol < 1:
        raise ValueError(f"cutoff_hz {cutoff_hz:g}, order {order}, rtol {rtol:g}: out of range")
    zeta = np.sin(np.pi / (2.0 * int(order)))
    return float(np.log(1.0 / rtol) / (zeta * 2.0 * np.pi * cutoff_hz))


def _support_positions(support_x: np.ndarray | Sequence[float]) -> np.ndarray:
    xs = np.asarray(support_x, dtype=float)
    if xs.ndim != 1 or xs.size < 2:
        raise ValueError(f"support_x must be 1-D with at least 2 supports, got shape {xs.shape}")
    if not np.all(np.isfinite(xs)) or np.any(np.diff(xs) <= 0):
        raise ValueError("support_x must be finite and strictly increasing")
    return xs


def analysis_window(
    support_x: np.ndarray | Sequence[float], spans: Sequence[int] = ()
) -> tuple[float, float]:
    """Start and end of the analysis section [m].

    Parameters
    ----------
    support_x : (n_spans + 1,) array [m]
        Positions of the supports (masts), increasing.
    spans : sequence of int [-]
        Span numbers of the section, 1-based (span ``i`` runs from ``support_x[i - 1]`` to
        ``support_x[i]``); they must be contiguous, without repeats, in any order.  Empty: the
        two central spans.  With an even number of spans ``n`` these are spans ``n/2`` and
        ``n/2 + 1`` (spans 5 and 6 of 10); with an odd ``n`` they are the central span
        ``(n + 1)/2`` and the next one (spans 3 and 4 of 5), i.e. the section lies on the
        downstream side, where the pantograph has run longest from the start; a single-span
        line uses its only span.

    Returns
    -------
    (x_lo, x_hi) : tuple of float [m]
        The section is ``x_lo <= x <= x_hi``.

    Raises
    ------
    ValueError
        For span numbers out of ``1..n_spans``, repeated or not contiguous.
    """
    xs = _support_positions(support_x)
    n_spans = xs.size - 1
    chosen = [int(s) for s in spans]
    if not chosen:
        if n_spans == 1:
            chosen = [1]
        else:
            first = n_spans // 2 if n_spans % 2 == 0 else (n_spans + 1) // 2
            chosen = [first, first + 1]
    bad = [s for s in chosen if not 1 <= s <= n_spans]
    if bad:
        raise ValueError(f"analysis spans {bad} out of range: the line has spans 1..{n_spans}")
    ordered = sorted(chosen)
    if len(set(ordered)) != len(ordered):
        raise ValueError(f"analysis spans {list(spans)} contain repeats")
    if ordered[-1] - ordered[0] != len(ordered) - 1:
        raise ValueError(f"analysis spans {list(spans)} are not contiguous")
    return float(xs[ordered[0] - 1]), float(xs[ordered[-1]])


def contact_statistics(
    position: np.ndarray,
    force_raw: np.ndarray,
    force_filtered: np.ndarray,
    in_contact: np.ndarray,
    support_uplift: np.ndarray,
    support_x: np.ndarray,
    window: tuple[float, float],
    loss_threshold: float = 0.0,
) -> dict[str, float]:
    """EN 50318 statistics of the contact force inside the analysis section.

    Parameters
    ----------
    position : (nt,) array [m]
        Pantograph position along the line at each sample.
    force_raw : (nt,) array [N]
        Unfiltered contact force (used for the loss of contact only).
    force_filtered : (nt,) array [N]
        Contact force low-pass filtered over the *whole* record (see :func:`lowpass`).
    in_contact : (nt,) bool array
        Whether the solver has the head in contact at each sample.
    support_uplift : (nt, n_supports) array [m]
        Vertical displacement of the contact wire at each support (steady arm) from its static
        position, positive up.
    support_x : (n_supports,) array [m]
        Positions of the supports.
    window : (x_lo, x_hi) [m]
        The analysis section, both ends included (see :func:`analysis_window`).
    loss_threshold : float [N]
        Contact counts as lost where the raw force is at or below this.

    Returns
    -------
    dict
        Exactly the keys of :data:`STATISTICS_KEYS`, all floats:

        - ``mean`` [N]: mean of the filtered force :math:`F_m`;
        - ``std`` [N]: its standard deviation :math:`\\sigma`, population (``np.std``,
          ``ddof = 0``), as EN 50317 takes it over the whole section;
        - ``stat_max``, ``stat_min`` [N]: :math:`F_m \\pm 3\\sigma`;
        - ``max``, ``min`` [N]: extreme values of the filtered force;
        - ``uplift_max_mm`` [mm]: largest value of ``support_uplift`` at the supports with
          ``x_lo <= x <= x_hi``, over the samples in the section (negative if the wire never
          rose above its static position there; NaN if no support lies in the section);
        - ``loss_pct`` [%]: share of the section's samples with ``force_raw <= loss_threshold``
          or ``in_contact`` False (a share of time when the step is uniform).

    Raises
    ------
    ValueError
        For mismatched shapes, an empty window or no samples inside it.
    """
    position = np.asarray(position, dtype=float)
    nt = position.size
    if position.ndim != 1:
        raise ValueError(f"position must be 1-D, got shape {position.shape}")
    arrays = {
        "force_raw": np.asarray(force_raw, dtype=float),
        "force_filtered": np.asarray(force_filtered, dtype=float),
        "in_contact": np.asarray(in_contact, dtype=bool),
    }
    for name, arr in arrays.items():
        if arr.shape != (nt,):
            raise ValueError(f"{name} must have shape ({nt},) like position, got {arr.shape}")
    xs = np.atleast_1d(np.asarray(support_x, dtype=float))
    uplift = np.asarray(support_uplift, dtype=float)
    if xs.ndim != 1 or uplift.shape != (nt, xs.size):
        raise ValueError(
            f"support_uplift must have shape (nt, n_supports) = ({nt}, {xs.size}), "
            f"got {uplift.shape}"
        )
    x_lo, x_hi = (float(v) for v in window)
    if not x_lo < x_hi:
        raise ValueError(f"window = ({x_lo:g}, {x_hi:g}) m: needs x_lo < x_hi")
    inside = (position >= x_lo) & (position <= x_hi)
    if not inside.any():
        raise ValueError(
            f"no sample has the pantograph inside the window [{x_lo:g}, {x_hi:g}] m "
            f"(positions {position.min():g} to {position.max():g} m)"
        )

    force = arrays["force_filtered"][inside]
    mean = float(np.mean(force))
    std = float(np.std(force, ddof=0))
    # Supports exactly at the window ends belong to it; the tolerance absorbs rounding of x.
    tol = 1e-9 * max(1.0, abs(x_lo), abs(x_hi))
    at_window = (xs >= x_lo - tol) & (xs <= x_hi + tol)
    if at_window.any():
        uplift_max_mm = float(1e3 * np.max(uplift[np.ix_(inside, at_window)]))
    else:
        uplift_max_mm = float("nan")
    lost = (arrays["force_raw"][inside] <= loss_threshold) | ~arrays["in_contact"][inside]
    return {
        "mean": mean,
        "std": std,
        "stat_max": mean + 3.0 * std,
        "stat_min": mean - 3.0 * std,
        "max": float(np.max(force)),
        "min": float(np.min(force)),
        "uplift_max_mm": uplift_max_mm,
        "loss_pct": float(100.0 * np.mean(lost)),
    }


def centred_step_means(step_mean: np.ndarray) -> np.ndarray:
    """The samples to filter: each step's mean force, centred on the sample times.

    Parameters
    ----------
    step_mean : (nt,) array [N]
        Mean contact force over the step ending at each sample, impact impulses included
        (``contact_force_step_mean``: (integral of F_c over the step + impulses) / dt); the
        first entry is the force at the first sample.

    Returns
    -------
    (nt,) array [N]: the mean of the two steps around each sample (the last: its own step), so
    that every step's momentum is counted once and sits where it acted (a step mean alone lags
    by dt/2). A force sampled at step ends would miss what happens inside a step cut by a loss
    or regain of contact (a first-order error in dt of the mean), and an impact's impulse
    entirely.
    """
    m = np.asarray(step_mean, dtype=float)
    out = m.copy()
    if m.size >= 3:
        out[1:-1] = 0.5 * (m[1:-1] + m[2:])
    return out


def statistics_from_record(
    time: np.ndarray,
    position: np.ndarray,
    force_raw: np.ndarray,
    in_contact: np.ndarray,
    support_uplift: np.ndarray,
    support_x: np.ndarray,
    spans: Sequence[int] = (),
    cutoff_hz: float = 20.0,
    order: int = 4,
    loss_threshold: float = 0.0,
    step_mean: np.ndarray | None = None,
) -> dict[str, float]:
    """Filter a whole record, then take the statistics of its analysis section.

    The filter runs over the *whole* record and only its output is cut to the section: a
    zero-phase filter applied to the section alone would put its start-up and end transients
    (the padding of :func:`scipy.signal.sosfiltfilt`) inside the statistics.

    Parameters
    ----------
    time : (nt,) array [s]
        Uniformly spaced sample times.
    position, force_raw, in_contact, support_uplift, support_x
        As in :func:`contact_statistics` ([m], [N], bool, [m], [m]).
    spans : sequence of int [-]
        1-based span numbers of the section; empty: the two central spans
        (see :func:`analysis_window`).
    cutoff_hz : float [Hz]
        Low-pass cut-off (``analysis.cutoff_hz``).
    order : int [-]
        Butterworth order of one pass (``analysis.filter_order``).
    loss_threshold : float [N]
        Raw force at or below which contact counts as lost (``analysis.loss_threshold``).
    step_mean : (nt,) array [N], optional
        The step means of the force with the impact impulses (see :func:`centred_step_means`),
        filtered instead of ``force_raw`` when given (the loss of contact still looks at
        ``force_raw``).

    Returns
    -------
    dict
        As :func:`contact_statistics`.
    """
    signal = force_raw if step_mean is None else centred_step_means(step_mean)
    filtered = lowpass(time, signal, cutoff_hz=cutoff_hz, order=order)
    window = analysis_window(support_x, spans)
    return contact_statistics(
        position,
        force_raw,
        filtered,
        in_contact,
        support_uplift,
        support_x,
        window,
        loss_threshold=loss_threshold,
    )


#: keys of :func:`head_statistics`, all in [mm]
HEAD_STATISTICS_KEYS = ("head_max_mm", "head_min_mm", "head_mean_mm", "head_std_mm")


def head_statistics(
    time: np.ndarray,
    position: np.ndarray,
    head_displacement: np.ndarray,
    window: tuple[float, float],
    cutoff_hz: float = 20.0,
    order: int = 4,
) -> dict[str, float]:
    """Statistics of the head's height inside the analysis section (the seed's Table 6 form).

    Parameters
    ----------
    time : (nt,) array [s] — uniformly spaced sample times
    position : (nt,) array [m] — pantograph position
    head_displacement : (nt,) array [m] — height of the head (z up, 0 at the contact wire's
        design height at the supports)
    window : (x_lo, x_hi) [m] — the analysis section
    cutoff_hz, order — the low-pass filter, as for the contact force (filtered over the whole
        record, then cut to the section)

    Returns
    -------
    dict with the keys of :data:`HEAD_STATISTICS_KEYS` [mm]
    """
    z = lowpass(time, head_displacement, cutoff_hz, order)
    x = np.asarray(position, dtype=float)
    inside = (x >= window[0]) & (x <= window[1])
    if not inside.any():
        raise ValueError(f"no sample inside the window [{window[0]:g}, {window[1]:g}] m")
    z = 1e3 * z[inside]
    return {
        "head_max_mm": float(np.max(z)),
        "head_min_mm": float(np.min(z)),
        "head_mean_mm": float(np.mean(z)),
        "head_std_mm": float(np.std(z, ddof=0)),
    }
