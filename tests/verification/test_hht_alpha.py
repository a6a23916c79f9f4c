r"""HHT-alpha time integration (NewmarkSolver(integrator="hht-alpha")): accuracy, damping, and
the compatibility-contact cases where the trapezoidal rule chatters.

HHT-alpha (Hilber, Hughes & Taylor 1977; Hughes, *The Finite Element Method*, sec. 9.3):
``M a_{n+1} + (1+alpha)(C v + K d - F)_{n+1} - alpha (C v + K d - F)_n = 0`` with Newmark's
updates, beta = (1 - alpha)^2 / 4, gamma = 1/2 - alpha, -1/3 <= alpha <= 0. What is checked:

- single-degree-of-freedom oscillators (the settings of test_dynamics_integrators.py, its
  helpers): second order in free flight and in contact (both formulations), and the numerical
  damping per step equal to the amplification matrix's (computed from the formulas below), with
  the published high-frequency limit rho_inf = (1 + alpha) / (1 - alpha);
- alpha = 0 is the trapezoidal rule, bit for bit;
- the runs where the trapezoidal rule's Lagrange formulation chatters (strict xfails
  `_LAGRANGE_WIRE` in test_dynamics_energy.py, `_LAGRANGE_CHATTER` in
  test_dynamics_mass_contact.py): which of them HHT-alpha holds in contact, and that its errors
  converge at second order there.
"""

from __future__ import annotations

import numpy as np
import pytest

from pantodyn.analysis import lowpass
from pantodyn.contact import CompatibilityContact
from pantodyn.solvers.newmark import NewmarkSolver

from . import test_dynamics_energy as energy
from . import test_dynamics_integrators as sdof
from . import test_dynamics_mass_contact as held
from .one_mode import one_mode

ALPHAS = (-0.05, -0.3)


def _hht(alpha):
    return {"integrator": "hht-alpha", "alpha": alpha}


# -- amplification matrix ---------------------------------------------------------------------
def amplification_matrix(alpha: float, omega_h: float) -> np.ndarray:
    """HHT-alpha's amplification matrix for q'' + omega^2 q = 0 (Hughes 2000, sec. 9.3), on
    x = (q, h q', h^2 q''): x_{n+1} = A x_n, from the three equations of a step

    q_{n+1} = q_n + h q'_n + h^2 ((1/2 - beta) q''_n + beta q''_{n+1}),
    h q'_{n+1} = h q'_n + h^2 ((1 - gamma) q''_n + gamma q''_{n+1}),
    h^2 q''_{n+1} + (1 + alpha) Omega^2 q_{n+1} - alpha Omega^2 q_n = 0,  Omega = omega h.
    """
    beta, gamma = (1.0 - alpha) ** 2 / 4.0, 0.5 - alpha
    w2 = omega_h**2
    lhs = np.array([[1.0, 0.0, -beta], [0.0, 1.0, -gamma], [(1.0 + alpha) * w2, 0.0, 1.0]])
    rhs = np.array([[1.0, 1.0, 0.5 - beta], [0.0, 1.0, 1.0 - gamma], [alpha * w2, 0.0, 0.0]])
    return np.linalg.solve(lhs, rhs)


def principal_roots(alpha: float, omega_h: float) -> np.ndarray:
    """The two principal eigenvalues (the largest in modulus; the third, spurious one is
    real and small: |lambda_3| <= alpha / (alpha - 1))."""
    ev = np.linalg.eigvals(amplification_matrix(alpha, omega_h))
    return ev[np.argsort(np.abs(ev))[1:]]


def test_amplification_matrix_limits():
    """The formulas reproduce the published limits: alpha = 0 is the trapezoidal rule
    (|lambda| = 1 at any omega h), and HHT's spectral radius tends to (1 + alpha) / (1 - alpha)
    as omega h -> infinity (Hilber et al. 1977)."""
    for om in (0.1, 1.0, 10.0, 1e3):
        assert np.abs(principal_roots(0.0, om)) == pytest.approx([1.0, 1.0], abs=1e-12)
    for alpha in ALPHAS:
        rho = np.max(np.abs(np.linalg.eigvals(amplification_matrix(alpha, 1e7))))
        assert rho == pytest.approx((1 + alpha) / (1 - alpha), rel=1e-9)
        # and low frequencies are hardly damped: the damping ratio -ln|lambda| / arg(lambda)
        # falls like (omega h)^3 (computed 5.6e-3 (omega h)^3 at alpha = -0.05, 1.8e-2 at -0.3)
        lam = principal_roots(alpha, 0.01)[0]
        assert -np.log(abs(lam)) / abs(np.angle(lam)) < 0.03 * 0.01**3


