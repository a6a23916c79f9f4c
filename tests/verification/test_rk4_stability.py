"""RK4's stable step with damping, and the sub-stepping of modal-rk4.

Classical RK4 is stable for a step h iff |R(lambda h)| <= 1 for every eigenvalue lambda of the
first-order system, R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24. A damped mode q'' + c q' +
omega^2 q = 0 has the eigenvalues s^2 + c s + omega^2 = 0: a complex pair of modulus omega when
c < 2 omega, otherwise two real roots, the fast one limiting h to 2.785 / |lambda_fast| (RK4's
interval on the negative real axis), which for an overdamped mode is far below the undamped
2 sqrt(2) / omega. ``rk4_stable_step`` finds the boundary along each eigenvalue's ray; the
solver cuts each time step into as many RK4 sub-steps as keep it stable.

Checks: the stability function against the known limits and the region's shape; an overdamped
single mode where the undamped check passes but plain RK4 blows up, integrated with automatic
sub-steps against the exact solution, with fourth order in the sub-step; and modal-rk4 on a
small line with the default corrected basis, where sub-steps are needed, against modal-newmark
and direct-newmark.
"""

from __future__ import annotations

import numpy as np
import pytest

import pantodyn
from pantodyn.analysis import lowpass
from pantodyn.config.schema import Pantograph
from pantodyn.contact import CompatibilityContact
from pantodyn.pantograph import lumped_pantograph
from pantodyn.solvers import modal
from pantodyn.solvers.base import SimulationError, State
from pantodyn.solvers.modal import (
    RK4_RAY_MIN,
    RK4_REAL_LIMIT,
    RK4_SAFETY,
    RK4_STABILITY,
    RK4Solver,
    modal_basis,
    rk4_amplification,
    rk4_ray_limit,
    rk4_stable_step,
    rk4_stable_step_matrices,
)
from pantodyn.solvers.newmark import NewmarkSolver
from pantodyn.solvers.structure import fe_structure, modal_structure

from .one_mode import CREEP, X0, one_mode


def _q_coefficients(c: float) -> list[float]:
    """(|R(t e^{i theta})|^2 - 1) / t, highest power first, for c = cos(theta)."""
    return [
        1 / 576,
        c / 72,
        c * c / 12 - 1 / 72,
        c**3 / 3 - c / 12,
        2 / 3 * c**4,
        4 / 3 * c**3,
        2 * c * c,
        2 * c,
    ]


# -- the stability function -----------------------------------------------------------------


def test_real_and_imaginary_axis_limits():
    # the real axis: the real root of (R(-x) - 1) / (-x) = 1 - x/2 + x^2/6 - x^3/24, found
    # independently by numpy's polynomial roots; the imaginary axis: |R(iy)|^2 = 1 - y^6/72 +
    # y^8/576 = 1 at y^2 = 8. Bisection to 60 halvings of 3 is exact to the last bits: 1e-14
    roots = np.roots([-1 / 24, 1 / 6, -1 / 2, 1])
    real = float(roots[np.abs(roots.imag) < 1e-12].real[0])
    assert real == pytest.approx(2.785293563405, abs=1e-12)
    assert rk4_ray_limit(-1.0)[0] == pytest.approx(real, rel=1e-14)
    assert RK4_REAL_LIMIT == pytest.approx(real, rel=1e-14)
    assert rk4_ray_limit(0.0)[0] == pytest.approx(RK4_STABILITY, rel=1e-14)
    # |R| = 1 there, to the round-off of summing R's terms (up to 2.8 in size, cancelling to
    # 1): measured 1.1e-14, bound 1e-13
    assert abs(rk4_amplification(-real)) == pytest.approx(1.0, abs=1e-13)
    # a ray into the right half-plane is unstable from the start
    assert rk4_ray_limit(0.1)[0] == 0.0


