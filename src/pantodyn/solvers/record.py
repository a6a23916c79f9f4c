"""Run a solver and record every step end: what :func:`pantodyn.simulation.simulate` keeps
of a run (time, contact force, pantograph masses, contact state, support uplift, impulse total
and force integral so far), for one pantograph or a train."""

from __future__ import annotations

import numpy as np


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
        return engine.run_recorded(n_rec, progress=progress)
    return _run_observed(engine, n_rec, n_sup, support_uplift, progress, None)


def record_train(engine, n_rec, n_sup, support_uplift, progress):
    """:func:`record` for several pantographs: force, contact, impulse and force integral
    (n_rec, k), one column per pantograph; y (n_rec, every mass stacked)."""
    if hasattr(engine, "run_recorded"):  # direct-explicit: its compiled loop takes trains
        return engine.run_recorded(n_rec, progress=progress)
    return _run_observed(engine, n_rec, n_sup, support_uplift, progress, engine.k)