# -- single-degree-of-freedom oscillators --------------------------------------------------------
# measured fitted orders (TIME_STEPS, omega dt = 0.15 ... 0.019): see each test. The band 1.9-2.1
# is the task's; the neighbouring orders (1: Newmark with gamma > 1/2) are far outside it
HHT_ORDER_BAND = (1.9, 2.1)


@pytest.mark.parametrize("alpha", ALPHAS)
@pytest.mark.parametrize("zeta", [0.0, 0.05], ids=["undamped", "damped"])
def test_hht_free_flight_is_second_order(alpha, zeta):
    """One-mode wire (free vibration) and the pantograph's step response, as the Newmark test
    of test_dynamics_integrators.py, with HHT-alpha."""
    omega = one_mode(0.0)[1]
    st, _ = one_mode(2 * zeta * omega)
    err_s, err_y = [], []
    for dt in sdof.TIME_STEPS:
        t, s, y = sdof._free_flight(sdof._solver("newmark", st, dt, **_hht(alpha)), [1.0])
        err_s.append(sdof._rel(s[:, 0], sdof._damped_free(t, omega, zeta, 1.0)))
        err_y.append(sdof._rel(y, sdof._step_response(t, sdof.M0, sdof.C0, sdof.K0, sdof.F0)))
    # measured orders 1.997-1.999 (wire) and 2.000 (pantograph) for both alphas and zetas
    for errors in (err_s, err_y):
        order = sdof._order(sdof.TIME_STEPS, errors)
        assert HHT_ORDER_BAND[0] < order < HHT_ORDER_BAND[1], (order, errors)
    # level at the finest step (omega dt = 0.019): measured 6.0e-4 / 2.5e-4 (alpha = -0.05,
    # undamped / damped) and 7.9e-4 / 3.3e-4 (alpha = -0.3), against Newmark's 5.3e-4: HHT's
    # phase error is a little larger; the bound as the Newmark test's
    assert max(err_s[-1], err_y[-1]) < 2e-3


@pytest.mark.parametrize("formulation", ["lagrange", "elimination"])
def test_hht_in_contact_head_on_one_mode_is_second_order(formulation):
    """Head held on the one-mode wire at rest (test_dynamics_integrators.py): position and
    contact force converge at second order with HHT-alpha through either formulation of the
    constraint (the force is the HHT multiplier lambda_{n+1}, or the head's HHT equation)."""
    zeta, alpha = 0.02, -0.1
    st, omega = one_mode(2 * zeta * one_mode(0.0)[1])
    phi = float(st.contact_vectors(sdof.X0)[0][0])
    m_eff = 1.0 + sdof.M0 * phi**2
    c_eff = st.C[0, 0] + sdof.C0 * phi**2
    k_eff = omega**2 + sdof.K0 * phi**2
    errors, errors_f = [], []
    for dt in sdof.TIME_STEPS:
        sol = sdof._solver("newmark", st, dt, imposition=formulation, **_hht(alpha))
        state = sol.initial_state()
        ts, qs, fs = [0.0], [state.s[0]], [state.force]
        for _ in range(int(round(sdof.DURATION / dt))):
            state = sol._step(state, dt, True)
            ts.append(state.t)
            qs.append(state.s[0])
            fs.append(state.force)
        t = np.array(ts)
        errors.append(
            sdof._rel(np.array(qs), sdof._step_response(t, m_eff, c_eff, k_eff, sdof.F0 * phi))
        )
        f_ex = sdof._contact_force_exact(t, m_eff, c_eff, k_eff, phi)
        errors_f.append(float(np.max(np.abs(np.array(fs) - f_ex)) / sdof.F0))
    # measured orders 1.999 (position: errors 1.2e-2 ... 1.9e-4) and 1.999 (force: 2.8e-3 ...
    # 4.4e-5 F0), the two formulations equal to 1e-9
    for errs in (errors, errors_f):
        order = sdof._order(sdof.TIME_STEPS, errs)
        assert HHT_ORDER_BAND[0] < order < HHT_ORDER_BAND[1], (order, errs)


def _march_free(sol, n_steps):
    """The one-mode wire from q = 1 at rest, n_steps of sol._step in free flight: q_n."""
    _, s, _ = sdof._free_flight(sol, np.ones(sol.structure.n), n_steps)
    return s[:, 0]


