"""The compiled time loop: a recorded step cut where the head passes mesh nodes, contact loss
(force through zero) and regain (gap through zero) located in the step by linear interpolation
and resolved (release; inelastic impact), the run's checks and the record
(``Solver.run`` / ``advance`` / ``_advance_to`` of :mod:`pantodyn.solvers.base`, operation by
operation). Errors are returned as codes in the work arrays (:mod:`.layout`)."""

from __future__ import annotations

import numpy as np

from .band import _copy, _count, _is_finite, _rows_times, _search_left, _search_right
from .contact_step import _acc_contact, _step_contact
from .free_step import _acc_free, _step_free
from .integrator import _axpy
from .jit import entry, inlined, kernel
from .layout import (
    _CHATTER,
    _DT,
    _ERR,
    _FAC_M,
    _FINT,
    _IMPULSE,
    _LOSSES,
    _MAXEVENTS,
    _MAXSLACK,
    _NODE_X,
    _NODES,
    _PM,
    _REGAINS,
    _SHARE,
    _SJ,
    _SP,
    _STEPS,
    _SUPPORT_ROWS,
    _SV,
    _TEND,
    _UNITS_MASS,
    _V,
    _WIRE_ROWS,
    _X0,
    BLOWUP_STATE,
    OK,
    RUNAWAY,
)
from .state import MONOLITHIC, messenger_correct, messenger_predict
from .wire import _local_solve, _reader_dot, _wire_at


@inlined
def _impact(st, element, M, W, par, arrow):
    """Contact regained: inelastic impact of head on wire, then in contact (Solver.impact;
    _acc_contact sets the force and the flag, which it does not read: the state's own are
    passed, a variable, not the constant True)."""
    cnt, fst, wval, w = W[0], W[1], W[3], W[4]
    cnt[_REGAINS] += 1
    t, force, contact, s, sd, sdd, y, yd, ydd, slack = st[:MONOLITHIC]
    pm = M[_PM]
    v, share = par[_V], par[_SHARE]
    _wire_at(par[_X0] + v * t, element, M, W)
    n, n1 = w[0], w[1]
    rows, sparse = W[12], M[_WIRE_ROWS].shape[0] == 0
    zd = v * wval[1] + v * _reader_dot(n1, s, rows, sparse) + _reader_dot(n, sd, rows, sparse)
    Minv_n = _local_solve(M[_FAC_M], n, M, W, arrow, np.int64(_UNITS_MASS))
    P = max(yd[0] - zd, 0.0) / (share / pm[0] + _reader_dot(n, Minv_n, rows, sparse))
    fst[_IMPULSE] += P
    sd_new = _axpy(sd, P, Minv_n)
    yd_new = yd.copy()
    yd_new[0] -= share * P / pm[0]
    new = (t, force, contact, s, sd_new, sdd, y, yd_new, ydd, slack) + st[MONOLITHIC:]
    return _acc_contact(new, element, M, W, par, arrow)


@kernel
def _gap(st, element, M, W, par):
    """Head height minus wire height under it [m] (Solver.gap)."""
    _wire_at(par[_X0] + par[_V] * st[0], element, M, W)
    return st[6][0] - (W[3][0] + _reader_dot(W[4][0], st[3], W[12], M[_WIRE_ROWS].shape[0] == 0))


@inlined
def _piece(fst, t_a, f_a, t_b, f_b):
    """The piece from (t_a, f_a) to (t_b, f_b) accepted: its share of the force integral
    (Solver._piece; times and forces passed, not the states: an inlined tuple argument is a
    copy)."""
    fst[_FINT] += 0.5 * (t_b - t_a) * (f_a + f_b)


