"""A mass pressed up by a constant force and held on a long wire (reference notes s.7).

The pantograph is one 7.2 kg mass, no springs, pushed up by F0 = 120 N and held on the wire by
the compatibility law, from rest on the wire at rest; the wire is the single pinned wire of
``single_wire`` (T = 20 kN, rhoA = 1.35 kg/m, EI = 195 N m^2, 90 m, start at x = 30 m, 0.2 s:
no reflection comes back to the head).

Closed forms (tests/verification/dynamics_closed_forms.py, docs/verification-dynamics.md):

- string: P(t) = F0 (1 - exp(-Z t / m)), Z = 2 sqrt(T rhoA), for any v < c;
- tensioned beam, exact (Laplace transform, Talbot inversion): the bending stiffness makes the
  point stiffer at high frequency; the force departs from the string's by up to 3.3 % (v = 60
  m/s) in the first 20 ms and by 0.2 % at 0.1 s. The FE model converges to this one.

What is checked: the closed forms' limits; at rest, the FE force against the beam closed form;
moving at 60 m/s, the raw force's error falls like h (the element-crossing ripple at v/h and
the FE's point mass at t = 0) while the 20 Hz low-passed force and the mean are 30 to 70
times closer to the closed form.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

import pantodyn
from pantodyn.analysis import lowpass
from pantodyn.config.schema import Pantograph, Wire
from pantodyn.contact import CompatibilityContact
from pantodyn.fem.model import single_wire
from pantodyn.pantograph import lumped_pantograph
from pantodyn.solvers.newmark import NewmarkSolver
from pantodyn.solvers.structure import fe_structure

from . import dynamics_closed_forms as cf

T, RHO, EI = 20000.0, 1.35, 195.0
WIRE = Wire(tension=T, linear_mass=RHO, bending_stiffness=EI)
F0, MASS = 120.0, 7.2
LENGTH, X0, DURATION = 90.0, 30.0, 0.2
CREEP = 2.0**-10  # "v = 0" (Solver needs v > 0): the head moves 0.2 mm in 0.2 s
SPEED = 60.0
DT_AT_REST = 2e-4
#: moving runs: dt = h / (STEPS_PER_ELEMENT v). The mean force carries a time-step error
#: that grows like dt^2 / h (docs/verification-dynamics.md): refining h at a fixed dt makes it
#: worse, so dt follows h
STEPS_PER_ELEMENT = 40
MESHES = (1.0, 0.5, 0.25, 0.125)
FILTER_WINDOW = (0.1, DURATION - 0.05)  # clear of the filter's end effects
MEAN_FROM = 0.05


def _exact(v):
    """Beam closed form as a spline in sqrt(t) (smooth there: P ~ sqrt(t) at t -> 0);
    interpolation error < 2e-6 F0, checked against direct evaluation."""
    u = np.linspace(0.0, np.sqrt(DURATION), 301)
    return CubicSpline(u, cf.beam_mass_force(u**2, F0, MASS, v, T, RHO, EI))


def _run(h, v, dt, lagrange=True, gamma=0.5, **solver_kw):
    cat, damp = single_wire(LENGTH, WIRE, h)
    pan = lumped_pantograph(
        Pantograph(
            masses=[MASS], stiffness=[0.0], damping=[0.0], static_uplift_force=F0, uplift_mass=0
        )
    )
    speed = v if v > 0 else CREEP
    sol = NewmarkSolver(
        fe_structure(cat, damp),
        pan,
        CompatibilityContact(imposition="lagrange" if lagrange else "elimination"),
        speed=speed,
        time_step=dt,
        x_start=X0,
        x_end=X0 + speed * DURATION,
        gamma=gamma,
        beta=(gamma + 0.5) ** 2 / 4,
        **solver_kw,  # e.g. integrator="hht-alpha", alpha=... (test_hht_alpha.py)
    )
    rec = []
    sol.run(observer=lambda s: rec.append((s.t, s.force, s.in_contact)))
    t, f, contact = np.array(rec).T
    assert contact.all() and sol.counters["contact_losses"] == 0
    return t, f


def _errors(t, f, exact):
    """Relative errors of the raw force (max), the 20 Hz force (max in the window), the mean."""
    p = exact(np.sqrt(t))
    raw = (f - p) / F0
    filt = lowpass(t, f - p, 20.0, 4) / F0
    w = (t >= FILTER_WINDOW[0]) & (t <= FILTER_WINDOW[1])
    return {
        "raw": float(np.max(np.abs(raw))),
        "filtered": float(np.max(np.abs(filt[w]))),
        "mean": float(abs(np.mean(raw[t >= MEAN_FROM]))),
        "initial": float(raw[0]),
        "signal": raw,
    }


@pytest.fixture(scope="module")
def at_rest():
    exact = _exact(0.0)
    return {h: (*_run(h, 0.0, DT_AT_REST), exact) for h in (0.5, 0.25, 0.125)}


@pytest.fixture(scope="module")
def moving():
    exact = _exact(SPEED)
    out = {}
    for h in MESHES:
        t, f = _run(h, SPEED, h / (STEPS_PER_ELEMENT * SPEED))
        out[h] = _errors(t, f, exact)
    return out


def test_closed_form_limits():
    """The beam closed form: EI -> 0 gives the string's; v -> 0 gives the fixed-point one."""
    t = np.array([0.001, 0.005, 0.02, 0.05, 0.1, 0.2])
    string = cf.string_mass_force(t, F0, MASS, T, RHO)
    for v in (0.0, SPEED):
        # the beam correction scales as sqrt(EI): 3.7e-6 F0 (v = 60) with EI = 1e-6
        near_string = cf.beam_mass_force(t, F0, MASS, v, T, RHO, 1e-6)
        assert np.max(np.abs(near_string - string)) < 1e-5 * F0
    fixed = cf.beam_mass_force(t, F0, MASS, 0.0, T, RHO, EI)
    creeping = cf.beam_mass_force(t, F0, MASS, 1e-3, T, RHO, EI)  # root-tracking path
    assert np.max(np.abs(creeping - fixed)) < 1e-9 * F0  # measured 2e-12 F0
    # Talbot's series has converged: 16 and 24 terms agree to 1e-9 F0 (measured 1e-11)
    coarse = cf.beam_mass_force(t, F0, MASS, SPEED, T, RHO, EI, n_terms=16)
    fine = cf.beam_mass_force(t, F0, MASS, SPEED, T, RHO, EI, n_terms=24)
    assert np.max(np.abs(coarse - fine)) < 1e-9 * F0
    # and the beam differs from the string by a few per cent early on (what the FE must see)
    moving_beam = cf.beam_mass_force(t, F0, MASS, SPEED, T, RHO, EI)
    assert np.max(np.abs(moving_beam - string)) / F0 == pytest.approx(0.0335, abs=0.002)


