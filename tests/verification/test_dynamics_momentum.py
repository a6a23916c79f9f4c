r"""Momentum balance of the pantograph over the analysis section, and the impact impulses.

Summing the pantograph's equations of motion (masses m_i, the body spring k_b and damper c_b
on the lowest mass, the uplift F_0; the springs and dampers between the masses cancel) and
integrating over the section's time T:

.. math::
    \int F_c\, dt + \sum_k P_k = F_0 T - \sum_i m_i \Delta v_i - c_b \Delta z_b
    - k_b \int (z_b - z_b(0))\, dt ,

with P_k the impulses of the inelastic impacts that regain contact (displacement
compatibility; z_b(0) is the static position, where the body spring's preload is part of
F_0's balance). The mean contact force over the section is therefore fixed by F_0 and the
pantograph's state at the section's ends, whatever the wire does, **provided the impulses
are counted**: on a FE mesh an impact meets the wire's nodal mass at the contact point and
delivers a finite impulse proportional to the element length (it vanishes in the continuum,
where the same momentum goes through a finite force). A record without them loses that
momentum, so its mean falls with the element length; with them (``contact_impulse``, added as
``P / dt`` before the filter) the mean is independent of the mesh.

The record samples the force at step ends while losses and regains fall inside steps, so the
balance closes only to first order in dt (each event misses part of a step's force): the
gap halves with the step and extrapolates to zero. Velocities at the section ends are central
differences of the recorded displacements (second order).

Runs: the en50318-2002 preset cut to 3 spans (section: the middle one), 300 km/h, where the
head loses and regains contact ~30 times.
"""

from __future__ import annotations

import numpy as np
import pytest

import pantodyn
from pantodyn.analysis import statistics_from_record
from pantodyn.simulation import simulate
from tolerances import MESH_MEAN_SHARE, MOMENTUM_EXTRAPOLATION_RTOL

BASE = ["line.spans=3", "analysis.spans=[2]", "simulation.speed_kmh=300"]


@pytest.fixture(scope="module")
def runs():
    out = {}
    for dt, h in ((1.25e-4, 0.5), (6.25e-5, 0.5), (6.25e-5, 0.25)):
        cfg = pantodyn.load_config(
            "en50318-2002", BASE + [f"simulation.time_step={dt}", f"mesh.element_length={h}"]
        )
        out[dt, h] = simulate(cfg)
    return out


def _section(r):
    i0, i1 = np.searchsorted(r.position, r.analysis_window)
    return i0, i1


def balance_gap(r, with_impulses=True):
    """(mean force over the section) - (F_0 - boundary terms / T) [N]."""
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
    momentum = np.trapezoid(r.contact_force[i0 : i1 + 1], t[i0 : i1 + 1])
    if with_impulses:
        momentum += r.contact_impulse[i0 + 1 : i1 + 1].sum()
    return momentum / T - (p.static_uplift_force - terms / T)


def test_runs_have_impacts(runs):
    for r in runs.values():
        assert r.counters["contact_regains"] >= 10
        assert np.count_nonzero(r.contact_impulse) >= 10
        assert np.all(r.contact_impulse >= 0.0)  # an impact pushes the wire up, never pulls


def test_balance_closes_to_first_order_in_dt(runs):
    g1 = balance_gap(runs[1.25e-4, 0.5])
    g2 = balance_gap(runs[6.25e-5, 0.5])
    # first order with a zero limit: Richardson's extrapolation 2 g2 - g1 vanishes
    assert abs(2 * g2 - g1) <= MOMENTUM_EXTRAPOLATION_RTOL * abs(g2), (g1, g2)
    # without the impulses the balance misses their momentum, several times the gap
    assert abs(balance_gap(runs[6.25e-5, 0.5], with_impulses=False)) > 3 * abs(g2)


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
        BASE + ["contact.law=penalty", "simulation.start_x=50", "simulation.end_x=115"],
    )
    r = simulate(cfg)
    assert not np.any(r.contact_impulse)