@inlined
def _pieces(t0, t1, node_x, v, x_start):
    """The ends of the pieces of the step t0..t1 (Solver.pieces): where the head passes mesh
    nodes (on_node) and t1; returns (ends, on_node, n_pieces)."""
    x0, x1 = x_start + v * t0, x_start + v * t1
    margin = 1e-3 * (x1 - x0)
    lo = _search_right(node_x, x0 + margin)
    hi = _search_left(node_x, x1 + margin)
    n_ends = hi - lo
    ends = np.empty(n_ends + 1)
    on_node = np.empty(n_ends + 1, dtype=np.bool_)
    for j in range(n_ends + 1):
        on_node[j] = True
    for j in range(n_ends):
        ends[j] = (node_x[lo + j] - x_start) / v
    if n_ends > 0 and abs(ends[n_ends - 1] - t1) <= 1e-3 * (t1 - t0):
        ends[n_ends - 1] = t1
        n_pieces = n_ends
    else:
        ends[n_ends] = t1
        on_node[n_ends] = False
        n_pieces = n_ends + 1
    return ends, on_node, n_pieces


#: what the step of a pass of the event loop is (see run_chunk): a trial to the piece's end,
#: the piece up to a located loss or regain of contact, or the last step to the end once the
#: events allowed are spent; and what the pass resolves before its step: a loss or a regain
_TRIAL, _TO_LOSS, _TO_REGAIN, _LAST, _LOSS, _REGAIN = range(6)


