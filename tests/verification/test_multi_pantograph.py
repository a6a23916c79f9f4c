"""Several pantographs on one line (``train.pantograph_offsets``; pantodyn.solvers.train).

- two constant forces moving on a wire, before any reflection: the wire is linear, so each
  head sits at its own single-force height (the closed form of test_dynamics_moving_load.py:
  F0 t / Z on a string, less the tensioned beam's kink rounding and the head's lag) plus the
  other force's triangle there (notes s.7), once the other force's front has passed it;
- a trailing pantograph the leading one's waves cannot reach within the run runs as if it were
  alone: its force and head history equal a single-pantograph run over the same positions;
- with one pantograph the train's solvers are the single-contact solvers (to round-off), for
  every solver and contact law;
- displacement compatibility holds at every head in contact at every step end (the Lagrange
  multipliers and the elimination), with losses and regains of both heads;
- the momentum balance of each pantograph (test_dynamics_momentum.py) closes with two.
"""

from __future__ import annotations

import numpy as np
import pytest

from pantodyn.analysis import lowpass
from pantodyn.config import load_config
from pantodyn.config.schema import Pantograph, Wire
from pantodyn.constants import KMH
from pantodyn.contact import CompatibilityContact
from pantodyn.fem.model import build_catenary, single_wire
from pantodyn.pantograph import lumped_pantograph
from pantodyn.simulation import _contact_law, friction_factor, resolve_run, run_extent
from pantodyn.solvers.newmark import NewmarkSolver
from pantodyn.solvers.registry import make_solver, make_train_solver
from pantodyn.solvers.structure import fe_structure
from pantodyn.solvers.train_newmark import TrainNewmarkSolver
from tolerances import MOMENTUM_HALVING_RATIO, MOMENTUM_STEP_MEAN_SHARE

from . import dynamics_closed_forms as cf

T, RHO, EI = 20000.0, 1.35, 195.0
WIRE = Wire(tension=T, linear_mass=RHO, bending_stiffness=EI)
F0, HEAD = 120.0, 0.01
C = cf.wave_speed(T, RHO)
Z = cf.impedance(T, RHO)
LENGTH, H, V = 120.0, 0.25, 60.0
DT = H / (20 * V)  # 20 steps per element, as test_dynamics_moving_load.py

#: the trains here are short lines' physics checks: that a leading pantograph starting late has
#: its start-up in its statistics (the ShortRunIn note) is tested in test_analysis_settling.py
pytestmark = pytest.mark.filterwarnings("ignore::pantodyn.simulation.ShortRunIn")


def _force_pantograph(head=HEAD):
    """A light head without springs pressed up by F0: a constant force on the wire."""
    return lumped_pantograph(
        Pantograph(
            masses=[head], stiffness=[0.0], damping=[0.0], static_uplift_force=F0, uplift_mass=0
        )
    )


def _wire_run(x0, duration, offsets=None, head=HEAD, pantograph=None):
    """A single pantograph (offsets None) or a train on the pinned wire; the records. The
    pantograph: a constant force (a light ``head`` pressed up by F0), or ``pantograph``."""
    pan = _force_pantograph(head) if pantograph is None else lumped_pantograph(pantograph)
    cat, damp = single_wire(LENGTH, WIRE, H)
    st = fe_structure(cat, damp)
    # HHT-alpha as the presets: the trapezoidal rule leaves the constrained light head's
    # parasitic oscillation undamped, and two runs that differ by round-off (1e-13 N) drift
    # apart by 0.3 N within 100 steps (growth ~1.2 per step; simulation.py's
    # LAGRANGE_MIN_DAMPING)
    common = dict(speed=V, time_step=DT, x_start=x0, x_end=x0 + V * duration)
    common.update(integrator="hht-alpha", alpha=-0.05)
    if offsets is None:
        sol = NewmarkSolver(st, pan, CompatibilityContact(), **common)
    else:
        k = len(offsets)
        sol = TrainNewmarkSolver(
            st,
            [pan] * k,
            [CompatibilityContact()] * k,
            offsets=offsets,
            **common,
        )
    rec = []
    sol.run(observer=lambda s: rec.append((s.t, np.atleast_1d(s.force), s.y.copy())))
    t = np.array([r[0] for r in rec])
    force = np.array([r[1] for r in rec])
    y = np.array([r[2] for r in rec])
    return sol, t, force, y


def _triangle(x, t, x_load):
    """A string's deflection at x [m] at t [s] under F0 started at x_load - V t at rest."""
    start = x_load - V * t
    ahead, behind = cf.string_moving_force_slopes(F0, V, T, RHO)
    peak = F0 * t / Z
    if x >= x_load:
        return max(peak + ahead * (x - x_load), 0.0) if x <= start + C * t else 0.0
    return max(peak - behind * (x_load - x), 0.0) if x >= start - C * t else 0.0


