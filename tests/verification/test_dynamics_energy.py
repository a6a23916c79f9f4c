r"""Energy balance of undamped coupled runs (compatibility contact, direct Newmark).

With the compatibility law the head sits on the wire at the moving point x = vt,
``y0 = zs(x) + n(x).s``, so ``y0' = n.s' + v z_w'`` with ``z_w' = zs' + n'.s`` the total
(static + dynamic) wire slope under the head. The contact force F_c does work F_c n.s' on the
wire and -F_c y0' on the head; the two differ by the work of the guide that moves the contact
point along the wire, ``-F_c v z_w'``. With no damping, for the linearised structure
(``M s'' + K s = n F_c``) and the pantograph (``M_p y'' + K_p y = f - F_c e_0``, f =
``pan.force``, the uplift plus the spring preloads):

.. math::
    E(t) - E(0) = \int_0^t \left(f \cdot y' - F_c\, v\, z_w'\right) d\tau, \qquad
    E = \tfrac12 s'^T M s' + \tfrac12 s^T K s + \tfrac12 y'^T M_p y' + \tfrac12 y^T K_p y .

The integral is taken by the trapezoidal rule over the recorded steps. Newmark's average
acceleration rule is second order, so the relative error of the balance,
``max |E - E(0) - W| / max |E - E(0)|``, falls like dt^2. At (numerically) zero speed the system
is time-invariant and the rule conserves energy exactly: the balance closes to round-off.

Runs: a single wire (64 m, h = 0.25 m) with the EN 50318 two-mass pantograph (7.2 and 15 kg,
4200 and 50 N/m), and the EN 50318 line cut to two spans (h = 1 m, droppers linear:
``compression_ratio = 1`` keeps K exact; Rayleigh damping off), 0.25 s each, no contact loss.
Time steps are powers of two (on the wire at 64 m/s they end on nodes; on the catenary the
5.75 m dropper bays are cut into 0.958 m elements, so node crossings fall inside steps).
"""

from __future__ import annotations

import numpy as np
import pytest

import pantodyn
from pantodyn.config.schema import Pantograph, Wire
from pantodyn.contact import CompatibilityContact
from pantodyn.fem.model import single_wire
from pantodyn.pantograph import lumped_pantograph
from pantodyn.solvers.newmark import NewmarkSolver
from pantodyn.solvers.structure import fe_structure

DURATION = 0.25
EXPONENTS = (10, 11, 12, 13)  # dt = 2^-k s: 0.98 ms ... 0.12 ms


def _wire_case():
    cat, damp = single_wire(
        64.0, Wire(tension=20000.0, linear_mass=1.35, bending_stiffness=195.0), 0.25
    )
    pan = lumped_pantograph(
        Pantograph(
            masses=[7.2, 15.0],
            stiffness=[4200.0, 50.0],
            damping=[0.0, 0.0],
            static_uplift_force=120.0,
            uplift_mass=-1,
        )
    )
    return fe_structure(cat, damp), pan, 64.0, 20.0


def _catenary_case():
    cfg = pantodyn.load_config(
        "en50318-2002",
        [
            "line.spans=2",
            "analysis.spans=[]",
            "mesh.element_length=1.0",
            "droppers.compression_ratio=1.0",
            "damping.alpha=0.0",
            "damping.beta=0.0",
            "pantograph.damping=[0.0, 0.0]",
        ],
    )
    cat = pantodyn.build_catenary(cfg)
    return fe_structure(cat, cfg.damping), lumped_pantograph(cfg.pantograph), 32.0, 30.0


CASES = {"wire": _wire_case, "catenary": _catenary_case}


