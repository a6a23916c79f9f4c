"""The compiled time loop: a recorded step cut where the head passes mesh nodes, contact loss
(force through zero) and regain (gap through zero) located in the step by linear interpolation
and resolved (release; inelastic impact), the run's checks and the record
(``Solver.run`` / ``advance`` / ``_advance_to`` of :mod:`pantodyn.solvers.base`, operation by
operation). Errors are returned as codes in the work arrays (:mod:`.layout`)."""

from __future__ import annotations

import numba
import numpy as np

from .band import _dot, _is_finite, _rows_times
from .contact_step import _acc_contact, _step_contact
from .free_step import _acc_free, _step_free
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
    _V,
    _X0,
    BLOWUP_STATE,
    OK,
    RUNAWAY,
)
from .wire import _local_solve, _wire_at


@numba.njit(cache=True)
def _step(st, h, in_contact, element, M, W, par, ipar):
    if in_contact:
        return _step_contact(st, h, element, M, W, par, ipar)
    return _step_free(st, h, M, W, par, ipar)


@numba.njit(cache=True)
def _accelerations(st, in_contact, element, M, W, par):
    if in_contact:
        return _acc_contact(st, element, M, W, par)
    return _acc_free(st, M)


@numba.njit(cache=True)
def _release(st, element, M, W, par):
    """Contact lost: the head flies free from here (Solver.release)."""
    W[0][_LOSSES] += 1
    t, _, _, s, sd, sdd, y, yd, ydd, slack = st
    return _acc_free((t, 0.0, False, s, sd, sdd, y, yd, ydd, slack), M)


@numba.njit(cache=True)
def _impact(st, element, M, W, par):
    """Contact regained: inelastic impact of head on wire, then in contact (Solver.impact)."""
    cnt, fst, wval, w = W[0], W[1], W[3], W[4]
    cnt[_REGAINS] += 1
    t, force, _, s, sd, sdd, y, yd, ydd, slack = st
    pm = M[_PM]
    v, share = par[_V], par[_SHARE]
    _wire_at(par[_X0] + v * t, element, M, W)
    n, n1 = w[0], w[1]
    zd = v * wval[1] + v * _dot(n1, s) + _dot(n, sd)
    Minv_n = _local_solve(M[_FAC_M], 1, n, W)
    P = max(yd[0] - zd, 0.0) / (share / pm[0] + _dot(n, Minv_n))
    fst[_IMPULSE] += P
    sd_new = sd + Minv_n * P
    yd_new = yd.copy()
    yd_new[0] -= share * P / pm[0]
    return _acc_contact((t, force, True, s, sd_new, sdd, y, yd_new, ydd, slack), element, M, W, par)


@numba.njit(cache=True)
def _gap(st, element, M, W, par):
    """Head height minus wire height under it [m] (Solver.gap)."""
    _wire_at(par[_X0] + par[_V] * st[0], element, M, W)
    return st[6][0] - (W[3][0] + _dot(W[4][0], st[3]))


@numba.njit(cache=True)
def _advance_to(st, t_end, element, M, W, par, ipar):
    """Advance to t_end on one element, contact events located inside (Solver._advance_to)."""
    err = W[5]
    dt = par[_DT]
    tiny = 1e-9 * dt
    for _ in range(ipar[_MAXEVENTS]):
        rest = t_end - st[0]
        if rest <= tiny:
            return st
        contact = st[2]
        new = _step(st, rest, contact, element, M, W, par, ipar)
        if err[0] != OK:
            return st
        if contact and new[1] < 0.0:
            f0 = st[1]
            theta = f0 / (f0 - new[1]) if f0 > 0 else 0.0
            if theta * rest > tiny:
                st = _piece(st, _step(st, theta * rest, True, element, M, W, par, ipar), W)
                if err[0] != OK:
                    return st
            st = _release(st, element, M, W, par)
            continue
        if not contact:
            g1 = _gap(new, element, M, W, par)
            if g1 >= 0.0:
                g0 = _gap(st, element, M, W, par)
                theta = g0 / (g0 - g1) if g0 < 0 else 0.0
                if theta * rest > tiny:
                    st = _piece(st, _step(st, theta * rest, False, element, M, W, par, ipar), W)
                    if err[0] != OK:
                        return st
                st = _impact(st, element, M, W, par)
                continue
        return _piece(st, new, W)
    W[0][_CHATTER] += 1
    return _piece(st, _step(st, t_end - st[0], st[2], element, M, W, par, ipar), W)