def test_two_moving_forces_superpose():
    """Each head at its own closed-form height plus the other force's triangle there."""
    d, x0, duration = 10.0, 50.0, 0.25
    # a 1 mg head: each jump of the wire's velocity under a head (its start, the other
    # force's front passing) costs the head's momentum m F0/Z, i.e. a height m F0/Z^2 = 1.1e-6
    # m (1.2e-5 of the height) that spreads along the wire; with 0.01 kg the four such lags
    # would stand at 5e-4 and need their own bookkeeping
    sol, t, _, y = _wire_run(x0, duration, offsets=[0.0, d], head=1e-3)
    assert sol.counters["contact_losses"] == 0 and np.all(sol.offsets == [0.0, d])
    # compared once the trailing force's front has passed the leading head by 3 m (the
    # beam's dispersion runs ahead of a front: 0.7 m short of it the leading head is 1.4 %
    # off the string's value; test_dynamics_moving_load.py's MARGIN_FRONT) and before any
    # reflection (the fronts stay inside the 120 m wire)
    t_from = (d + 3.0) / (C - V)
    assert C * duration < x0 - d and x0 + C * duration < LENGTH
    own = F0 * t / Z - cf.beam_kink_rounding(F0, V, T, RHO, EI)
    errs = []
    for i in np.flatnonzero(t >= t_from):
        x1 = x0 + V * t[i]
        lead = own[i] + _triangle(x1, t[i], x1 - d)
        trail = own[i] + _triangle(x1 - d, t[i], x1)
        errs.append((y[i, 0] / lead - 1.0, y[i, 1] / trail - 1.0))
    errs = np.abs(np.array(errs))
    assert len(errs) > 100
    # one force alone is within 1.4e-4 of its beam-corrected closed form at h = 0.25 m over
    # these times (8.3e-5 at 0.25 s; test_dynamics_moving_load.py); the superposed heights
    # measured up to 1.0e-4 (leading), 7e-5 (trailing), 2e-5 at h = 0.125 m. 3e-4 is twice
    # the single force's error with room for the front's tail, while a missing or doubled
    # triangle (the other force's 19 to 78 % of the height here) fails by far
    assert errs.max() < 3e-4, errs.max(axis=0)
    # the superposition is not trivial: the other force adds a sizeable share
    x1 = x0 + V * t[-1]
    assert _triangle(x1, t[-1], x1 - d) > 0.3 * own[-1]
    assert _triangle(x1 - d, t[-1], x1) > 0.7 * own[-1]


def test_trailing_pantograph_out_of_reach_runs_alone():
    """A trailing head the leading one's waves cannot reach: the single-pantograph history."""
    d, x0, duration = 50.0, 80.0, 0.1
    # the leading force's rear front (c + v) t behind it and the trailing force's front
    # (c - v) t ahead of it stay 30 m or more from the other head, every front on the wire
    assert (C + V) * duration < d - 30.0 and x0 - d - C * duration > 0.0
    assert x0 + C * duration < LENGTH
    pan = Pantograph()  # the default two-mass pantograph (7.2 kg head)
    _, t, force, y = _wire_run(x0, duration, offsets=[0.0, d], pantograph=pan)
    _, t1, f_lead, y_lead = _wire_run(x0, duration, pantograph=pan)
    _, t2, f_trail, y_trail = _wire_run(x0 - d, duration, pantograph=pan)
    assert np.array_equal(t, t1) and np.array_equal(t, t2)
    trail_head = len(pan.masses)  # the trailing pantograph's head in the stacked masses
    # the wire is linear and the heads' regions are 30 m apart: the implicit step couples
    # them only through the factorisation's far field, exponentially small (decay length
    # c dt / 2 = 1.3 cm). The runs differ by round-off, which the constrained head's
    # two-step parasitic oscillation amplifies alike in both from about 0.07 s on (raw
    # forces then differ by up to 0.085 N, the same in a train with one pantograph's two
    # runs shifted by an ulp); what the statistics see, the 0-20 Hz force, and the heads'
    # heights agree: measured 1.6e-4 N and 2.8e-10 m (trailing), 1.5e-7 N and 1e-12 m
    # (leading). 1e-3 N and 1e-8 m are 6 and 35 times that, and a thousandth of what the
    # other pantograph's wave (tens of newtons, a few centimetres) would bring
    for j, f_alone, y_alone in ((0, f_lead, y_lead), (1, f_trail, y_trail)):
        f_train = lowpass(t, force[:, j], 20.0, 4)
        assert np.max(np.abs(f_train - lowpass(t, f_alone[:, 0], 20.0, 4))) < 1e-3
        assert np.max(np.abs(y[:, j * trail_head] - y_alone[:, 0])) < 1e-8
        assert np.max(np.abs(force[:, j] - f_alone[:, 0])) < 0.5