def test_ray_limit_is_the_only_crossing_of_each_ray():
    """Along every ray of the left half-plane the stable part is one interval from 0: the
    polynomial (|R|^2 - 1) / t has exactly one positive root (so the bisection of
    rk4_ray_limit, which assumes it, finds the first and only crossing), and |R| = 1 there."""
    cs = np.linspace(-1.0, 0.0, 2001)
    limits = rk4_ray_limit(cs)
    for c, r in zip(cs, limits, strict=True):
        roots = np.roots(_q_coefficients(c))
        positive = roots[(np.abs(roots.imag) < 1e-9) & (roots.real > 1e-12)].real
        assert len(positive) == 1, (c, roots)
        # np.roots (companion eigenvalues) is accurate to ~1e-13 for a simple root of this
        # well-conditioned degree-7 polynomial
        assert r == pytest.approx(positive[0], rel=1e-11)
    z = limits * (cs + 1j * np.sqrt(1.0 - cs**2))
    # |R| = 1 at the boundary to round-off of evaluating R there (terms of size ~3): 1e-13;
    # inside |R| < 1 and outside |R| > 1 (0.1 % either side: the slope of |R| across the
    # boundary is >= 0.5, so |R| moves by > 1e-3 there)
    assert np.allclose(np.abs(rk4_amplification(z)), 1.0, rtol=0.0, atol=1e-13)
    assert np.all(np.abs(rk4_amplification(0.999 * z)) < 1.0)
    assert np.all(np.abs(rk4_amplification(1.001 * z)) > 1.0)
    # the region's smallest radius in the left half-plane, used by the dense-C bound
    assert RK4_RAY_MIN <= limits.min() < RK4_RAY_MIN + 1e-4


def test_mode_stable_steps():
    """Undamped: 2 sqrt(2) / omega; overdamped (the top of the default corrected basis with
    beta = 1e-4 s): 2.785 / |lambda_fast|; underdamped: the ray's limit / omega; several modes:
    the smallest. Exact formulas against the function: 1e-13 (bisection to round-off)."""
    omega = 39000.0
    assert rk4_stable_step([omega], [0.0]) == pytest.approx(RK4_STABILITY / omega, rel=1e-13)
    c = 1e-4 * omega**2  # zeta = 1.95
    lam_fast = 0.5 * (c + np.sqrt(c * c - 4 * omega**2))  # 1.41e5 1/s
    h = rk4_stable_step([omega], [c])
    assert h == pytest.approx(RK4_REAL_LIMIT / lam_fast, rel=1e-13)
    assert h == pytest.approx(19.7e-6, rel=1e-3)  # the brief's "dt < ~20 us"
    assert omega * 62.5e-6 < RK4_STABILITY  # the undamped check would pass at 62.5 us...
    assert 62.5e-6 > 3 * h  # ...three times the stable step
    # underdamped, zeta = 0.3: the eigenvalue at cos(theta) = -0.3, modulus omega
    h_u = rk4_stable_step([100.0], [60.0])
    assert h_u == pytest.approx(rk4_ray_limit(-0.3)[0] / 100.0, rel=1e-13)
    # critically damped: a double real root at -omega
    assert rk4_stable_step([100.0], [200.0]) == pytest.approx(RK4_REAL_LIMIT / 100, rel=1e-13)
    # a rigid mode (omega = 0, c = 0) sets no limit; the smallest step wins
    assert rk4_stable_step([0.0, 100.0, omega], [0.0, 60.0, c]) == pytest.approx(h, rel=1e-15)
    assert rk4_stable_step([0.0], [0.0]) == np.inf


