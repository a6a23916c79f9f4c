"""Time integrators against exact single-degree-of-freedom solutions: order 4 (RK4), 2 (Newmark).

Approach (docs/verification-dynamics.md, "Integrators"): the real step functions
``RK4Solver._step`` and ``NewmarkSolver._step`` are called repeatedly on real structures, in
settings where the coupled system reduces exactly to oscillators with known solutions:

- **free flight** (``in_contact=False``): catenary and pantograph are uncoupled. The structure
  is a one-mode modal basis of a single pinned wire (an exact SDOF of circular frequency
  omega_1, the FE eigenvalue), or the full FE model started in its first eigenvector (for the
  direct solver's sparse path); the pantograph is one mass on a spring and dashpot, pushed
  by its constant uplift F0 (a forced, damped SDOF: a step response).
- **in contact** at (numerically) zero speed: the head is eliminated onto the one-mode wire, and
  the pair is the SDOF ``(1 + m0 phi^2) q'' + (c_s + c0 phi^2) q' + (omega^2 + k0 phi^2) q =
  F0 phi`` with phi the mode's value under the head; this runs through the contact law's
  coupling terms and the Woodbury solves.

The error is the largest deviation over the run (0.5 s, about 3 periods) divided by the
response's amplitude; the order is the slope of log(error) against log(dt) over a factor 8 of
dt, in the asymptotic range (errors well above round-off, omega*dt <= 0.15).
"""

from __future__ import annotations

import numpy as np
import pytest

from pantodyn.config.schema import Pantograph
from pantodyn.contact import CompatibilityContact
from pantodyn.fem.model import single_wire
from pantodyn.fem.modes import compute_modes
from pantodyn.pantograph import lumped_pantograph
from pantodyn.solvers.base import State
from pantodyn.solvers.modal import RK4Solver
from pantodyn.solvers.newmark import NewmarkSolver
from pantodyn.solvers.structure import fe_structure

from .one_mode import CREEP, ELEMENT, LENGTH, WIRE, X0, one_mode

DURATION = 0.5
TIME_STEPS = (4e-3, 2e-3, 1e-3, 5e-4)  # omega_1*dt = 0.153 ... 0.019

# pantograph: one mass on a spring and a dashpot to the car, uplift F0 on it
M0, K0, C0, F0 = 2.0, 800.0, 8.0, 100.0  # omega_p = 20 rad/s, zeta_p = 0.1


def _pantograph():
    return lumped_pantograph(
        Pantograph(masses=[M0], stiffness=[K0], damping=[C0], static_uplift_force=F0, uplift_mass=0)
    )


def _damped_free(t, omega, zeta, q0):
    """q'' + 2 zeta omega q' + omega^2 q = 0, q(0) = q0, q'(0) = 0."""
    wd = omega * np.sqrt(1 - zeta**2)
    return q0 * np.exp(-zeta * omega * t) * (np.cos(wd * t) + zeta * omega / wd * np.sin(wd * t))


def _step_response(t, mass, damping, stiffness, force):
    """m q'' + c q' + k q = F, q(0) = q'(0) = 0."""
    omega = np.sqrt(stiffness / mass)
    zeta = damping / (2 * np.sqrt(stiffness * mass))
    return force / stiffness * (1.0 - _damped_free(t, omega, zeta, 1.0))


def _solver(kind, st, dt, imposition="lagrange", **kw):
    cls = RK4Solver if kind == "rk4" else NewmarkSolver
    return cls(
        st,
        _pantograph(),
        CompatibilityContact(imposition=imposition),
        speed=CREEP,
        time_step=dt,
        x_start=X0,
        x_end=X0 + CREEP * DURATION,
        **kw,
    )