def test_at_rest_follows_the_beam_closed_form(at_rest):
    """v = 0, h = 0.125 m: the FE force is within 0.3 % of the beam's from 5 ms on, while the
    string closed form is 3 % away at 1 ms and the FE follows the beam's departure from it."""
    t, f, exact = at_rest[0.125]
    p_beam = exact(np.sqrt(t))
    p_string = cf.string_mass_force(t, F0, MASS, T, RHO)
    late = t >= 5e-3
    err_beam = np.abs(f - p_beam)[late] / F0
    # measured max 2.0e-3: an undamped oscillation at ~0.9 kHz (the mesh's cut-off waves, which
    # do not radiate away) kicked by the FE's initial force jump (next test). It does not shrink
    # with dt (1.8e-3 at 0.1 ms) nor h (3.2e-3, 1.4e-3, 2.0e-3, 2.4e-3 at h = 0.5, 0.25, 0.125,
    # 0.0625 m): 3e-3 at h = 0.125 m
    assert err_beam.max() < 3e-3
    # the beam-vs-string difference is resolved: at 1-20 ms it reaches 3 % and the FE follows it
    early = (t >= 1e-3) & (t <= 0.02)
    gap = (p_beam - p_string)[early] / F0
    assert np.max(np.abs(gap)) > 0.02
    assert np.max(np.abs((f - p_string)[early] / F0 - gap)) < 3e-3
    # the mean over 0.05-0.2 s: measured 2.2e-6 (1.5e-4, 2.4e-5 at h = 0.5, 0.25 m: ~h^3)
    assert abs(np.mean((f - p_beam)[t >= MEAN_FROM])) / F0 < 2e-5


def test_at_rest_initial_force_jump_is_first_order(at_rest):
    """At t = 0 the FE wire puts a finite mass under the head, so the force starts at
    F0 m_w / (m + m_w) instead of 0, m_w ~ rhoA h: an error exactly of order h."""
    hs = sorted(at_rest)
    jumps = [_errors(*at_rest[h])["initial"] for h in hs]
    order = np.polyfit(np.log(hs), np.log(jumps), 1)[0]
    # measured 1.36e-2, 2.68e-2, 5.23e-2 at h = 0.125, 0.25, 0.5 m: order 0.97 (the next
    # term, m_w / m ~ 5 % at 0.5 m, bends the line by that much)
    assert order == pytest.approx(1.0, abs=0.05), jumps