@pytest.mark.parametrize("alpha", [-0.05, -0.1, -0.3])
@pytest.mark.parametrize("omega_h", [0.5, 1.0, 2.0, 1e3])
def test_hht_numerical_damping_matches_the_amplification_matrix(alpha, omega_h):
    """The simulated decay per step (and per cycle) equals the amplification matrix's.

    Once the spurious root has died out relative to the principal pair (the first
    ``start`` steps, (|lambda_3| / |lambda_1|)^start < 1e-15: 6 to 151 steps), q_n is a
    combination of the principal pair only, so it obeys q_{n+1} = p q_n + q q_{n-1} with
    p = lambda_1 + lambda_2, q = -lambda_1 lambda_2 exactly; p and q are fitted by least
    squares to the simulated q_n and compared with the eigenvalues of the matrix. Only
    round-off separates them (measured relative differences <= 5e-12 for p, <= 1.3e-13
    for q): 1e-9 leaves a factor 200 over them."""
    st, omega = one_mode(0.0)
    sol = sdof._solver("newmark", st, omega_h / omega, **_hht(alpha))
    lam = principal_roots(alpha, omega_h)
    ev = np.sort(np.abs(np.linalg.eigvals(amplification_matrix(alpha, omega_h))))
    start = int(np.ceil(np.log(1e-15) / np.log(ev[0] / ev[1])))
    q = _march_free(sol, start + 60)[start:]
    X = np.stack([q[1:-1], q[:-2]], axis=1)
    (p_fit, q_fit), *_ = np.linalg.lstsq(X, q[2:], rcond=None)
    p_mat, q_mat = float(np.real(lam.sum())), float(-np.real(lam.prod()))
    assert p_fit == pytest.approx(p_mat, rel=1e-9, abs=1e-12)
    assert q_fit == pytest.approx(q_mat, rel=1e-9)
    # the decay per step |lambda| = sqrt(lambda_1 lambda_2) and, while the pair is complex,
    # per cycle |lambda|^(2 pi / arg lambda) = exp(-2 pi xi), xi the algorithmic damping ratio
    rho = np.sqrt(-q_fit)
    assert rho == pytest.approx(np.max(np.abs(lam)), rel=1e-9)
    if omega_h < 10:
        # the simulated decay per cycle, rho^(2 pi / theta) with theta the fitted phase per
        # step, against the matrix's algorithmic damping ratio xi: exp(-2 pi xi)
        theta_fit = np.arccos(p_fit / (2.0 * rho))
        xi = -np.log(np.abs(lam[0])) / abs(np.angle(lam[0]))
        assert rho ** (2 * np.pi / theta_fit) == pytest.approx(np.exp(-2 * np.pi * xi), rel=1e-9)
        # HHT's damping ratios at these omega h (computed from the matrix: 0.063 % at alpha =
        # -0.05, omega h = 0.5 ... 4.4 % at alpha = -0.3, omega h = 2)
        assert 5e-4 < xi < 0.05
    else:
        # the high-frequency limit: rho -> (1 + alpha) / (1 - alpha); at omega h = 1e3 the
        # matrix's radius is above it by 1e-6 (alpha = -0.05) to 2.8e-4 (alpha = -0.3)
        assert rho == pytest.approx((1 + alpha) / (1 - alpha), rel=5e-4)


# -- alpha = 0 is Newmark's trapezoidal rule -------------------------------------------------------
@pytest.mark.parametrize("case, lagrange", [("wire", True), ("wire", False), ("catenary", True)])
def test_alpha_zero_reproduces_the_trapezoidal_rule_bit_for_bit(case, lagrange):
    """HHT with alpha = 0 runs its own code path (the alpha terms multiplied by 0, the inertia
    by 1) and must give Newmark's beta = 1/4, gamma = 1/2 to the last bit, events included."""
    st, pan, speed, x0 = energy.CASES[case]()
    records = []
    for kw in ({"beta": 0.25, "gamma": 0.5}, _hht(0.0)):
        sol = NewmarkSolver(
            st,
            pan,
            CompatibilityContact(imposition="lagrange" if lagrange else "elimination"),
            speed=speed,
            time_step=2.0**-11,
            x_start=x0,
            x_end=x0 + speed * energy.DURATION,
            **kw,
        )
        rec = []
        sol.run(observer=lambda s, rec=rec: rec.append(np.concatenate([[s.t, s.force], s.s, s.y])))
        assert sol.counters["node_crossings"] > 0
        records.append(np.array(rec))
    assert sol.beta == 0.25 and sol.gamma == 0.5
    assert np.array_equal(records[0], records[1])