def test_dense_damping_matrices():
    """A coupled (dense) system: exact eigenvalues of the first-order matrix, and the bound for
    large systems. A diagonal system rotated by an orthogonal matrix has the same eigenvalues:
    the dense path must give the diagonal path's step (1e-10: the eigensolve's round-off on
    eigenvalues of modulus up to 1.4e5 is ~1e-11 relative); the bound is never larger than the
    exact step, and within its documented 15 % for an overdamped top mode at zeta ~ 2."""
    rng = np.random.default_rng(1)
    m = 60
    omega = np.sort(rng.uniform(10.0, 39000.0, m))
    c = 1e-4 * omega**2 + 0.5
    Q, _ = np.linalg.qr(rng.standard_normal((m, m)))
    K = Q @ np.diag(omega**2) @ Q.T
    C = Q @ np.diag(c) @ Q.T
    exact = rk4_stable_step(omega, c)
    assert rk4_stable_step_matrices(np.eye(m), np.diag(c), np.diag(omega**2)) == exact
    assert rk4_stable_step_matrices(np.eye(m), C, K) == pytest.approx(exact, rel=1e-10)
    # a non-identity mass: scale the coordinates (M = D^2): the same system
    d = rng.uniform(0.5, 2.0, m)
    Md, Cd, Kd = (np.diag(d) @ A @ np.diag(d) for A in (np.eye(m), C, K))
    assert rk4_stable_step_matrices(Md, Cd, Kd) == pytest.approx(exact, rel=1e-10)
    # a genuinely coupled C (a PSD perturbation): the exact step is checked by |R| <= 1
    B = 30.0 * rng.standard_normal((m, m))
    C2 = C + B @ B.T
    h2 = rk4_stable_step_matrices(np.eye(m), C2, K)
    A = np.block([[np.zeros((m, m)), np.eye(m)], [-K, -C2]])
    lam = np.linalg.eigvals(A)
    assert np.max(np.abs(rk4_amplification(lam * h2))) == pytest.approx(1.0, abs=1e-9)
    assert np.max(np.abs(rk4_amplification(lam * h2 * 1.001))) > 1.0
    # the bound (as used beyond DENSE_EIG_MAX coordinates)
    saved = modal.DENSE_EIG_MAX
    try:
        modal.DENSE_EIG_MAX = 0
        bound = rk4_stable_step_matrices(np.eye(m), C, K)
        bound2 = rk4_stable_step_matrices(np.eye(m), C2, K)
    finally:
        modal.DENSE_EIG_MAX = saved
    assert exact * 0.85 <= bound <= exact
    assert bound2 <= h2


# -- one overdamped mode ---------------------------------------------------------------------

DT = 0.026  # omega_1 * DT = 1.0: the undamped check (< 2.83) passes
M0, K0, C0, F0 = 2.0, 800.0, 8.0, 100.0  # the pantograph: 20 rad/s, zeta 0.1


def _solver(st, substeps="auto", dt=DT, duration=1.0):
    pan = lumped_pantograph(
        Pantograph(masses=[M0], stiffness=[K0], damping=[C0], static_uplift_force=F0, uplift_mass=0)
    )
    return RK4Solver(
        st,
        pan,
        CompatibilityContact(),
        speed=CREEP,
        time_step=dt,
        x_start=X0,
        x_end=X0 + CREEP * duration,
        substeps=substeps,
    )


def _start(sol, q0=1.0):
    state = State(
        t=0.0,
        s=np.array([q0]),
        sd=np.zeros(1),
        sdd=np.zeros(1),
        y=np.zeros(1),
        yd=np.zeros(1),
        ydd=np.zeros(1),
        force=0.0,
        in_contact=False,
        slack=np.zeros(0, dtype=bool),
    )
    return sol._accelerations(state, False)


def _overdamped_exact(t, omega, c):
    """q'' + c q' + omega^2 q = 0, q(0) = 1, q'(0) = 0, c > 2 omega."""
    root = np.sqrt(c * c - 4 * omega**2)
    l1, l2 = -0.5 * (c + root), -0.5 * (c - root)
    return (l2 * np.exp(l1 * t) - l1 * np.exp(l2 * t)) / (l2 - l1)


def _march(sol, n_steps):
    state = _start(sol)
    ts, qs = [0.0], [state.s[0]]
    for _ in range(n_steps):
        state = sol._step(state, sol.dt, False)
        ts.append(state.t)
        qs.append(state.s[0])
    return np.array(ts), np.array(qs)


C_OVER = 163.0  # [1/s] zeta = 2.13, |lambda_fast| DT = 4.0 > 2.785


