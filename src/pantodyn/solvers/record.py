"""Run a solver and record every step end: what :func:`pantodyn.simulation.simulate` keeps
of a run (time, contact force, pantograph masses, contact state, support uplift, impulse total
and force integral so far), for one pantograph or a train."""

from __future__ import annotations

import warnings

import numpy as np

from ..notes import Note


class ContactChatter(Note):
    """The contact chattered: many steps held more losses and regains than a step locates
    (``max_events_per_step``), and were accepted with their events unresolved. Measured: the
    en50318-2002 line at 350 km/h on h = 0.03125 m, dt 0.03125 ms chattered in 1026 of
    117 811 steps (0.87 %) and lost contact 18 405 times, its mean force 181 N against the
    118.6 N of every coarser mesh (docs/validation.md), while the verification suite's 130
    runs that go through :func:`record` have at most 2 such steps (at most 0.13 % of their
    steps, the short coarse cases), and the default runs none."""


#: a run says it chattered from this many unresolved steps ...
CHATTER_MIN_STEPS = 10
#: ... that are at least this share of its steps [-] (between the suite's at most 2 steps and
#: 0.13 %, and the chattering run's 1026 and 0.87 %)
CHATTER_MIN_SHARE = 1e-3


def note_chatter(counters: dict) -> None:
    """Warn (:class:`ContactChatter`) where a run counted many chattering steps: at least
    :data:`CHATTER_MIN_STEPS` and :data:`CHATTER_MIN_SHARE` of its steps."""
    n, steps = counters.get("chatter_steps", 0), max(counters.get("steps", 0), 1)
    if n >= CHATTER_MIN_STEPS and n >= CHATTER_MIN_SHARE * steps:
        warnings.warn(
            f"the contact chattered in {n} of {steps} steps (more losses and regains than a "
            "step can locate, accepted unresolved): the statistics are not converged; a "
            "smaller simulation.time_step, a coarser mesh.element_length or more numerical "
            "damping (simulation.hht_alpha) removes it (docs/validation.md)",
            ContactChatter,
            stacklevel=3,
        )


def _run_observed(engine, n_rec, n_sup, support_uplift, progress, heads):
    """Run the engine's Python loop and record every step end; ``heads`` None: one pantograph
    (force, contact, impulse and force integral (n_rec,)), else their number k ((n_rec, k),
    one column per pantograph); y (n_rec, every mass stacked)."""
    per_head = (n_rec,) if heads is None else (n_rec, heads)
    rec_t = np.zeros(n_rec)
    rec_f = np.zeros(per_head)
    rec_y = np.zeros((n_rec, engine.pan.n))
    rec_c = np.zeros(per_head, dtype=bool)
    rec_u = np.zeros((n_rec, n_sup))
    rec_j = np.zeros(per_head)  # impulse total so far [N s]
    rec_i = np.zeros(per_head)  # force integral so far [N s]
    count = [0]

    def observer(state):
        k = count[0]
        if k >= n_rec:
            return
        rec_t[k] = state.t
        rec_f[k] = state.force
        rec_y[k] = state.y
        rec_c[k] = state.in_contact
        rec_u[k] = support_uplift(state.s)
        rec_j[k] = engine.impulse_total
        rec_i[k] = engine.force_integral
        count[0] = k + 1

    engine.run(observer=observer, progress=progress)
    return rec_t, rec_f, rec_y, rec_c, rec_u, rec_j, rec_i, count[0]


def record(engine, n_rec, n_sup, support_uplift, progress):
    """Run one pantograph and record every step end (the compiled loop records itself)."""
    if hasattr(engine, "run_recorded"):
        # the compiled loop records the same arrays itself
        out = engine.run_recorded(n_rec, progress=progress)
    else:
        out = _run_observed(engine, n_rec, n_sup, support_uplift, progress, None)
    note_chatter(engine.counters)
    return out


def record_train(engine, n_rec, n_sup, support_uplift, progress):
    """:func:`record` for several pantographs: force, contact, impulse and force integral
    (n_rec, k), one column per pantograph; y (n_rec, every mass stacked)."""
    if hasattr(engine, "run_recorded"):  # direct-explicit: its compiled loop takes trains
        out = engine.run_recorded(n_rec, progress=progress)
    else:
        out = _run_observed(engine, n_rec, n_sup, support_uplift, progress, engine.k)
    note_chatter(engine.counters)
    return out
