"""Modal RK4 on the full basis against direct Newmark: the same semi-discrete model.

The line: EN 50318 cut to two spans with 2 m elements (240 free DOFs, highest FE frequency
99.4 Hz), the preset's pantograph and Rayleigh damping, 150 km/h from mid-span 1 (x = 27.5 m,
where the static profile is level) to x = 57.5 m, no contact loss. The full basis is every
eigenvector of (K, M) on the free DOFs (a dense eigensolve), mass-normalised: projecting on it
is a change of coordinates, so

- Newmark on the modal structure is the direct solver in other coordinates: the forces agree
  to round-off;
- RK4 on it integrates the same equations by another rule: the difference from direct Newmark
  is the two schemes' time-step errors and falls as dt does.

The contact forces are compared low-passed at 20 Hz (the EN 50318 practice) over
x = 37.5 ... 52.5 m (away from the start transient and the filter's end effects), as the largest
difference relative to the largest force.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

import pantodyn
from pantodyn.analysis import lowpass
from pantodyn.config.schema import Damping
from pantodyn.contact import CompatibilityContact
from pantodyn.pantograph import lumped_pantograph
from pantodyn.solvers.base import SimulationError, State
from pantodyn.solvers.modal import RK4_STABILITY, RK4Solver, rk4_amplification
from pantodyn.solvers.newmark import NewmarkSolver
from pantodyn.solvers.structure import fe_structure, modal_structure

SPEED = 150.0 / 3.6
X0, X1 = 27.5, 57.5
WINDOW = (X0 + 10.0, X1 - 5.0)


@pytest.fixture(scope="module")
def line():
    cfg = pantodyn.load_config(
        "en50318-2002", ["line.spans=2", "analysis.spans=[]", "mesh.element_length=2.0"]
    )
    cat = pantodyn.build_catenary(cfg)
    M, K = cat.free_matrices()
    w2, vectors = sla.eigh(K.toarray(), M.toarray())  # all modes, M-orthonormal
    omega = np.sqrt(w2)
    return cfg, cat, vectors, omega


def _run(solver):
    rec = []
    solver.run(observer=lambda s: rec.append((s.t, s.force, s.in_contact)))
    t, f, contact = np.array(rec).T
    assert contact.all() and solver.counters["contact_losses"] == 0
    return t, f


def _solver(kind, line, dt):
    cfg, cat, vectors, omega = line
    pan = lumped_pantograph(cfg.pantograph)
    common = dict(speed=SPEED, time_step=dt, x_start=X0, x_end=X1)
    if kind == "direct":
        return NewmarkSolver(fe_structure(cat, cfg.damping), pan, CompatibilityContact(), **common)
    st = modal_structure(cat, vectors, cfg.damping, omega=omega)
    if kind == "modal-newmark":
        return NewmarkSolver(st, pan, CompatibilityContact(), **common)
    return RK4Solver(st, pan, CompatibilityContact(), **common)


def _difference(a, b):
    (t, fa), (_, fb) = a, b
    x = X0 + SPEED * t
    w = (x >= WINDOW[0]) & (x <= WINDOW[1])
    ga, gb = lowpass(t, fa, 20.0, 4), lowpass(t, fb, 20.0, 4)
    return float(np.max(np.abs(ga - gb)[w]) / np.max(np.abs(ga[w])))


def test_full_basis_is_a_change_of_coordinates(line):
    """Newmark on all modes = Newmark on the FE DOFs, to round-off."""
    direct = _run(_solver("direct", line, 2e-4))
    modal = _run(_solver("modal-newmark", line, 2e-4))
    # measured 7.6e-11 (filtered) and 4.7e-7 N on raw forces of up to 160 N (3e-9 relative:
    # the round-off of the dense 240-mode projection and of 3600 steps' Woodbury solves, grown
    # by the lightly damped high-frequency content of the raw force); bounds 1e-8 and 1e-7
    # relative
    assert _difference(direct, modal) < 1e-8
    assert np.max(np.abs(direct[1] - modal[1])) < 1e-7 * np.max(np.abs(direct[1]))


@pytest.mark.slow
def test_rk4_full_basis_converges_to_direct_newmark(line):
    """RK4 (full basis) and direct Newmark approach each other as dt falls."""
    omega_max = line[3].max()
    diffs = {}
    for dt in (2e-4, 1e-4):
        assert omega_max * dt < RK4_STABILITY  # 0.12 and 0.06 against 2.83
        diffs[dt] = _difference(_run(_solver("direct", line, dt)), _run(_solver("rk4", line, dt)))
    # measured 7.2e-5 and 1.7e-5: second order (ratio 4.2). Between the two steps direct Newmark
    # moves by 5.4e-5 and RK4 by 4.0e-6, so the difference is Newmark's own time-step error
    # (Richardson: 5.4e-5 / 3 = 1.8e-5 at 0.1 ms), not a model difference. Bounds: a ratio
    # of at least 2.5 (order > 1.3) and 5e-5 (about three times that error estimate)
    assert diffs[1e-4] < diffs[2e-4] / 2.5, diffs
    assert diffs[1e-4] < 5e-5, diffs


def test_rk4_step_check_and_stability_limit(line):
    """RK4's limit on the imaginary axis, |omega dt| < 2 sqrt(2), on the undamped full basis:
    the solver finds it as its stable step, refuses an explicit sub-step count beyond it,
    sub-steps beyond it by itself ("auto"), and the highest mode, integrated alone, grows or
    decays per classical RK4 step exactly by the amplification factor |R(i omega h)|."""
    cfg, cat, vectors, omega = line
    w_max = float(omega.max())
    pan = lumped_pantograph(cfg.pantograph)
    st = modal_structure(cat, vectors, Damping(kind="rayleigh"))  # undamped
    limit = RK4_STABILITY / w_max

    def make(dt, substeps="auto"):
        return RK4Solver(
            st,
            pan,
            CompatibilityContact(),
            speed=SPEED,
            time_step=dt,
            x_start=X0,
            x_end=X1,
            substeps=substeps,
        )

    sol = make(0.95 * limit, substeps=1)
    # the pantograph's own modes (<= 4 Hz) are far slower: the top structural mode binds;
    # the bisection is exact to round-off
    assert sol.stable_step == pytest.approx(limit, rel=1e-12)
    with pytest.raises(SimulationError, match="rk4_substeps = 1 is too few") as err:
        make(1.01 * limit, substeps=1)
    assert "needs rk4_substeps >= 2" in str(err.value) and "\n" not in str(err.value)
    assert make(1.01 * limit).substeps == 2
    top = int(np.argmax(omega))
    n = st.n

    def at_rest_but_top(sol):
        s0 = np.zeros(n)
        s0[top] = 1e-6  # small: no dropper goes slack (that would couple the modes)
        state = State(
            t=0.0,
            s=s0,
            sd=np.zeros(n),
            sdd=np.zeros(n),
            y=np.zeros(pan.n),
            yd=np.zeros(pan.n),
            ydd=np.zeros(pan.n),
            force=0.0,
            in_contact=False,
            slack=np.zeros(len(cat.static.dropper_elongation), dtype=bool),
        )
        return sol._accelerations(state, False)

    def amplitude(s, sd):
        return np.hypot(s[top], sd[top] / w_max) / 1e-6

    steps = 20
    dofs = np.arange(pan.n)
    for ratio in (0.95, 1.03):
        # one classical RK4 step of h (the solver's sub-step), beyond the limit too
        h = ratio * limit
        state = at_rest_but_top(sol)
        Q, Qd = sol._pack(state, dofs)
        a = np.concatenate([state.sdd, state.ydd])
        for k in range(steps):
            Q, Qd = sol._rk4(k * h, Q, Qd, a, h, dofs, False, None)
            a, _, slack = sol._deriv((k + 1) * h, Q, Qd, dofs, False)
            assert not slack.any()
        growth = abs(rk4_amplification(1j * w_max * h)) ** steps
        # the energy norm of a mode scales by |R| per step exactly (the step matrix is normal)
        assert amplitude(Q[:n], Qd[:n]) == pytest.approx(growth, rel=1e-9)
        assert (growth < 1.0) == (ratio < 1.0)
        # the other modes stay at rest (free flight: modes are uncoupled)
        assert np.max(np.abs(np.delete(Q[:n], top))) < 1e-12 * 1e-6
    # "auto" beyond the limit: each step is two sub-steps of half of it, stable, by the same
    # factor
    dt = 1.03 * limit
    sol = make(dt)
    state = at_rest_but_top(sol)
    for _ in range(steps):
        state = sol._step(state, dt, False)
    growth = abs(rk4_amplification(0.5j * w_max * dt)) ** (2 * steps)
    assert amplitude(state.s, state.sd) == pytest.approx(growth, rel=1e-9)
    assert growth < 1.0