def test_overdamped_mode_blows_up_without_substeps_and_is_exact_with_them():
    st, omega = one_mode(C_OVER)
    lam_fast = 0.5 * (C_OVER + np.sqrt(C_OVER**2 - 4 * omega**2))
    assert omega * DT < RK4_STABILITY  # the old, undamped check: passes
    assert lam_fast * DT == pytest.approx(4.0, abs=0.02)  # beyond the real-axis limit
    sol = _solver(st)
    assert sol.stable_step == pytest.approx(RK4_REAL_LIMIT / lam_fast, rel=1e-12)
    # plain RK4 steps of DT (what modal-rk4 did before sub-steps): the fast root grows by
    # |R(-4)| = 5 per step, 5^30 ~ 1e21 in 30 steps
    state = _start(sol)
    dofs = np.arange(1)
    Q, Qd = sol._pack(state, dofs)
    a = np.concatenate([state.sdd, state.ydd])
    for k in range(30):
        Q, Qd = sol._rk4(k * DT, Q, Qd, a, DT, dofs, False, None)
        a = sol._deriv((k + 1) * DT, Q, Qd, dofs, False)[0]
    assert abs(Q[0]) > 1e18
    # one sub-step per step asked for explicitly: refused, in one line, with what is needed
    with pytest.raises(SimulationError, match=r"simulation.rk4_substeps = 1 is too few") as err:
        _solver(st, substeps=1)
    assert "needs rk4_substeps >= 2" in str(err.value)
    # "auto": the fewest sub-steps within RK4_SAFETY of the limit, ceil(4.0 / (0.9 * 2.785))
    assert sol.substeps == 2 == int(np.ceil(lam_fast * DT / (RK4_SAFETY * RK4_REAL_LIMIT)))
    t, q = _march(sol, 40)
    err_auto = np.max(np.abs(q - _overdamped_exact(t, omega, C_OVER)))
    # the error is RK4's own on the fast root at z = -2 per sub-step: that component starts at
    # lambda_slow / (lambda_slow - lambda_fast) = 0.066 and is damped by R(-2)^2 = 0.11 per
    # step instead of exp(-4) = 0.018, i.e. off by 0.066 * 0.093 = 6e-3 at the first sample and
    # less later; the slow root (z = -0.12) adds ~1e-6. Measured 6.1e-3; bound 1e-2
    assert err_auto < 1e-2


def test_substeps_converge_at_fourth_order():
    """The same overdamped mode with 16, 32, 64, 128 sub-steps per step: the error against the
    exact solution falls as (h/n)^4. The sub-step's fast z is -0.25 ... -0.03 (errors 1.9e-7
    ... 4e-11, far above round-off); the pairwise orders are 4.15, 4.08, 4.04 (4.30 from 8 to
    16, where z = -0.5 is not yet asymptotic, so 8 is left out). As in
    test_dynamics_integrators.py, +-0.15 on the fitted order (measured 4.09) allows for the
    curvature of log(error) at the coarsest and is far from the neighbouring orders."""
    st, omega = one_mode(C_OVER)
    counts = (16, 32, 64, 128)
    errors = []
    for n in counts:
        sol = _solver(st, substeps=n)
        assert sol.substeps == n
        t, q = _march(sol, 40)
        errors.append(float(np.max(np.abs(q - _overdamped_exact(t, omega, C_OVER)))))
    order = -float(np.polyfit(np.log(counts), np.log(errors), 1)[0])
    assert order == pytest.approx(4.0, abs=0.15), errors


def test_shorter_steps_use_fewer_substeps():
    """Event location calls _step with a part of the time step: it is cut into sub-steps no
    longer than DT / substeps, so a step of DT in two parts is the same sequence of RK4
    sub-steps as the full one when the parts are whole sub-steps (to round-off: 1e-13)."""
    st, _ = one_mode(C_OVER)
    sol = _solver(st, substeps=4)
    assert [sol._substeps(f * DT) for f in (1.0, 0.75, 0.5, 0.3, 0.01)] == [4, 3, 2, 2, 1]
    a = sol._step(_start(sol), DT, False)
    b = sol._step(sol._step(_start(sol), 0.25 * DT, False), 0.75 * DT, False)
    assert b.t == pytest.approx(a.t, rel=1e-15)
    assert b.s[0] == pytest.approx(a.s[0], rel=1e-13)
    assert b.sd[0] == pytest.approx(a.sd[0], rel=1e-13)


# -- a small line at the default corrected basis -----------------------------------------------