def balance_error(st, pan, speed, x0, dt, lagrange=True):
    """Relative error of the energy balance over a run, and the solver."""
    sol = NewmarkSolver(
        st,
        pan,
        CompatibilityContact(imposition="lagrange" if lagrange else "elimination"),
        speed=speed,
        time_step=dt,
        x_start=x0,
        x_end=x0 + speed * DURATION,
    )
    M, K = st.M, st.K
    Mp, Kp = np.diag(pan.mass), pan.stiffness
    rec = []

    def observe(s):
        cp = sol.contact_point(s.t)
        slope = cp.zs1 + cp.n1 @ s.s  # total wire slope under the head
        energy = (
            0.5 * s.sd @ (M @ s.sd)
            + 0.5 * s.s @ (K @ s.s)
            + 0.5 * s.yd @ (Mp @ s.yd)
            + 0.5 * s.y @ (Kp @ s.y)
        )
        power = pan.force @ s.yd - s.force * speed * slope
        rec.append((s.t, energy, power, s.in_contact))

    sol.run(observer=observe)
    t, energy, power, contact = np.array(rec).T
    assert contact.all() and sol.counters["contact_losses"] == 0
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))])
    change = energy - energy[0]
    return float(np.max(np.abs(change - work)) / np.max(np.abs(change))), sol


@pytest.mark.parametrize("case", sorted(CASES))
def test_energy_balance_at_rest_closes_to_round_off(case):
    """v -> 0: a linear time-invariant system, which the average-acceleration rule integrates
    with exact conservation; only the uplift's work f.y' feeds the energy."""
    st, pan, _, x0 = CASES[case]()
    err, _ = balance_error(st, pan, 2.0**-30, x0, 2.0**-11)
    # measured 2.2e-11 (wire) and 7.9e-12 (catenary): the round-off of summing 500 steps of
    # work against an energy change of a few joules. 1e-8 is far below any dt effect (the
    # moving runs err by 5e-5 .. 2e-1)
    assert err < 1e-8


_LAGRANGE_WIRE = pytest.mark.xfail(
    strict=True,
    raises=AssertionError,  # the contact losses or the order it checks, not a crash
    reason="known defect of the Lagrange formulation with the trapezoidal rule (open, issue 3): "
    "on the undamped wire at 16 steps per element the projection's energy error levels off near "
    "1e-5 and the head chatters at the coarsest steps; the elimination formulation closes the "
    "balance at order 2 (with gamma > 1/2 the balance is not conserved by design). Fix: "
    "simulation.integrator = 'hht-alpha' holds contact from 8 steps per element and closes the "
    "balance at order 2 there (tests/verification/test_hht_alpha.py); at 4 steps per element "
    "(dt = 2^-10 s) it still chatters",
)


@pytest.mark.parametrize(
    "case, formulation",
    [
        ("catenary", "elimination"),
        ("catenary", "lagrange"),
        ("wire", "elimination"),
        pytest.param("wire", "lagrange", marks=_LAGRANGE_WIRE),
    ],
)
def test_energy_balance_converges_at_second_order(case, formulation):
    """Moving: the balance's relative error falls like dt^2."""
    st, pan, speed, x0 = CASES[case]()
    errors = []
    for k in EXPONENTS:
        err, sol = balance_error(st, pan, speed, x0, 2.0**-k, formulation == "lagrange")
        assert sol.counters["node_crossings"] > 0
        errors.append(err)
    order = float(np.polyfit(np.log(2.0 ** -np.array(EXPONENTS)), np.log(errors), 1)[0])
    # measured orders: wire 1.89 (errors 0.196, 0.060, 0.0174, 0.0037), catenary 1.89 (errors
    # 2.7e-3, 9.0e-4, 2.2e-4, 5.5e-5); a first-order leak (a step-size-independent energy
    # loss per node crossing or per step) would show as 1. The band 1.6-2.4 holds the measured
    # ratios per halving (3.0-4.7).
    assert 1.6 < order < 2.4, errors
    # level at dt = 2^-12 = 0.24 ms: measured 1.7e-2 (wire: 16 steps per element at 64 m/s
    # with a 7.2 kg head and no damping at all) and 2.2e-4 (catenary at 32 m/s)
    bound = {"wire": 3e-2, "catenary": 5e-4}[case]
    assert errors[2] < bound, errors