# -- the chatter cases of the trapezoidal rule ----------------------------------------------------
def _energy_run(case, k, alpha, lagrange=True):
    """One run of test_dynamics_energy's cases with HHT: t, energy, work of the loads, force."""
    st, pan, speed, x0 = energy.CASES[case]()
    sol = NewmarkSolver(
        st,
        pan,
        CompatibilityContact(imposition="lagrange" if lagrange else "elimination"),
        speed=speed,
        time_step=2.0**-k,
        x_start=x0,
        x_end=x0 + speed * energy.DURATION,
        **_hht(alpha),
    )
    Mp, Kp = np.diag(pan.mass), pan.stiffness
    rec = []

    def observe(s):
        cp = sol.contact_point(s.t)
        e = (
            0.5 * s.sd @ (st.M @ s.sd)
            + 0.5 * s.s @ (st.K @ s.s)
            + 0.5 * s.yd @ (Mp @ s.yd)
            + 0.5 * s.y @ (Kp @ s.y)
        )
        rec.append((s.t, e, pan.force @ s.yd - s.force * speed * (cp.zs1 + cp.n1 @ s.s), s.force))

    sol.run(observer=observe)
    t, e, power, f = np.array(rec).T
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))])
    return {"t": t, "energy": e, "work": work, "force": f, "solver": sol}


def _balance(run):
    change = run["energy"] - run["energy"][0]
    return float(np.max(np.abs(change - run["work"])) / np.max(np.abs(change)))


def _fitted_order(ks, errors):
    return float(np.polyfit(np.log(2.0 ** -np.array(ks)), np.log(errors), 1)[0])


@pytest.mark.parametrize("alpha", [-0.05, -0.1])
def test_hht_wire_lagrange_holds_contact_and_balance_converges(alpha):
    """The `_LAGRANGE_WIRE` case (undamped wire, 64 m/s, h = 0.25 m) with HHT-alpha from 8 to
    64 steps per element: contact held (the trapezoidal rule loses it 14 times at 8 steps
    per element, dt = 2^-11 s), and the energy balance closes at order 2.

    HHT dissipates, so the balance does not close exactly; but its damping ratio falls like
    (omega h)^3 (test_amplification_matrix_limits), an energy loss per unit time of order
    omega^4 dt^3 for the resolved modes: the balance's error is then the integration error,
    order 2, and must fall like dt^2 as for Newmark (a first-order leak would show as 1)."""
    ks = (11, 12, 13, 14)
    errors = []
    for k in ks:
        run = _energy_run("wire", k, alpha)
        sol = run["solver"]
        assert sol.counters["contact_losses"] == 0, (k, sol.counters)
        assert sol.counters["node_crossings"] > 0
        errors.append(_balance(run))
    order = _fitted_order(ks, errors)
    # measured (alpha = -0.05): 1.6e-3, 3.9e-4, 1.2e-4, 2.9e-5, order 1.93 (alpha = -0.1 lies
    # in the same band). The band as the Newmark test's, 1.6-2.4
    assert 1.6 < order < 2.4, errors
    assert errors[-1] < 1e-4, errors


_HHT_WIRE_COARSEST = pytest.mark.xfail(
    strict=True,
    raises=AssertionError,  # the contact losses or the order it checks, not a crash
    reason="HHT-alpha does not cure the chatter at 4 steps per element (wire, dt = 2^-10 s): "
    "78 contact losses at alpha = -0.05, as Newmark with gamma = 0.55; it is not "
    "a high-frequency oscillation that numerical damping removes (more damping, alpha = "
    "-1/3, does not help either; docs/dynamics.md)",
)


@pytest.mark.parametrize("alpha", [pytest.param(-0.05, marks=_HHT_WIRE_COARSEST)])
def test_hht_wire_lagrange_holds_contact_at_four_steps_per_element(alpha):
    run = _energy_run("wire", 10, alpha)
    assert run["solver"].counters["contact_losses"] == 0