CATENARY = {
    "line.spans": 4,
    "analysis.spans": [2, 3],
    "simulation.speed_kmh": 250.0,
    "mesh.element_length": 0.25,
    "simulation.time_step": 1e-4,
    "modal.basis": "global",
    "modal.max_freq": 40.0,  # a small basis: the k = 1 comparison needs no accuracy
    "modal.correction": "droppers",
    "simulation.compiled": False,
    "friction.mu": 0.2,
}


def _engines(solver, law, formulation, integrator, run_m, offsets):
    """A single-contact engine and the train engine of the same pantograph(s) on a short
    run of the 4-span en50318-2002 line (with strip friction)."""
    over = dict(CATENARY, **{"simulation.solver": solver, "contact.law": law})
    over.update({"contact.formulation": formulation, "simulation.integrator": integrator})
    cfg = resolve_run(load_config("en50318-2002", over))
    cat = build_catenary(cfg)
    x0, _, window = run_extent(cfg)
    x0 = x0 + offsets[-1]
    v = cfg.simulation.speed_kmh * KMH
    pan = lumped_pantograph(cfg.pantograph, cfg.simulation.speed_kmh)
    c = friction_factor(cfg)
    kw = dict(speed=v, x_start=x0, x_end=x0 + run_m, window=window)
    single = make_solver(solver, cfg, cat, pan, _contact_law(cfg, c), **kw)
    k = len(offsets)
    train = make_train_solver(
        solver, cfg, cat, [pan] * k, [_contact_law(cfg, c) for _ in range(k)], offsets, **kw
    )
    return single, train


@pytest.mark.parametrize(
    "solver, law, formulation, integrator",
    [
        ("direct-newmark", "compatibility", "lagrange", "hht-alpha"),
        ("direct-newmark", "compatibility", "elimination", "hht-alpha"),
        ("direct-newmark", "compatibility", "elimination", "newmark"),
        ("direct-newmark", "penalty", "lagrange", "hht-alpha"),
        ("modal-rk4", "compatibility", "lagrange", "hht-alpha"),
        ("modal-newmark", "penalty", "lagrange", "newmark"),
    ],
)
def test_one_pantograph_train_is_the_single_contact_solver(solver, law, formulation, integrator):
    """k = 1: the train's loop, steps and events give the single-contact solvers' run."""
    single, train = _engines(solver, law, formulation, integrator, 12.0, [0.0])
    fa, fb = [], []
    single.run(observer=lambda s: fa.append(s.force))
    train.run(observer=lambda s: fb.append(s.force[0]))
    fa, fb = np.array(fa), np.array(fb)
    assert fa.shape == fb.shape
    # the same equations in another order of operations (terms embedded per pantograph, a
    # 1 x 1 Schur complement): measured up to 1e-8 N on forces up to 320 N over 1700 steps
    # (round-off amplified by the contact's stiff coupling); 1e-6 N is 100 times that and a
    # millionth of any physical discrepancy
    assert np.max(np.abs(fa - fb)) < 1e-6
    assert single.counters == train.counters
    assert train.impulse_total[0] == pytest.approx(single.impulse_total, abs=1e-9)
    assert train.force_integral[0] == pytest.approx(single.force_integral, rel=1e-10)


@pytest.mark.parametrize("formulation", ["lagrange", "elimination"])
def test_compatibility_holds_at_every_head_in_contact(formulation):
    """Every head in contact sits on the wire under it at every step end, to round-off."""
    _, train = _engines(
        "direct-newmark", "compatibility", formulation, "hht-alpha", 60.0, [0.0, 27.3]
    )
    gaps, held = [], []

    def watch(state):
        held.append(state.in_contact.copy())
        gaps.append([abs(train.gap_j(state, j)) if state.in_contact[j] else 0.0 for j in range(2)])

    train.run(observer=watch)
    held, gaps = np.array(held), np.array(gaps)
    assert held[:, 0].sum() > 100 and held[:, 1].sum() > 100
    # both heads lose and regain contact: the events of either are located in the steps
    assert train.counters["contact_losses"] >= 4 and train.counters["contact_regains"] >= 4
    assert (~held[:, 0]).any() and (~held[:, 1]).any()
    # the multipliers impose the constraint at acceleration level and project position and
    # velocity back on it (the elimination holds it by construction): what is left is the
    # round-off of heights of order 0.1 m, measured up to 6e-17 m; 1e-12 m is a thousandth of
    # a micrometre, four orders above it and far below any discretisation error
    assert gaps.max() < 1e-12, gaps.max(axis=0)


