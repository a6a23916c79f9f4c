r"""Mesh convergence at the element's theoretical order.

Cubic Hermite element, consistent mass, uniform mesh, pinned ends (docs/fem.md, "What the
element gets wrong"):

- frequencies, bending: :math:`\delta f/f = (kh)^4/1440 + O(h^6)` — order 4 (the energy norm
  of a fourth-order operator converges as h^2, eigenvalues as its square);
- frequencies, string (EI = 0): :math:`(kh)^6/60480 + O(h^8)` — order 6 (cubics on a
  second-order operator: energy norm h^3, eigenvalues h^6);
- frequencies, tensioned beam: the two add, weighted by their share of the stiffness. Their
  ratio is 42 EI / (T h^2), the same for every mode, so the local order is
  :math:`4 + 2/(1 + 42 EI/(T h^2))`: 6 (string-like) for h >> sqrt(42 EI/T) = 0.64 m on the
  contact wire, tending to 4 below. The asymptotic order is 4; pantodyn's meshes (0.5 m) sit
  in the transition, where the error is already < 3e-8 for the first 10 modes of a span.
- static point load, tensioned beam: nodal error F h^4 / (2880 EI l), order 4, for h << l;
- string kinks (EI = 0): nodal error (sqrt 2/24) J h, order 1 (the C1 element cannot bend
  sharply; tested on the catenary messenger in test_catenary_equilibrium.py too).

Every study uses n = 10 m, 20 m, 40 m elements for mode m (k h = pi/10, pi/20, pi/40) and the
shift-invert eigensolver, whose round-off stays below 1e-3 of the errors measured here (the
dense solver's eps * lambda_max would not).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from tolerances import ERROR_MODEL_RTOL, RATE_ATOL

from .closed_forms import (
    hermite_frequency_error,
    pinned_beam_frequencies,
    tensioned_point_load_deflection,
)
from .single_wire import (
    loglog_slope,
    pinned_wire,
    shift_invert_frequencies,
    solve_static,
)

ELEMENTS_PER_MODE = (10, 20, 40)


@dataclass(frozen=True)
class WireCase:
    name: str
    length: float  # [m]
    tension: float  # [N]
    linear_mass: float  # [kg/m]
    bending_stiffness: float  # [N*m^2]
    theoretical_rate: float | None  # None: the rate depends on h (tensioned beam)


BENDING = WireCase("bending_dominated", 5.0, 20.0, 1.35, 195.0, 4.0)
CONTACT_WIRE = WireCase("contact_wire", 55.0, 20000.0, 1.35, 195.0, None)
STRING = WireCase("string", 55.0, 20000.0, 1.35, 0.0, 6.0)


def frequency_convergence(case: WireCase, mode: int):
    """Element lengths, relative errors of f_mode, their leading-order model, and the fitted
    log-log slopes of both."""
    h, err, model = [], [], []
    for per_mode in ELEMENTS_PER_MODE:
        n = per_mode * mode
        wire = pinned_wire(case.length, n, case.tension, case.linear_mass, case.bending_stiffness)
        f = shift_invert_frequencies(wire, mode)[mode - 1]
        f_exact = pinned_beam_frequencies(
            mode, case.length, case.tension, case.linear_mass, case.bending_stiffness
        )
        h.append(wire.element_length)
        err.append(f / f_exact - 1.0)
        model.append(
            hermite_frequency_error(
                mode, case.length, wire.element_length, case.tension, case.bending_stiffness
            )
        )
    h, err, model = np.array(h), np.array(err), np.array(model)
    return h, err, model, loglog_slope(h, err), loglog_slope(h, model)


@pytest.mark.parametrize("mode", [1, 2, 3, 5, 10])
@pytest.mark.parametrize("case", [BENDING, STRING], ids=lambda c: c.name)
def test_frequency_error_converges_at_theoretical_rate(case, mode):
    h, err, model, slope, _ = frequency_convergence(case, mode)
    assert abs(slope - case.theoretical_rate) <= RATE_ATOL, (slope, err)
    # and with the theoretical constant: 1/1440 (beam), 1/60480 (string)
    assert abs(err[-1] / model[-1] - 1.0) <= ERROR_MODEL_RTOL, (err, model)


@pytest.mark.parametrize("mode", [1, 2, 3, 5, 10])
def test_tensioned_wire_rate_follows_bending_tension_mixture(mode):
    """Mode 1 sees h = 5.5 -> 1.4 m (string-like, slope ~5.85); mode 10 h = 0.55 -> 0.14 m
    (slope ~4.36, on its way to 4)."""
    h, err, model, slope, model_slope = frequency_convergence(CONTACT_WIRE, mode)
    assert abs(slope - model_slope) <= RATE_ATOL, (slope, model_slope, err)
    assert abs(err[-1] / model[-1] - 1.0) <= ERROR_MODEL_RTOL, (err, model)
    assert 4.0 - RATE_ATOL <= slope <= 6.0 + RATE_ATOL


def test_tensioned_wire_rate_tends_to_four():
    """The local order on the contact wire falls from ~6 towards the asymptotic 4 as h drops
    below sqrt(42 EI / T) = 0.64 m."""
    slopes = [frequency_convergence(CONTACT_WIRE, mode)[3] for mode in (1, 3, 10)]
    assert slopes[0] > slopes[1] > slopes[2]
    # mode 1 (h = 5.5 -> 1.4 m) in the string regime, mode 10 (h = 0.55 -> 0.14 m) in the
    # bending regime: each within a quarter of the way between 4 and 6 of its own order
    assert slopes[0] > 5.5
    assert slopes[2] < 4.5


def static_point_load_convergence(n_elements=(440, 880, 1760)):
    """Nodal error under a point force on the contact wire (55 m, force at a node at 0.4 L)
    against the closed-form tensioned-beam solution, for h = 0.125, 0.0625, 0.03125 m
    (h / l = 1.27, 0.63, 0.32). Returns h, max nodal errors [m], fitted slope."""
    T, EI, force, length = 20000.0, 195.0, -1000.0, 55.0
    h, err = [], []
    for n in n_elements:
        wire = pinned_wire(length, n, T, 1.35, EI)
        node = round(0.4 * n)
        a = wire.mesh.x[node]
        w = wire.nodal_deflection(solve_static(wire, wire.point_load(node, force)))
        exact = tensioned_point_load_deflection(wire.mesh.x, a, length, T, EI, force)
        h.append(wire.element_length)
        err.append(np.max(np.abs(w - exact)))
    h, err = np.array(h), np.array(err)
    return h, err, loglog_slope(h[1:], err[1:])


def test_static_point_load_error_tends_to_fourth_order():
    """Pre-asymptotic slope 3.84 (h/l 1.27 -> 0.63) then 3.96 (0.63 -> 0.32): order 4."""
    h, err, slope = static_point_load_convergence()
    assert abs(slope - 4.0) <= RATE_ATOL, (slope, err)
    local = np.diff(np.log(err)) / np.diff(np.log(h))
    assert local[0] < local[1]  # approaching 4 from below