@entry
def run_chunk(
    st,
    k0,
    k1,
    n_steps,
    M,
    W,
    par,
    ipar,
    rec_t,
    rec_f,
    rec_y,
    rec_c,
    rec_u,
    rec_j,
    rec_i,
    newmark,
    c_product,
    arrow,
):
    """Steps k0..k1-1 (1-based, as Solver.run) with the run's checks; step k recorded at k
    (rec_j, rec_i: the impulse total and the force integral [N s] so far, as
    ``Solver.impulse_total`` and ``Solver.force_integral``).

    ``newmark`` and ``c_product`` are markers that prune branches before numba types them
    (compiled/jit.py): ``newmark`` None for HHT-alpha (an int for Newmark), ``c_product`` None
    where the structure's C is alpha M + beta K (HHT-alpha's load from two band products,
    integrator._hht_rayleigh; an int: C's own product).

    Returns the state and the number of the last step taken (k0 - 1: none); a run that has
    reached its end returns ``n_steps + 1``; an error leaves its code in W[5].

    Solver.run, Solver.advance and Solver._advance_to in one function, so that the steps'
    code, inlined, is compiled once, in this kernel's module (a kernel called from here would
    be compiled again in it). A recorded step is cut where the head passes mesh nodes; each
    piece is walked through by the event loop, which takes one step per pass, of the kind
    ``kind`` says: a trial to the piece's end is accepted, or it locates a loss or regain of
    contact; the piece up to it (if not negligible) is the next pass' step, then the event is
    resolved (release or impact) and a new trial follows; past ``max_events_per_step``
    events, the last step goes to the piece's end whatever happens in it.
    """
    node_x = M[_NODE_X]
    cnt, fst, err = W[0], W[1], W[5]
    v, dt, x_start, t_end = par[_V], par[_DT], par[_X0], par[_TEND]
    tiny = 1e-9 * dt
    max_events = ipar[_MAXEVENTS]
    last = node_x.shape[0] - 2
    for k in range(k0, k1):
        h = min(dt, t_end - st[0])
        if h <= 1e-12:
            return st, n_steps + 1
        # the recorded step, cut where the head passes mesh nodes (Solver.advance)
        t0 = st[0]
        ends, on_node, n_pieces = _pieces(t0, t0 + h, node_x, v, x_start)
        ta = t0
        for j in range(n_pieces):
            tb = ends[j]
            xm = x_start + v * 0.5 * (ta + tb)
            e = _search_right(node_x, xm) - 1
            e = min(max(e, 0), last)
            # advance to tb on element e, contact events located inside (Solver._advance_to)
            events = 0
            kind = _TRIAL
            rest = hp = 0.0
            while True:
                if kind == _LOSS:
                    # contact lost: the head flies free from here (Solver.release;
                    # _acc_free sets the force and the flag, which it does not read)
                    cnt[_LOSSES] += 1
                    st = _acc_free(st, M, par, arrow)
                elif kind == _REGAIN:
                    st = _impact(st, e, M, W, par, arrow)
                if kind == _LOSS or kind == _REGAIN:
                    events += 1
                    kind = _TRIAL
                if kind == _TRIAL:
                    if events == max_events:
                        cnt[_CHATTER] += 1
                        kind = _LAST
                        hp = tb - st[0]
                    else:
                        rest = tb - st[0]
                        if rest <= tiny:
                            break
                        hp = rest
                contact = st[2]
                # (IMEX: the messenger predicted for the step, corrected after it; the
                # monolithic state: nothing; compiled.state)
                drive, mess = messenger_predict(st, hp, M, par, ipar)
                if contact:
                    new = _step_contact(
                        st, hp, e, drive, M, W, par, ipar, newmark, c_product, arrow
                    )
                else:
                    new = _step_free(st, hp, drive, M, W, par, ipar, newmark, c_product, arrow)
                new = new + messenger_correct(new[3], new[4], new[9], mess, drive[0], M, par)
                if kind == _LAST:
                    _piece(fst, st[0], st[1], new[0], new[1])
                    st = new
                    break
                if kind == _TO_LOSS or kind == _TO_REGAIN:
                    # the piece up to the event; the event next pass
                    _piece(fst, st[0], st[1], new[0], new[1])
                    st = new
                    if err[0] != OK:
                        return st, k
                    kind = _LOSS if kind == _TO_LOSS else _REGAIN
                    continue
                if err[0] != OK:
                    return st, k
                if contact and new[1] < 0.0:
                    f0 = st[1]
                    theta = f0 / (f0 - new[1]) if f0 > 0 else 0.0
                    hp = theta * rest
                    kind = _TO_LOSS if hp > tiny else _LOSS
                    continue
                if not contact:
                    g1 = _gap(new, e, M, W, par)
                    if g1 >= 0.0:
                        g0 = _gap(st, e, M, W, par)
                        theta = g0 / (g0 - g1) if g0 < 0 else 0.0
                        hp = theta * rest
                        kind = _TO_REGAIN if hp > tiny else _REGAIN
                        continue
                _piece(fst, st[0], st[1], new[0], new[1])
                st = new
                break
            if err[0] != OK:
                return st, k
            if on_node[j]:
                cnt[_NODES] += 1
                if st[2]:
                    st = _acc_contact(st, e + 1, M, W, par, arrow)
                else:
                    st = _acc_free(st, M, par, arrow)
                if st[2] and st[1] < 0.0:
                    cnt[_LOSSES] += 1  # contact lost (Solver.release)
                    st = _acc_free(st, M, par, arrow)
            ta = tb
        cnt[_STEPS] += 1
        cnt[_MAXSLACK] = max(cnt[_MAXSLACK], _count(st[9]))
        if st[2]:
            fst[_ERR] = max(fst[_ERR], abs(_gap(st, np.int64(-1), M, W, par)))
        y = st[6]
        # (IMEX: a non-finite messenger makes the contact wire's next solution non-finite)
        if not (_is_finite(st[3]) and _is_finite(y) and np.isfinite(st[1])):
            err[0], err[1] = BLOWUP_STATE, st[0]
            return st, k
        if abs(y[0]) > 10.0:
            err[0], err[1], err[2] = RUNAWAY, st[0], y[0]
            return st, k
        rec_t[k] = st[0]
        rec_f[k] = st[1]
        _copy(rec_y[k], y)
        rec_c[k] = st[2]
        _copy(rec_u[k], _rows_times(M[_SUPPORT_ROWS], M[_SP], M[_SJ], M[_SV], st[3]))
        rec_j[k] = fst[_IMPULSE]
        rec_i[k] = fst[_FINT]
    return st, k1 - 1
