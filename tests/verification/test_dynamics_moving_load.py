"""A constant force moving along a long wire, before any reflection reaches it (notes s.7).

The force is the uplift F0 of a pantograph whose head weighs 0.01 kg and has no springs: held
on the wire by the compatibility law, it presses the wire with F0 less the head's inertia
(``m y0'' ``, which vanishes once the head moves at its constant speed F0/Z). The line is a
single weightless pinned wire (T = 20 kN, rhoA = 1.35 kg/m, EI = 195 N m^2, 120 m); the force
starts at x = 40 m and runs 0.25 s, while the fronts (at +-c t from the start, c = 121.7 m/s)
stay 10 m or more from the ends.

Closed forms (docs/verification-dynamics.md, "Moving force"):

- string: the point under the force rises at F0/Z, Z = 2 sqrt(T rhoA), for any v < c; the
  wire ahead falls at F0/(2T(1-a)), behind it rises at F0/(2T(1+a)), a = v/c;
- tensioned beam (the FE model's continuum): the bending stiffness rounds the kink under the
  load and lowers the peak by delta = F0 ell/(2 T (1-a^2)^1.5), ell = sqrt(EI/T) = 0.099 m,
  i.e. 0.32 % (v = 0) to 1.06 % (v = 90 m/s) of the peak at 0.25 s; the 0.01 kg head lags by
  m F0/Z^2 (its momentum deficit over Z). The peak is compared with this corrected value.
"""

from __future__ import annotations

import numpy as np
import pytest

from pantodyn.config.schema import Pantograph, Wire
from pantodyn.contact import CompatibilityContact
from pantodyn.fem.model import single_wire
from pantodyn.fem.modes import wire_field
from pantodyn.pantograph import lumped_pantograph
from pantodyn.solvers.newmark import NewmarkSolver
from pantodyn.solvers.structure import fe_structure

from . import dynamics_closed_forms as cf

T, RHO, EI = 20000.0, 1.35, 195.0
WIRE = Wire(tension=T, linear_mass=RHO, bending_stiffness=EI)
F0, HEAD = 120.0, 0.01
LENGTH, X0, DURATION = 120.0, 40.0, 0.25
#: time steps per element crossed (dt = h / (STEPS_PER_ELEMENT v)); at rest dt = 0.2 ms
STEPS_PER_ELEMENT = 20
DT_AT_REST = 2e-4
CREEP = 2.0**-10  # "v = 0": Solver needs v > 0; the load moves 0.24 mm in 0.25 s
#: [m] the slope fits keep this far from the load (its kink is rounded over ell = 0.1 m) and
#: from the fronts (smeared by the beam's dispersion: with 1, 2, 3 m from the front the fitted
#: slope ahead errs by 6e-4, 7e-5, 1.5e-5 at 60 m/s and 3e-3, 4e-4, 5e-5 at 90 m/s)
MARGIN_LOAD, MARGIN_FRONT = 1.0, 3.0
C = cf.wave_speed(T, RHO)
Z = cf.impedance(T, RHO)


def _run(h, v):
    cat, damp = single_wire(LENGTH, WIRE, h)
    pan = lumped_pantograph(
        Pantograph(
            masses=[HEAD], stiffness=[0.0], damping=[0.0], static_uplift_force=F0, uplift_mass=0
        )
    )
    speed = v if v > 0 else CREEP
    dt = h / (STEPS_PER_ELEMENT * v) if v > 0 else DT_AT_REST
    sol = NewmarkSolver(
        fe_structure(cat, damp),
        pan,
        CompatibilityContact(),
        speed=speed,
        time_step=dt,
        x_start=X0,
        x_end=X0 + speed * DURATION,
    )
    final = sol.run()
    assert final.in_contact and sol.counters["contact_losses"] == 0
    assert final.t == pytest.approx(DURATION, abs=1e-12)
    full = np.zeros(cat.n_dof)
    full[cat.free] = final.s
    return cat, final, full, speed


