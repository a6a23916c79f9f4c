r"""The string limit: as EI -> 0 the frequencies of a pinned wire tend to n c / (2 L).

With :math:`c = \sqrt{T/\rho A}` the wave speed, the closed form of the tensioned beam gives
:math:`f_n / (n c / 2L) = \sqrt{1 + EI k_n^2 / T}`, which tends to 1 linearly in EI. The FE
model must follow it for every EI down to 0 within its discretisation error (for EI = 0, the
string part only: :math:`(kh)^6/60480`).
"""

from __future__ import annotations

import numpy as np

from tolerances import EIGH_ROUNDOFF_FACTOR, ESTIMATE_MARGIN

from .closed_forms import hermite_frequency_error, string_frequencies, wavenumber
from .single_wire import dense_frequencies, pinned_wire

LENGTH, N_ELEMENTS, TENSION, LINEAR_MASS = 55.0, 110, 20000.0, 1.35
#: from the contact wire's 195 N*m^2 down to a string
BENDING_STIFFNESSES = [195.0, 19.5, 1.95, 0.195, 0.0195, 0.00195, 0.0]
N_MODES = 10


def string_limit_deviations():
    """For each EI: (FE f_n / (n c / 2L) - 1, closed-form value of the same, allowed error)."""
    modes = np.arange(1, N_MODES + 1)
    f_string = string_frequencies(modes, LENGTH, TENSION, LINEAR_MASS)
    k = wavenumber(modes, LENGTH)
    out = []
    for ei in BENDING_STIFFNESSES:
        wire = pinned_wire(LENGTH, N_ELEMENTS, TENSION, LINEAR_MASS, ei)
        f_fe, roundoff = dense_frequencies(wire, N_MODES)
        closed = np.sqrt(1.0 + ei * k**2 / TENSION) - 1.0
        fe_error = hermite_frequency_error(modes, LENGTH, wire.element_length, TENSION, ei)
        allowed = (ESTIMATE_MARGIN * fe_error + EIGH_ROUNDOFF_FACTOR * roundoff) * (1 + closed)
        out.append((f_fe / f_string - 1.0, closed, allowed))
    return out


def test_frequencies_tend_to_string_values():
    results = string_limit_deviations()
    for ei, (deviation, closed, allowed) in zip(BENDING_STIFFNESSES, results, strict=True):
        # the FE follows the closed form sqrt(1 + EI k^2/T) within its discretisation error
        assert np.all(np.abs(deviation - closed) <= allowed), (ei, deviation, closed)
    # the largest deviation shrinks with EI all the way down
    largest = [np.max(np.abs(r[0])) for r in results]
    assert np.all(np.diff(largest) < 0), largest
    # and at EI = 0 it is the string: n c / (2 L) within (k h)^6 / 60480
    deviation, closed, allowed = results[-1]
    assert np.all(closed == 0.0)
    assert np.all(np.abs(deviation) <= allowed), deviation