@numba.njit(cache=True)
def _piece(a, b, W):
    """Accept the piece from a to b: its share of the force integral (Solver._piece)."""
    W[1][_FINT] += 0.5 * (b[0] - a[0]) * (a[1] + b[1])
    return b


@numba.njit(cache=True)
def _advance(st, h, M, W, par, ipar):
    """One recorded step of length h, cut where the head passes mesh nodes (Solver.advance
    with Solver.pieces)."""
    node_x = M[_NODE_X]
    cnt, err = W[0], W[5]
    v, x_start = par[_V], par[_X0]
    t0 = st[0]
    t1 = t0 + h
    x0, x1 = x_start + v * t0, x_start + v * t1
    margin = 1e-3 * (x1 - x0)
    lo = np.searchsorted(node_x, x0 + margin, side="right")
    hi = np.searchsorted(node_x, x1 + margin, side="left")
    n_ends = hi - lo
    ends = np.empty(n_ends + 1)
    on_node = np.ones(n_ends + 1, dtype=np.bool_)
    for j in range(n_ends):
        ends[j] = (node_x[lo + j] - x_start) / v
    if n_ends > 0 and abs(ends[n_ends - 1] - t1) <= 1e-3 * (t1 - t0):
        ends[n_ends - 1] = t1
        n_pieces = n_ends
    else:
        ends[n_ends] = t1
        on_node[n_ends] = False
        n_pieces = n_ends + 1
    last = node_x.shape[0] - 2
    ta = t0
    for j in range(n_pieces):
        tb = ends[j]
        xm = x_start + v * 0.5 * (ta + tb)
        e = np.searchsorted(node_x, xm, side="right") - 1
        e = min(max(e, 0), last)
        st = _advance_to(st, tb, e, M, W, par, ipar)
        if err[0] != OK:
            return st
        if on_node[j]:
            cnt[_NODES] += 1
            st = _accelerations(st, st[2], e + 1, M, W, par)
            if st[2] and st[1] < 0.0:
                st = _release(st, e + 1, M, W, par)
        ta = tb
    return st


@numba.njit(cache=True)
def run_chunk(
    st, k0, k1, n_steps, M, W, par, ipar, rec_t, rec_f, rec_y, rec_c, rec_u, rec_j, rec_i
):
    """Steps k0..k1-1 (1-based, as Solver.run) with the run's checks; step k recorded at k
    (rec_j, rec_i: the impulse total and the force integral [N s] so far, as
    ``Solver.impulse_total`` and ``Solver.force_integral``).

    Returns the state and the number of the last step taken (k0 - 1: none); a run that has
    reached its end returns ``n_steps + 1``; an error leaves its code in W[5].
    """
    cnt, fst, err = W[0], W[1], W[5]
    dt, t_end = par[_DT], par[_TEND]
    for k in range(k0, k1):
        h = min(dt, t_end - st[0])
        if h <= 1e-12:
            return st, n_steps + 1
        st = _advance(st, h, M, W, par, ipar)
        if err[0] != OK:
            return st, k
        cnt[_STEPS] += 1
        cnt[_MAXSLACK] = max(cnt[_MAXSLACK], np.count_nonzero(st[9]))
        if st[2]:
            fst[_ERR] = max(fst[_ERR], abs(_gap(st, -1, M, W, par)))
        y = st[6]
        if not (_is_finite(st[3]) and _is_finite(y) and np.isfinite(st[1])):
            err[0], err[1] = BLOWUP_STATE, st[0]
            return st, k
        if abs(y[0]) > 10.0:
            err[0], err[1], err[2] = RUNAWAY, st[0], y[0]
            return st, k
        rec_t[k] = st[0]
        rec_f[k] = st[1]
        rec_y[k] = y
        rec_c[k] = st[2]
        rec_u[k] = _rows_times(M[_SUPPORT_ROWS], M[_SP], M[_SJ], M[_SV], st[3])
        rec_j[k] = fst[_IMPULSE]
        rec_i[k] = fst[_FINT]
    return st, k1 - 1
