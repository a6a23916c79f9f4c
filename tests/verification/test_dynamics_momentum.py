r"""Momentum balance of the pantograph over the analysis section: the record that is filtered.

Summing the pantograph's equations of motion (masses m_i, the body spring k_b and damper c_b
on the lowest mass, the uplift F_0; the springs and dampers between the masses cancel) and
integrating over the section's time T:

.. math::
    \int F_c\, dt + \sum_k P_k = F_0 T - \sum_i m_i \Delta v_i - c_b \Delta z_b
    - k_b \int (z_b - z_b(0))\, dt ,

with P_k the impulses of the inelastic impacts that regain contact (displacement
compatibility; z_b(0) is the static position, where the body spring's preload is part of
F_0's balance). The mean contact force over the section is therefore fixed by F_0 and the
pantograph's state at the section's ends, whatever the wire does, **provided the record counts
all the momentum**:

- the impulses: on a FE mesh an impact meets the wire's nodal mass at the contact point and
  delivers a finite impulse roughly proportional to the element length (in the continuum the
  same momentum goes through a finite force). Without them the mean falls with h;
- what happens inside a step: losses and regains fall inside steps, which the solver cuts into
  pieces; a force sampled at step ends misses part of those steps (a first-order error in dt).

The solver records each step's momentum (the trapezoidal rule over its pieces plus the
impulses) as ``contact_force_step_mean``, and that is what is filtered. Then the balance gap
falls faster than first order in dt (what remains is the integrator's own momentum error,
Newmark gamma = 0.55 weighting the jumps at events and node crossings, and the central
differences used here for the end velocities), and well below the sampled record's gap.

Runs: the en50318-2002 preset cut to 3 spans (section: the middle one), 300 km/h, where the
head loses and regains contact ~30 times.
"""

from __future__ import annotations

import numpy as np
import pytest

import pantodyn
from pantodyn.analysis import statistics_from_record
from pantodyn.simulation import simulate
from tolerances import MESH_MEAN_SHARE, MOMENTUM_HALVING_RATIO, MOMENTUM_STEP_MEAN_SHARE

BASE = ["line.spans=3", "analysis.spans=[2]", "simulation.speed_kmh=300"]


DTS = (2.5e-4, 1.25e-4, 6.25e-5)


@pytest.fixture(scope="module")
def runs():
    out = {}
    for dt, h in [(dt, 0.5) for dt in DTS] + [(6.25e-5, 0.25)]:
        cfg = pantodyn.load_config(
            "en50318-2002", BASE + [f"simulation.time_step={dt}", f"mesh.element_length={h}"]
        )
        out[dt, h] = simulate(cfg)
    return out


def _section(r):
    i0, i1 = np.searchsorted(r.position, r.analysis_window)
    return i0, i1


def balance_gap(r, record="step means"):
    """(mean force over the section) - (F_0 - boundary terms / T) [N], the momentum taken
    from the step means, or from the sampled force (trapezoidal rule) with or without the
    impulses."""
    p = r.config.pantograph
    t, z = r.time, r.pantograph_displacement
    i0, i1 = _section(r)
    T = t[i1] - t[i0]

    def vel(i):
        return (z[i + 1] - z[i - 1]) / (t[i + 1] - t[i - 1])

    m = np.asarray(p.masses)
    zb = z[:, -1]
    terms = (
        float(m @ (vel(i1) - vel(i0)))
        + p.damping[-1] * (zb[i1] - zb[i0])
        + p.stiffness[-1] * np.trapezoid(zb[i0 : i1 + 1] - zb[0], t[i0 : i1 + 1])
    )
    if record == "step means":
        momentum = r.contact_force_step_mean[i0 + 1 : i1 + 1].sum() * (t[1] - t[0])
    else:
        momentum = np.trapezoid(r.contact_force[i0 : i1 + 1], t[i0 : i1 + 1])
        if record == "samples + impulses":
            momentum += r.contact_impulse[i0 + 1 : i1 + 1].sum()
    return momentum / T - (p.static_uplift_force - terms / T)


def test_runs_have_impacts(runs):
    for r in runs.values():
        assert r.counters["contact_regains"] >= 10
        assert np.count_nonzero(r.contact_impulse) >= 10
        assert np.all(r.contact_impulse >= 0.0)  # an impact pushes the wire up, never pulls


def test_balance_gap_vanishes_with_dt(runs):
    g = [balance_gap(runs[dt, 0.5]) for dt in DTS]
    # at least first order at each halving (a non-zero limit would give ratios towards 1)
    for a, b in zip(g[:-1], g[1:], strict=True):
        assert abs(b) <= MOMENTUM_HALVING_RATIO * abs(a), g


def test_step_means_close_the_balance_better_than_samples(runs):
    for dt in DTS:
        r = runs[dt, 0.5]
        g = abs(balance_gap(r))
        sampled = abs(balance_gap(r, "samples + impulses"))
        assert g <= MOMENTUM_STEP_MEAN_SHARE * sampled, (dt, g, sampled)
        # without the impulses the balance misses their momentum, several times the gap
        assert abs(balance_gap(r, "samples")) > 3 * g


def test_mean_force_does_not_depend_on_the_mesh(runs):
    """The impulses shrink with h; the finite force takes their momentum over."""
    a, b = runs[6.25e-5, 0.5], runs[6.25e-5, 0.25]
    share = []
    raw_mean = []
    for r in (a, b):
        i0, i1 = _section(r)
        share.append(r.contact_impulse[i0 + 1 : i1 + 1].sum() / (r.time[i1] - r.time[i0]))
        an = r.config.analysis
        raw_mean.append(
            statistics_from_record(
                r.time,
                r.position,
                r.contact_force,
                r.in_contact,
                r.support_uplift,
                r.support_x,
                spans=an.spans,
                cutoff_hz=an.cutoff_hz,
                order=an.filter_order,
            )["mean"]
        )
    d_share = share[0] - share[1]
    assert d_share > 0.1  # [N] the impulses' share of the mean falls with the element length
    d_mean = b.statistics["mean"] - a.statistics["mean"]
    d_raw = raw_mean[1] - raw_mean[0]
    assert abs(d_mean) <= MESH_MEAN_SHARE * d_share, (d_mean, d_share)
    assert d_raw > (1 - MESH_MEAN_SHARE) * d_share  # without them the mean moves with h


def test_penalty_contact_has_no_impulses():
    cfg = pantodyn.load_config(
        "en50318-2002",
        BASE
        + ["contact.law=penalty", "simulation.start_x=50", "simulation.end_x=115"]
        + ["simulation.compiled=false"],  # penalty has no compiled loop: the Python one, asked
    )
    r = simulate(cfg)
    assert not np.any(r.contact_impulse)