@pytest.fixture(scope="module")
def runs():
    cases = [(0.5, 60.0), (0.25, 60.0), (0.125, 60.0), (0.125, 0.0), (0.125, 90.0)]
    return {case: _run(*case) for case in cases}


def _peak_errors(run, v):
    _, final, _, _ = run
    string = cf.string_moving_force_peak(F0, final.t, T, RHO)
    beam = string - cf.beam_kink_rounding(F0, v, T, RHO, EI) - HEAD * F0 / Z**2
    return final.y[0] / string - 1.0, final.y[0] / beam - 1.0


@pytest.mark.parametrize("v", [0.0, 60.0, 90.0])
def test_peak_under_the_load(runs, v):
    """Peak = F0 t / Z (string), less the beam's kink rounding: within 1e-4 at h = 0.125 m."""
    err_string, err_beam = _peak_errors(runs[(0.125, v)], v)
    rounding = cf.beam_kink_rounding(F0, v, T, RHO, EI) / cf.string_moving_force_peak(
        F0, DURATION, T, RHO
    )
    # the string closed form is off by the rounding (0.32 %, 0.49 %, 1.06 %) and the head's
    # lag (0.012 %): measured -3.36e-3, -5.07e-3, -1.08e-2
    assert err_string == pytest.approx(-rounding, rel=0.05)
    # against the beam-corrected form: measured 9.3e-6 (v = 0), -2.4e-5 (v = 60), -1.9e-5
    # (v = 90) at h = 0.125 m; 10 to 40 steps per element move it by <= 7e-5 (v = 90) and
    # 1.6e-5 (v = 60): 1e-4 is 4 times the largest measured error
    assert abs(err_beam) < 1e-4


def test_peak_converges_with_the_mesh(runs):
    """The beam-corrected peak error falls like h^2 (measured 5.1e-4, 8.2e-5, 2.4e-5)."""
    hs = (0.5, 0.25, 0.125)
    errs = [abs(_peak_errors(runs[(h, 60.0)], 60.0)[1]) for h in hs]
    order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    # measured 2.2 (2.6 then 1.8 per halving: at h = 0.125 m the time step's share, ~1e-5,
    # starts to show); 1.8 separates second order from first with that scatter
    assert order > 1.8, errs


@pytest.mark.parametrize("v", [0.0, 60.0, 90.0])
def test_slopes_ahead_and_behind(runs, v):
    """The wire ahead falls at F0/(2T(1-a)) and rises behind at F0/(2T(1+a))."""
    cat, final, full, speed = runs[(0.125, v)]
    x = X0 + speed * final.t
    ahead_x = np.linspace(x + MARGIN_LOAD, X0 + C * final.t - MARGIN_FRONT, 60)
    behind_x = np.linspace(X0 - C * final.t + MARGIN_FRONT, x - MARGIN_LOAD, 60)
    assert ahead_x[-1] - ahead_x[0] > 3.0  # at 90 m/s the region ahead is 3.9 m long
    ahead = np.polyfit(ahead_x, wire_field(cat.mesh, full, "contact_wire", ahead_x)[0], 1)[0]
    behind = np.polyfit(behind_x, wire_field(cat.mesh, full, "contact_wire", behind_x)[0], 1)[0]
    exact_ahead, exact_behind = cf.string_moving_force_slopes(F0, v, T, RHO)
    # the slopes away from the kinks do not depend on EI (the rounding decays as
    # exp(-|xi|/ell), ell = 0.1 m) once the fit keeps clear of the fronts' dispersive
    # smearing (see MARGIN_FRONT): measured |relative error| <= 6e-5 at 0, 60 and 90 m/s.
    # 5e-4 is what 1 m less margin would give at 90 m/s: it catches a wrong slope law
    # (1 - a vs 1 + a differ by 100 %) with room for the fit's residual wiggles
    assert ahead / exact_ahead - 1.0 == pytest.approx(0.0, abs=5e-4)
    assert behind / exact_behind - 1.0 == pytest.approx(0.0, abs=5e-4)