def balance_gap(r, j, record="step means"):
    """test_dynamics_momentum.py's balance gap [N] for pantograph j of a train: its mean
    force over the section (its own step means, or its sampled force with its impulses) less
    F_0 and its boundary terms over T."""
    p = r.config.pantograph
    t = r.time
    z = r.pantograph_history("pantograph_displacement")[j][:, : len(p.masses)]
    i0, i1 = np.searchsorted(r.pantograph_history("position")[j], r.analysis_window)
    T = t[i1] - t[i0]

    def vel(i):
        return (z[i + 1] - z[i - 1]) / (t[i + 1] - t[i - 1])

    m = np.asarray(p.masses)
    zb = z[:, -1]
    terms = (
        float(m @ (vel(i1) - vel(i0)))
        + p.damping[-1] * (zb[i1] - zb[i0])
        # the body spring from its reference y = 0 (where F_0 balances it: lumped.py), not
        # from z_b(0) as test_dynamics_momentum.py, whose runs start at a support (z_b(0) = 0);
        # a pantograph started where the wire sags starts off it (1.3 N of mean here)
        + p.stiffness[-1] * np.trapezoid(zb[i0 : i1 + 1], t[i0 : i1 + 1])
    )
    if record == "step means":
        step_mean = r.pantograph_history("contact_force_step_mean")[j]
        momentum = step_mean[i0 + 1 : i1 + 1].sum() * (t[1] - t[0])
    else:
        momentum = np.trapezoid(
            r.pantograph_history("contact_force")[j][i0 : i1 + 1], t[i0 : i1 + 1]
        )
        momentum += r.pantograph_history("contact_impulse")[j][i0 + 1 : i1 + 1].sum()
    return momentum / T - (p.static_uplift_force - terms / T)


@pytest.fixture(scope="module")
def two_runs():
    """Two pantographs 43.7 m apart on the 4-span en50318-2002 line at 300 km/h (section:
    span 3, the leading head starting 66 m before it), where both heads lose and regain
    contact. (A run that starts in the section's span leaves the start-up transient in the
    balance: one pantograph started 11 m before span 2 of 3 spans has gaps 1.27 and 1.38 N
    at dt 0.25 and 0.125 ms, as the train's leading pantograph there.)"""
    from pantodyn.simulation import simulate

    out = {}
    for dt in (2.5e-4, 1.25e-4):
        cfg = load_config(
            "en50318-2002",
            {
                "line.spans": 4,
                "analysis.spans": [3],
                "simulation.speed_kmh": 300.0,
                "simulation.time_step": dt,
                "mesh.element_length": 0.5,
                "train.pantograph_offsets": [0.0, 43.7],
            },
        )
        with pytest.warns(UserWarning, match="single-contact"):
            out[dt] = simulate(cfg)
    return out


def test_momentum_balance_of_each_pantograph(two_runs):
    """Each pantograph's momentum balance closes as one pantograph's does."""
    for r in two_runs.values():
        assert len(r.pantographs) == 2
        impulses = r.pantograph_history("contact_impulse")
        # both heads lose and regain contact (their impulses are each one's own)
        assert all(np.count_nonzero(impulses[j]) >= 3 for j in range(2)), r.counters
        assert np.all(impulses >= 0.0)
    coarse, fine = two_runs[2.5e-4], two_runs[1.25e-4]
    for j in range(2):
        a, b = balance_gap(coarse, j), balance_gap(fine, j)
        # the tolerances of test_dynamics_momentum.py (tests/tolerances.py): the gap of the
        # step means falls faster than first order in dt (at most 0.6 of it per halving;
        # measured -0.119 -> -0.028 N leading, -0.117 -> -0.032 N trailing) and stays below
        # the sampled force's (0.21 -> 0.083 N, 0.60 -> 0.30 N); a head's force or impulse
        # booked on the other pantograph, or lost at the other head's events, would not close
        sampled = [abs(balance_gap(r, j, "samples")) for r in (coarse, fine)]
        assert abs(b) <= MOMENTUM_HALVING_RATIO * abs(a), (j, a, b)
        # the step means close it better than the sampled force: at dt = 0.125 ms within
        # test_dynamics_momentum.py's share; at 0.25 ms the leading pantograph measured 0.56
        # (the single pantograph's 0.39 there): a record missing the cut steps' pieces has 1
        assert abs(b) <= MOMENTUM_STEP_MEAN_SHARE * sampled[1], (j, b, sampled)
        assert abs(a) <= 0.75 * sampled[0], (j, a, sampled)