def _free_flight(sol, s0, n_steps=None):
    """March sol._step in free flight from s = s0, y = 0 at rest for ``n_steps`` steps (default:
    DURATION); returns t, s(t), y0(t)."""
    n = sol.structure.n
    state = State(
        t=0.0,
        s=np.array(s0, dtype=float),
        sd=np.zeros(n),
        sdd=np.zeros(n),
        y=np.zeros(1),
        yd=np.zeros(1),
        ydd=np.zeros(1),
        force=0.0,
        in_contact=False,
        slack=np.zeros(0, dtype=bool),
    )
    state = sol._accelerations(state, False)  # consistent initial accelerations (Newmark)
    ts, ss, ys = [0.0], [state.s.copy()], [state.y[0]]
    for _ in range(int(round(DURATION / sol.dt)) if n_steps is None else n_steps):
        state = sol._step(state, sol.dt, False)
        assert not state.in_contact and state.force == 0.0
        ts.append(state.t)
        ss.append(state.s.copy())
        ys.append(state.y[0])
    return np.array(ts), np.array(ss), np.array(ys)


def _order(dts, errors):
    return float(np.polyfit(np.log(dts), np.log(errors), 1)[0])


def _rel(num, exact):
    return float(np.max(np.abs(num - exact)) / np.max(np.abs(exact)))


# the measured orders are 3.99-4.01 (RK4) and 1.99-2.00 (Newmark); +-0.15 allows for the
# curvature of log(error) at the coarsest step (omega*dt = 0.15: the next term of the error
# series is (omega dt)^2 ~ 2 % of the leading one) and is far from the neighbouring orders
ORDER = {"rk4": 4.0, "newmark": 2.0}
ORDER_TOL = 0.15


@pytest.mark.parametrize("kind", ["rk4", "newmark"])
@pytest.mark.parametrize("zeta", [0.0, 0.05], ids=["undamped", "damped"])
def test_free_flight_structure_and_forced_pantograph(kind, zeta):
    """One-mode wire (free vibration, damped or not) and the pantograph's step response."""
    st0, omega = one_mode(0.0)
    st, _ = one_mode(2 * zeta * omega)  # mass-proportional: c = 2 zeta omega on the mode
    assert st.C[0, 0] == pytest.approx(2 * zeta * omega, rel=1e-12, abs=1e-14)
    err_s, err_y = [], []
    for dt in TIME_STEPS:
        t, s, y = _free_flight(_solver(kind, st, dt), [1.0])
        err_s.append(_rel(s[:, 0], _damped_free(t, omega, zeta, 1.0)))
        err_y.append(_rel(y, _step_response(t, M0, C0, K0, F0)))
    for errors in (err_s, err_y):
        assert _order(TIME_STEPS, errors) == pytest.approx(ORDER[kind], abs=ORDER_TOL), errors
    # absolute level at the finest step: RK4 (omega dt)^4 omega t / 120 ~ 2e-8, Newmark's
    # phase error omega t (omega dt)^2 / 12 ~ 6e-4 (measured 1.9e-8 and 5.3e-4)
    bound = {"rk4": 1e-7, "newmark": 2e-3}[kind]
    assert max(err_s[-1], err_y[-1]) < bound