# EN 50318 cut to two spans at the default numerics' mesh (0.125 m elements; the small line of
# test_dynamics_direct_vs_modal.py, finer), the preset's pantograph and Rayleigh damping
# (beta = 1e-4 s) and the fourth session's default basis: modes below 150 Hz with the dropper
# and contact corrections (over the run), 718 vectors up to 6.2 kHz (the default is 400 Hz
# since; the corrections, which set the top, are the same). Its top vectors are overdamped
# (zeta ~ 2): the stable step is 19.6 us, so dt = 0.1 ms needs 6 sub-steps (with 0.25 m
# elements the top is 1.6 kHz and 0.26 ms is stable: no sub-steps). 150 km/h from mid-span 1
# (level static profile) to x = 57.5 m, no contact loss; Newmark is the solvers' trapezoidal
# rule (beta 1/4, gamma 1/2), as in test_dynamics_direct_vs_modal.py.
SPEED = 150.0 / 3.6
LX0, LX1 = 27.5, 57.5
WINDOW = (LX0 + 10.0, LX1 - 5.0)
LINE_DT = 1e-4


@pytest.fixture(scope="module")
def line_runs():
    cfg = pantodyn.load_config(
        "en50318-2002", ["line.spans=2", "analysis.spans=[]", "mesh.element_length=0.125"]
    )
    cat = pantodyn.build_catenary(cfg)
    basis, omega = modal_basis(cat, 150.0, "droppers+contact", window=(LX0, LX1))
    st = modal_structure(cat, basis, cfg.damping, omega=omega)
    pan = lumped_pantograph(cfg.pantograph)
    common = dict(speed=SPEED, time_step=LINE_DT, x_start=LX0, x_end=LX1)
    solvers = {
        "modal-rk4": RK4Solver(st, pan, CompatibilityContact(), **common),
        "modal-newmark": NewmarkSolver(st, pan, CompatibilityContact(), **common),
        "direct-newmark": NewmarkSolver(
            fe_structure(cat, cfg.damping), pan, CompatibilityContact(), **common
        ),
    }
    runs = {}
    for name, sol in solvers.items():
        rec = []
        sol.run(observer=lambda s, rec=rec: rec.append((s.t, s.force, s.in_contact)))
        t, f, contact = np.array(rec).T
        assert contact.all() and sol.counters["contact_losses"] == 0
        runs[name] = (sol, t, f)
    return runs


def _filtered(t, f):
    x = LX0 + SPEED * t
    w = (x >= WINDOW[0]) & (x <= WINDOW[1])
    return lowpass(t, f, 20.0, 4)[w]


def test_small_line_needs_substeps_and_agrees_with_newmark(line_runs):
    sol, t, f = line_runs["modal-rk4"]
    # the basis' stable step is below dt (19.6 us, the overdamped top vectors'): the run needs
    # sub-steps, 6 (measured; the old undamped check would have allowed 72 us)
    assert sol.stable_step < LINE_DT
    assert sol.substeps == int(np.ceil(LINE_DT / (RK4_SAFETY * sol.stable_step))) == 6
    g = _filtered(t, f)
    scale = np.max(np.abs(g))
    g_modal = _filtered(*line_runs["modal-newmark"][1:])
    g_direct = _filtered(*line_runs["direct-newmark"][1:])

    def diff(a, b):
        return float(np.max(np.abs(a - b)) / scale)

    d_modal, d_direct, d_basis = diff(g, g_modal), diff(g, g_direct), diff(g_modal, g_direct)
    # against modal-newmark (the same basis: the same semi-discrete model) the tolerance of
    # test_dynamics_direct_vs_modal.py for RK4 against Newmark at 0.1 ms (filtered at 20 Hz,
    # largest difference over the largest force): 5e-5, Newmark's own time-step error there.
    # Measured 3.6e-5
    assert d_modal < 5e-5, (d_modal, d_direct, d_basis)
    # against direct-newmark the basis' truncation comes in: modal-newmark differs from it by
    # d_basis = 1.05e-3 and RK4 by 1.09e-3 (the triangle inequality allows d_basis + d_modal,
    # so RK4 adds no more than its 3.6e-5). The bound 2e-3 is for the basis, not RK4: the
    # 150 Hz basis' accuracy (statistics within 0.5 % of direct-newmark at h = 0.5 m, the
    # fourth session's modal.max_freq source) is a larger budget than its measured 1.05e-3 here
    assert d_direct < 2e-3, (d_modal, d_direct, d_basis)