def test_moving_raw_force_error_is_first_order(moving):
    """At 60 m/s the raw force ripples at v/h as the head crosses elements: error ~ h."""
    errs = [moving[h]["raw"] for h in MESHES]
    order = np.polyfit(np.log(MESHES), np.log(errs), 1)[0]
    # measured 0.42, 0.22, 0.12, 0.056 (order 0.95); +-0.2 for the ripple's sampling (its
    # peaks fall between steps: 0.051-0.070 at h = 0.125 m for 10 to 40 steps per element)
    assert order == pytest.approx(1.0, abs=0.2), errs


def test_moving_filtered_and_mean_force_are_much_closer(moving):
    """The 20 Hz force and the mean converge much better than the raw force."""
    for h in MESHES:
        e = moving[h]
        # measured ratios raw/filtered 67 (h = 1 m) to 30 (h = 0.125 m)
        assert e["filtered"] < e["raw"] / 20.0, (h, e["filtered"], e["raw"])
        assert e["mean"] < e["raw"] / 20.0, (h, e["mean"], e["raw"])
    filtered = [moving[h]["filtered"] for h in MESHES]
    # and they decrease with the mesh (with dt following h): measured 6.3e-3, 5.5e-3, 3.6e-3,
    # 1.9e-3 (filtered), 7.0e-3 ... 1.8e-3 (mean)
    assert all(a > b for a, b in zip(filtered, filtered[1:], strict=False)), filtered
    assert filtered[-1] < 3e-3


_LAGRANGE_CHATTER = pytest.mark.xfail(
    strict=True,
    raises=AssertionError,  # the contact losses or the order it checks, not a crash
    reason="known defect of the Lagrange formulation with the trapezoidal rule (gamma = 1/2; "
    "open, issue 3): at 5-10 steps per element crossed on a fine mesh the contact chatters "
    "(390 losses at h = 0.125 m, 10 steps); the elimination formulation holds contact, and so "
    "does the Lagrange one with the presets' gamma = 0.55 (test below) and with "
    "simulation.integrator = 'hht-alpha' at 10 steps per element (second order: "
    "tests/verification/test_hht_alpha.py); at 5 steps per element neither cures it",
)


@pytest.mark.parametrize(
    "formulation, h, steps_per_element",
    [("elimination", h, n) for h in (0.25, 0.125) for n in (5, 10)]
    + [("lagrange", 0.25, 10)]
    + [
        pytest.param("lagrange", h, n, marks=_LAGRANGE_CHATTER)
        for h, n in ((0.25, 5), (0.125, 5), (0.125, 10))
    ],
)
def test_held_mass_stays_in_contact_at_coarse_steps(formulation, h, steps_per_element):
    """The exact force rises monotonically from 0 to F0: the head never separates. At 5 and 10
    steps per element crossed (the runs `check_run` accepts from 2) the solver must not make
    it chatter, and the force must stay near the closed form's range."""
    dt = h / (steps_per_element * SPEED)
    t, f = _run(h, SPEED, dt, formulation == "lagrange")  # asserts: no loss of contact
    # the raw force stays within [0, F0 (1 + ripple)]: the ripple is ~0.42 h/m F0 (the first-
    # order raw error above); measured max 111 N, 126 N (h = 0.25 m) and 114 N, 122 N
    # (h = 0.125 m) at 5 and 10 steps per element
    assert f.min() >= 0.0
    assert f.max() < F0 * (1.0 + 0.42 * h / 1.0) * 1.1


@pytest.mark.parametrize("h, steps_per_element", [(0.25, 10), (0.125, 10)])
def test_held_mass_stays_in_contact_with_the_presets_newmark(h, steps_per_element):
    """The presets' gamma = 0.55 (beta = (gamma + 1/2)^2 / 4) damps the 2-step oscillation of
    the acceleration-level constraint: at 10 steps per element, the least that simulate()
    accepts with compatibility contact, the case that chatters at gamma = 1/2 (390 losses at
    h = 0.125 m) holds contact. (At 5 steps per element it still loses contact: that is why
    simulate() asks for 10.)"""
    gamma = pantodyn.load_config("en50318-2002").simulation.newmark_gamma
    assert gamma > 0.5
    dt = h / (steps_per_element * SPEED)
    t, f = _run(h, SPEED, dt, lagrange=True, gamma=gamma)  # asserts: no loss of contact
    # as the gamma = 1/2 elimination test above: force within [0, F0 (1 + ripple)]; measured
    # 1.6 ... 129.8 N at h = 0.125 m, 10 steps per element
    assert f.min() >= 0.0
    assert f.max() < F0 * (1.0 + 0.42 * h / 1.0) * 1.1
