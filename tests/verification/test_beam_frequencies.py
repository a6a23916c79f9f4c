r"""Natural frequencies of a single pinned tensioned beam against the closed form.

.. math:: f_n = \frac{1}{2\pi}\sqrt{\left(\frac{n\pi}{L}\right)^2 \frac{T}{\rho A}
          + \left(\frac{n\pi}{L}\right)^4 \frac{EI}{\rho A}}

(EN 50318 reference notes, s.7). The FE frequencies must lie above the exact ones
(Rayleigh-Ritz with a conforming element and consistent mass) and below them by no more than
the element's leading-order error estimate, ``closed_forms.hermite_frequency_error``.

The discrete model's own spectrum is known in closed form too (a 2 x 2 pencil per mode,
``closed_forms.discrete_pinned_frequencies``): the assembled, constrained FE matrices must
reproduce it to the eigensolver's round-off, which separates assembly and boundary
conditions (exact) from the element's discretisation error (estimated).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from tolerances import DISCRETE_FORMULA_RTOL, EIGH_ROUNDOFF_FACTOR, ESTIMATE_MARGIN

from .closed_forms import (
    discrete_pinned_frequencies,
    hermite_frequency_error,
    pinned_beam_frequencies,
)
from .single_wire import dense_frequencies, pinned_wire

N_MODES = 10


@dataclass(frozen=True)
class BeamCase:
    name: str
    length: float  # [m]
    n_elements: int
    tension: float  # [N]
    linear_mass: float  # [kg/m]
    bending_stiffness: float  # [N*m^2]


CASES = [
    # the contact wire of a 55 m span at pantodyn's default element length (0.5 m):
    # tension dominated, EI k^2 / T = 3e-5 (mode 1) to 3e-3 (mode 10)
    BeamCase("contact_wire", 55.0, 110, 20000.0, 1.35, 195.0),
    # a short, slack beam: bending dominated, EI k^2 / T = 3.9 (mode 1) to 385 (mode 10)
    BeamCase("bending_dominated", 5.0, 50, 20.0, 1.35, 195.0),
]


def frequency_errors(case: BeamCase):
    """Relative errors f_FE / f_exact - 1 of modes 1..10, their estimate, the round-off bound."""
    wire = pinned_wire(
        case.length, case.n_elements, case.tension, case.linear_mass, case.bending_stiffness
    )
    f_fe, roundoff = dense_frequencies(wire, N_MODES)
    modes = np.arange(1, N_MODES + 1)
    f_exact = pinned_beam_frequencies(
        modes, case.length, case.tension, case.linear_mass, case.bending_stiffness
    )
    estimate = hermite_frequency_error(
        modes, case.length, wire.element_length, case.tension, case.bending_stiffness
    )
    return f_fe / f_exact - 1.0, estimate, roundoff


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_frequencies_match_closed_form(case):
    err, estimate, roundoff = frequency_errors(case)
    slack = EIGH_ROUNDOFF_FACTOR * roundoff
    # upper bounds (Rayleigh-Ritz), up to round-off
    assert np.all(err >= -slack), err
    # and no further above than the element's discretisation error
    assert np.all(err <= ESTIMATE_MARGIN * estimate + slack), (err, estimate)


def discrete_spectrum_errors(case: BeamCase):
    """|f_FE / f_discrete - 1| (modes 1..10) and the allowed round-off."""
    wire = pinned_wire(
        case.length, case.n_elements, case.tension, case.linear_mass, case.bending_stiffness
    )
    f_fe, roundoff = dense_frequencies(wire, N_MODES)
    f_discrete = discrete_pinned_frequencies(
        np.arange(1, N_MODES + 1),
        case.length,
        case.n_elements,
        case.tension,
        case.linear_mass,
        case.bending_stiffness,
    )
    return np.abs(f_fe / f_discrete - 1.0), EIGH_ROUNDOFF_FACTOR * roundoff + DISCRETE_FORMULA_RTOL


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_frequencies_are_the_discrete_closed_form(case):
    err, allowed = discrete_spectrum_errors(case)
    assert np.all(err <= allowed), (err, allowed)
