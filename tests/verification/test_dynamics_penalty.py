"""Penalty contact tends to the compatibility law as its stiffness grows.

The penalty law puts a spring k between head and wire (no dashpot); the compatibility law is its
rigid limit. The head's static penetration is F/k, and the contact spring in series with the
line's point stiffness (a few kN/m) changes the coupled response by about k_line/k, so the
difference of the contact forces should fall like 1/k until it reaches the time-step
difference between the two discretisations (the penalty run integrates the head as an unknown,
the compatibility run eliminates it and splits steps at node crossings).

The line: EN 50318 cut to two spans, 1 m elements, preset pantograph and damping, 150 km/h from
mid-span 1 (x = 27.5 m, level static profile, so both laws start from the same state) to
x = 62.5 m, dt = 0.1 ms, no contact loss with either law. The penalty oscillation
sqrt(k / m_eff) (m_eff: head and wire under it in series) is resolved at 1e6 N/m
(omega dt = 0.13) and under-resolved but stable (Newmark is unconditionally stable) at 1e7;
it lies far above 20 Hz and the comparison is on the 20 Hz low-passed force over
x = 37.5 ... 57.5 m.
"""

from __future__ import annotations

import numpy as np
import pytest

import pantodyn
from pantodyn.analysis import lowpass
from pantodyn.contact import CompatibilityContact, PenaltyContact
from pantodyn.pantograph import lumped_pantograph
from pantodyn.solvers.newmark import NewmarkSolver
from pantodyn.solvers.structure import fe_structure

SPEED = 150.0 / 3.6
X0, X1, DT = 27.5, 62.5, 1e-4
WINDOW = (X0 + 10.0, X1 - 5.0)
STIFFNESSES = (1e4, 1e5, 1e6, 1e7)
STAT_KEYS = ("mean", "std", "max", "min")


def line():
    cfg = pantodyn.load_config(
        "en50318-2002", ["line.spans=2", "analysis.spans=[]", "mesh.element_length=1.0"]
    )
    cat = pantodyn.build_catenary(cfg)
    return fe_structure(cat, cfg.damping), lumped_pantograph(cfg.pantograph)


def run(st, pan, law, dt=DT):
    """Filtered force in the window, its statistics, and the samples out of contact."""
    sol = NewmarkSolver(st, pan, law, speed=SPEED, time_step=dt, x_start=X0, x_end=X1)
    rec = []
    sol.run(observer=lambda s: rec.append((s.t, s.force, s.in_contact)))
    t, f, contact = np.array(rec).T
    filtered = lowpass(t, f, 20.0, 4)
    x = X0 + SPEED * t
    w = (x >= WINDOW[0]) & (x <= WINDOW[1])
    g = filtered[w]
    stats = dict(zip(STAT_KEYS, (g.mean(), g.std(), g.max(), g.min()), strict=True))
    return g, stats, int((~contact.astype(bool))[w].sum())


def penalty_table(st, pan, stiffnesses=STIFFNESSES):
    """Rows (k, max |F_k - F_c| / max F_c, statistics differences [N], samples out of contact)
    against the compatibility run, and that run's statistics."""
    ref, ref_stats, lost = run(st, pan, CompatibilityContact())
    assert lost == 0
    rows = []
    for k in stiffnesses:
        g, stats, lost = run(st, pan, PenaltyContact(k))
        diff = float(np.max(np.abs(g - ref)) / np.max(np.abs(ref)))
        rows.append((k, diff, {key: stats[key] - ref_stats[key] for key in STAT_KEYS}, lost))
    return rows, ref_stats


def effective_mass(st, pan, x):
    """Head and wire at x in series: 1 / (1/m0 + n M^-1 n) [kg]."""
    import scipy.sparse.linalg as spla

    n = st.contact_vectors(x)[0]
    return 1.0 / (1.0 / pan.mass[0] + n @ spla.spsolve(st.M.tocsc(), n))


@pytest.mark.slow
def test_penalty_converges_to_compatibility():
    st, pan = line()
    # the penalty spring's frequency against the step (at a node, where the wire is lightest
    # under the head, m_eff = 0.56 .. 0.71 kg): omega dt = 0.13 at 1e6 N/m, 0.42 at 1e7 N/m
    m_eff = min(effective_mass(st, pan, x) for x in (40.0, 40.25, 40.5))
    assert np.sqrt(1e6 / m_eff) * DT < 0.2
    rows, _ = penalty_table(st, pan)
    diffs = [d for _, d, _, _ in rows]
    lost = [n for *_, n in rows]
    # no loss of contact up to 1e6 N/m; at 1e7 N/m the under-resolved penalty oscillation
    # (omega dt = 0.42) touches zero for 3 samples (0.3 ms) at the mast at x = 55 m, where the
    # raw force is lowest; it does not show in the 20 Hz force
    assert lost[:3] == [0, 0, 0] and lost[3] <= 5, lost
    # measured 0.267, 0.0495, 0.0048, 7.4e-4: decreasing at every step
    assert all(a > b for a, b in zip(diffs, diffs[1:], strict=False)), diffs
    # roughly like 1/k from 1e5 N/m on (at 1e4 N/m the contact spring is not small against the
    # line's stiffness and the response is not yet in the asymptotic regime): measured slope
    # -0.91 over 1e5 ... 1e7 N/m (-1.01 then -0.81 per decade as the time-step floor of
    # ~4e-4, seen at 1e8 N/m, starts to show)
    slope = np.polyfit(np.log10(STIFFNESSES[1:]), np.log10(diffs[1:]), 1)[0]
    assert -1.2 < slope < -0.7, diffs
    # at 1e7 N/m the two laws agree to 0.1 % of the force: measured 7.4e-4
    assert diffs[-1] < 1.5e-3