def test_newmark_fe_structure_first_eigenvector():
    """The direct solver's sparse path: the FE wire started in its first eigenvector vibrates
    as cos(omega_1 t) times it, with Newmark's period error (order 2, no amplitude decay)."""
    cat, damp = single_wire(LENGTH, WIRE, ELEMENT)
    modes = compute_modes(cat, n_modes=1)
    phi = modes.vectors[cat.free, 0]
    omega = float(modes.omega[0])
    st = fe_structure(cat, damp)
    errors, peaks = [], []
    for dt in TIME_STEPS:
        t, s, _ = _free_flight(_solver("newmark", st, dt), phi)
        q = s @ (st.M @ phi)  # modal amplitude (phi is mass-normalised)
        errors.append(_rel(q, np.cos(omega * t)))
        # no other mode is excited: the state stays on phi to round-off
        resid = s - np.outer(q, phi)
        assert np.max(np.abs(resid)) < 1e-9 * np.max(np.abs(phi))
        peaks.append(np.max(np.abs(q[len(q) // 2 :])))
    assert _order(TIME_STEPS, errors) == pytest.approx(2.0, abs=ORDER_TOL), errors
    # the average-acceleration rule adds no numerical damping: |q| peaks stay 1 (the sampled
    # peaks of cos miss the true peak by at most (omega dt / 2)^2 / 2 = 2.9e-3 at the coarsest)
    assert min(peaks) > 1.0 - 4e-3


def test_newmark_gamma_above_half_is_first_order():
    """Newmark with gamma > 1/2 is first-order accurate (Hughes 2000, sec. 9.1)."""
    st, omega = one_mode(0.0)
    errors = []
    for dt in TIME_STEPS:
        sol = _solver("newmark", st, dt, gamma=0.6, beta=0.3025)  # beta = (gamma + 1/2)^2 / 4
        t, s, _ = _free_flight(sol, [1.0])
        errors.append(_rel(s[:, 0], np.cos(omega * t)))
    # measured 1.00; the algorithmic damping (gamma - 1/2) omega^2 dt / 2 is the leading error
    assert _order(TIME_STEPS, errors) == pytest.approx(1.0, abs=ORDER_TOL), errors


@pytest.mark.parametrize("kind", ["rk4", "newmark"])
def test_in_contact_head_on_one_mode(kind):
    """Head held on the one-mode wire (at rest): an exact SDOF through the contact law."""
    zeta = 0.02
    st, omega = one_mode(2 * zeta * one_mode(0.0)[1])
    phi = float(st.contact_vectors(X0)[0][0])
    m_eff = 1.0 + M0 * phi**2
    c_eff = st.C[0, 0] + C0 * phi**2
    k_eff = omega**2 + K0 * phi**2
    errors, errors_f = [], []
    for dt in TIME_STEPS:
        sol = _solver(kind, st, dt)
        state = sol.initial_state()
        ts, qs, fs, ys = [0.0], [state.s[0]], [state.force], [state.y[0]]
        for _ in range(int(round(DURATION / dt))):
            state = sol._step(state, dt, True)
            ts.append(state.t)
            qs.append(state.s[0])
            fs.append(state.force)
            ys.append(state.y[0])
        t = np.array(ts)
        q_ex = _step_response(t, m_eff, c_eff, k_eff, F0 * phi)
        errors.append(_rel(np.array(qs), q_ex))
        # the head is the wire under it (phi is taken at X0; the creeping head has moved by
        # <= 5e-10 m, which changes phi by <= 1e-10 relative)
        assert np.allclose(ys, phi * np.array(qs), rtol=1e-9, atol=0.0)
        # the contact force (the head's equation F = F0 - m0 y'' - c0 y' - k0 y) converges
        # at the integrator's order too
        f_ex = _contact_force_exact(t, m_eff, c_eff, k_eff, phi)
        errors_f.append(float(np.max(np.abs(np.array(fs) - f_ex)) / F0))
    assert _order(TIME_STEPS, errors) == pytest.approx(ORDER[kind], abs=ORDER_TOL), errors
    assert _order(TIME_STEPS, errors_f) == pytest.approx(ORDER[kind], abs=ORDER_TOL), errors_f


def _contact_force_exact(t, m_eff, c_eff, k_eff, phi):
    """F = F0 - m0 y'' - c0 y' - k0 y with y = phi q, q the exact step response."""
    w = np.sqrt(k_eff / m_eff)
    z = c_eff / (2 * np.sqrt(k_eff * m_eff))
    wd = w * np.sqrt(1 - z * z)
    a = F0 * phi / k_eff
    e = np.exp(-z * w * t)
    q = a * (1 - e * (np.cos(wd * t) + z * w / wd * np.sin(wd * t)))
    qd = a * e * (w * w / wd) * np.sin(wd * t)
    qdd = a * (w * w / wd) * e * (wd * np.cos(wd * t) - z * w * np.sin(wd * t))
    return F0 - M0 * phi * qdd - C0 * phi * qd - K0 * phi * q
