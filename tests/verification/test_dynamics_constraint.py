"""The compatibility constraint: while in contact the head is the wire under it, to round-off.

A run of the EN 50318 line cut to two spans (h = 1 m) at 300 km/h over the first span's second
half and the second span, with the preset's pantograph and damping: it loses and regains
contact, so impacts and releases are exercised. Direct Newmark and modal RK4 (100 Hz basis).

The solver's own ``max_constraint_error`` reads the head and the wire with the same readers;
the test also rebuilds the wire's height and vertical velocity under the head independently,
from the FE displacement field (static + dynamic, ``wire_field`` with the element's Hermite
functions), and checks the head against it.
"""

from __future__ import annotations

import numpy as np
import pytest

import pantodyn
from pantodyn.contact import CompatibilityContact
from pantodyn.fem.modes import wire_field
from pantodyn.pantograph import lumped_pantograph
from pantodyn.solvers.modal import RK4Solver, modal_basis
from pantodyn.solvers.newmark import NewmarkSolver
from pantodyn.solvers.structure import fe_structure, modal_structure

X0, X1, SPEED, DT = 27.5, 82.5, 300.0 / 3.6, 2.5e-4


def simulate_and_read(kind):
    """Run the solver ``kind``; per recorded step: (in_contact, y0, y0', z_w, z_w', force)."""
    cfg = pantodyn.load_config(
        "en50318-2002", ["line.spans=2", "analysis.spans=[]", "mesh.element_length=1.0"]
    )
    cat = pantodyn.build_catenary(cfg)
    pan = lumped_pantograph(cfg.pantograph)
    common = dict(speed=SPEED, time_step=DT, x_start=X0, x_end=X1)
    if kind == "direct-newmark":
        st = fe_structure(cat, cfg.damping)
        sol = NewmarkSolver(st, pan, CompatibilityContact(), **common)
    else:
        basis, omega = modal_basis(cat, cfg.modal.max_freq)
        st = modal_structure(cat, basis, cfg.damping, omega=omega)
        if kind == "modal-newmark":
            sol = NewmarkSolver(st, pan, CompatibilityContact(), **common)
        else:
            sol = RK4Solver(st, pan, CompatibilityContact(), **common)
    rows = []

    def observe(s):
        x = X0 + SPEED * s.t
        u = cat.static.u.copy()
        u[cat.free] += st.to_fe(s.s)
        ud = np.zeros(cat.n_dof)
        ud[cat.free] = st.to_fe(s.sd)
        z, dz, _ = wire_field(cat.mesh, u, "contact_wire", x)
        zt, _, _ = wire_field(cat.mesh, ud, "contact_wire", x)
        rows.append((s.in_contact, s.y[0], s.yd[0], z, SPEED * dz + zt, s.force))

    sol.run(observer=observe)
    return sol, np.array(rows)


@pytest.fixture(scope="module", params=["direct-newmark", "modal-rk4", "modal-newmark"])
def run(request):
    return simulate_and_read(request.param)


def test_run_loses_and_regains_contact(run):
    sol, _ = run
    # measured: 14 losses (direct) and 16 (modal) on this stretch
    assert sol.counters["contact_losses"] >= 1
    assert sol.counters["contact_regains"] >= 1


def test_head_is_on_the_wire_while_in_contact(run):
    sol, rows = run
    contact = rows[:, 0].astype(bool)
    y0, yd0, z, zd, force = rows[contact, 1:].T
    # the solver's own reading: head and wire from the same linear forms, exactly equal
    # (measured 1.4e-17 m); 1e-12 m is the round-off bound
    assert sol.max_constraint_error < 1e-12
    # independent reading from the FE field: heights of ~0.1 m agree to ~1e-17 m
    # (measured max 2.1e-17 m direct, 7.6e-17 m modal); 1e-12 m is the round-off bound
    assert np.max(np.abs(y0 - z)) < 1e-12
    # vertical velocity of the contact point, v z_x + z_t (~0.3 m/s): measured 6.4e-12 m/s
    # (direct) and 5.4e-12 m/s (modal); 1e-10 m/s
    assert np.max(np.abs(yd0 - zd)) < 1e-10


def test_contact_force_is_compressive_while_in_contact(run):
    """The law releases the head when the force would turn negative: no recorded in-contact
    state may carry a tensile force."""
    _, rows = run
    contact = rows[:, 0].astype(bool)
    assert rows[contact, 5].min() >= 0.0


def test_head_does_not_penetrate_in_free_flight(run):
    _, rows = run
    free = ~rows[:, 0].astype(bool)
    assert free.any()
    gap = rows[free, 1] - rows[free, 3]  # head above the wire's surface: penetration
    # regains are located by interpolating the gap inside the step, so no recorded free-flight
    # state has the head above the wire: measured max gap -6e-13 m (direct), -1.6e-10 m (modal)
    assert gap.max() <= 1e-9