def test_hht_catenary_lagrange_converges_at_second_order():
    """The two-span catenary (test_dynamics_energy.py) with HHT-alpha: the energy and the
    20 Hz contact force against a fine-step reference (dt = 2^-15 s) converge at order 2.
    (Imposing the acceleration-level constraint at t_{n+1} instead of HHT's shifted instant
    gave the filtered force an O(alpha dt) error: ratios 3.1, 2.7, 2.7 per halving.)"""
    alpha, ks, k_ref = -0.05, (10, 11, 12, 13), 15
    ref = _energy_run("catenary", k_ref, alpha)
    e_err, f_err = [], []
    for k in ks:
        run = _energy_run("catenary", k, alpha)
        assert run["solver"].counters["contact_losses"] == 0
        n = len(run["t"])
        sub = slice(None, None, 2 ** (k_ref - k))
        e_ref, f_ref = ref["energy"][sub][:n], ref["force"][sub][:n]
        assert np.allclose(ref["t"][sub][:n], run["t"], rtol=0, atol=1e-12)
        e_err.append(np.max(np.abs(run["energy"] - e_ref)) / np.max(np.abs(e_ref - e_ref[0])))
        t = run["t"]
        filt = lowpass(t, run["force"] - f_ref, 20.0, 4)
        inner = (t > 0.05) & (t < energy.DURATION - 0.05)  # clear of the filter's ends
        f_err.append(np.max(np.abs(filt[inner])))
    # measured energy 1.2e-3, 4.6e-4, 1.1e-4, 2.7e-5 (order 1.86) and 20 Hz force 7.8e-2,
    # 2.6e-2, 6.8e-3, 1.7e-3 N (order 1.87) against dt = 2^-16 s; the band 1.6-2.4 as above
    for errs in (e_err, f_err):
        assert 1.6 < _fitted_order(ks, errs) < 2.4, errs
    assert f_err[-1] < 5e-3, f_err


def _held_run(h, steps_per_element, alpha):
    return held._run(
        h, held.SPEED, h / (steps_per_element * held.SPEED), True, **_hht(alpha)
    )  # asserts: no loss of contact


_HHT_FIVE_STEPS = pytest.mark.xfail(
    strict=True,
    raises=AssertionError,  # the contact losses or the order it checks, not a crash
    reason="HHT-alpha does not cure the chatter at 5 steps per element (the held mass, 60 m/s): "
    "77 and 95 contact losses at h = 0.25, 0.125 m (alpha = -0.05), as Newmark with gamma = "
    "0.55 (81, 93); simulate() asks for 10 steps per element with compatibility contact",
)


@pytest.mark.parametrize("alpha", [-0.05, -0.1])
@pytest.mark.parametrize(
    "h, steps_per_element",
    [(0.25, 10), (0.125, 10)] + [pytest.param(h, 5, marks=_HHT_FIVE_STEPS) for h in (0.25, 0.125)],
)
def test_hht_held_mass_stays_in_contact(h, steps_per_element, alpha):
    """The `_LAGRANGE_CHATTER` cases with HHT-alpha: at 10 steps per element (the trapezoidal
    rule: 436 losses at h = 0.125 m) the head holds contact, the force within the bounds of
    the Newmark tests (measured 1.6 ... 130.3 N at h = 0.125 m, alpha = -0.05)."""
    t, f = _held_run(h, steps_per_element, alpha)
    assert f.min() >= 0.0
    assert f.max() < held.F0 * (1.0 + 0.42 * h / 1.0) * 1.1


def test_hht_held_mass_force_converges_at_second_order_in_dt():
    """The held mass on the h = 0.125 m mesh (the case that chatters with the trapezoidal
    rule at 10 steps per element) from 10 to 80 steps per element: the 20 Hz force and the
    mean force against a 320-steps-per-element reference converge at order 2 in dt. (Against
    the closed form the mesh's error, ~2e-3 F0 at this h, would dominate.)"""
    h, alpha = 0.125, -0.05
    steps, ref_steps = (10, 20, 40, 80), 320
    t_ref, f_ref = _held_run(h, ref_steps, alpha)
    f_err, m_err = [], []
    for n in steps:
        t, f = _held_run(h, n, alpha)
        sub = slice(None, None, ref_steps // n)
        fr = f_ref[sub][: len(t)]
        assert np.allclose(t_ref[sub][: len(t)], t, rtol=0, atol=1e-12)
        filt = lowpass(t, f - fr, 20.0, 4)
        w = (t >= held.FILTER_WINDOW[0]) & (t <= held.FILTER_WINDOW[1])
        f_err.append(float(np.max(np.abs(filt[w]))))
        m_err.append(float(abs(np.mean((f - fr)[t >= held.MEAN_FROM]))))
    # at least second order: every halving of dt divides the 20 Hz force error by more than 3
    # (local order > 1.58). Measured 0.119, 6.3e-3, 8.1e-4, 1.6e-4 N (ratios 19, 7.8, 5.0:
    # above the asymptotic 4 at 10 steps per element, tending to it). The mean force over
    # 0.05-0.2 s converges too but not monotonically per halving (0.123, 7.8e-3, 3.3e-3,
    # 8.8e-4 N: the 480 Hz element-crossing ripple's sampling enters the mean): only its level
    ratios = np.array(f_err[:-1]) / np.array(f_err[1:])
    assert np.all(ratios > 3.0), (ratios, f_err)
    assert m_err[-1] < 2e-3, m_err
    assert f_err[-1] < 1e-3, f_err
