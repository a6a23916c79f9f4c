"""The step in free flight, compiled (``NewmarkSolver._step`` out of contact): structure and
pantograph apart, the slack droppers by Woodbury; and the consistent accelerations there."""

from __future__ import annotations

import numpy as np

from .band import (
    _any,
    _equal,
    _is_finite,
    _rows_t_dot,
    _scatter_sub,
    _small_mv,
)
from .bordered import _BC, _BK, _BM, _mass_solve, _mv, _solve
from .droppers import (
    _dropper_slack,
    _row_dot,
    _row_sub,
    _slack_preload,
    _slack_system,
    _wt_times,
)
from .integrator import (
    _coefficients,
    _hht_forces,
    _hht_rayleigh,
    _histories,
    _pantograph_load,
    _regular_or,
    _step_length,
)
from .jit import inlined, kernel
from .layout import (
    _ABC,
    _ABK,
    _ABM,
    _B,
    _BETA,
    _BJ,
    _BP,
    _BV,
    _DT,
    _FAC_M,
    _GAMMA,
    _INVMP,
    _ITER,
    _KAP,
    _KSLACK,
    _MAXITER,
    _PC,
    _PF,
    _PK,
    _PM,
    _UNSETTLED,
    _WGT,
    _WIRE_ROWS,
    BLOWUP_SOLVE,
)
from .state import MONOLITHIC, messenger_at


@kernel
def _acc_free(st, M, par, arrow):
    """Consistent accelerations in free flight (NewmarkSolver._accelerations, general path:
    the slack droppers' stiffness change on the right-hand side, the mass matrix)."""
    t, _, _, s, sd, sdd, y, yd, ydd, slack = st[:MONOLITHIC]
    fac_M, pc = M[_FAC_M], M[_PC]
    pk, pf, invMp, B = M[_PK], M[_PF], M[_INVMP], M[_B]
    kslack = M[_KSLACK]
    m = s.shape[0]
    rhs_s = np.zeros(m)
    e0 = messenger_at(rhs_s, st, M, par)  # (IMEX: the messenger's load added)
    Bp, Bj, Bv = M[_BP], M[_BJ], M[_BV]
    _slack_preload(rhs_s, slack, kslack, e0, B, Bp, Bj, Bv)
    Csd, Ks = _mv(M[_ABC], sd, arrow, _BC), _mv(M[_ABK], s, arrow, _BK)
    for i in range(m):
        rhs_s[i] = rhs_s[i] - Csd[i] - Ks[i]
    for i in range(slack.shape[0]):
        if slack[i]:
            c = _row_dot(i, s, kslack[i], B, Bp, Bj, Bv)
            if c != 0.0:
                _row_sub(rhs_s, c, i, B, Bp, Bj, Bv)
    rhs_p = _pantograph_load(pf, pc, yd, pk, y)
    sdd_new = _mass_solve(fac_M, rhs_s, arrow)
    ydd_new = _small_mv(invMp, rhs_p)
    return (t, 0.0, False, s, sd, sdd_new, y, yd, ydd_new, slack) + st[MONOLITHIC:]


@inlined
def _step_free(st, h, drive, M, W, par, ipar, newmark, c_product, arrow):
    """One Newmark step in free flight (NewmarkSolver._step, general path with compatibility
    contact out of contact): structure and pantograph apart, slack droppers by Woodbury."""
    t, _, _, s, sd, sdd, y, yd, ydd, slack = st[:MONOLITHIC]
    pm, pc, pf, B = M[_PM], M[_PC], M[_PF], M[_B]
    kslack = M[_KSLACK]
    Bp, Bj, Bv = M[_BP], M[_BJ], M[_BV]
    cnt, fst, wkey, wval, w, err, ckey, cn, Zc, Wtc, Sc, Sinvc = W[:12]
    dt, gamma = par[_DT], par[_GAMMA]
    hht = newmark is None  # (HHT-alpha: the Newmark branches pruned before typing; loop.py)
    kap, wgt = par[_KAP], par[_WGT]
    t1 = t + h
    h = _step_length(h, dt)
    # the droppers' elongation offset at t_{n+1} and t_n and the messenger's load (as in
    # contact_step._step_contact)
    e0, e0_0, load_rows, load_values = drive
    a0, a1, a2, a3, a4, a5 = _coefficients(h, par[_BETA], gamma)
    # (the inertia's coefficient first: a conditional expression inside the call would make
    # numba merge the arguments before it, M among them, over its two branches: a copy of M)
    a0_m = a0 * kap if hht else a0
    fac, fbd, inv_p = _regular_or(h, dt, M, a0_m, a1, arrow)
    m = s.shape[0]
    hM_p, hC_p = _histories(y, yd, ydd, a0, a1, a2, a3, a4, a5)
    Chc_p = _small_mv(pc, hC_p)
    n_p = y.shape[0]
    rhs_p = np.empty(n_p)
    if hht:
        # HHT-alpha (NewmarkSolver._step): inertia / (1 + alpha), w r_n added (a free
        # state's contact force is 0: no wire term), the structure's C s'_n in the C product
        sparse = M[_WIRE_ROWS].shape[0] == 0
        if c_product is None:  # C = alpha M + beta K (loop.py; integrator._hht_rayleigh)
            hM_s, hC_s, base = _hht_rayleigh(s, sd, sdd, (a0, a1, a2, a3, a4, a5), M, par, arrow)
            r_p = _hht_forces(base, wgt, st, sd, W[12], sparse, e0_0, M, par)
        else:
            hM_s, hC_s = _histories(s, sd, sdd, a0, a1, a2, a3, a4, a5)
            vC = np.empty(m)
            for i in range(m):
                vC[i] = hC_s[i] + wgt * sd[i]
            r_s = _mv(M[_ABK], s, arrow, _BK)
            r_p = _hht_forces(r_s, 1.0, st, sd, W[12], sparse, e0_0, M, par)
            MhM, ChC = _mv(M[_ABM], hM_s, arrow, _BM), _mv(M[_ABC], vC, arrow, _BC)
            base = np.empty(m)
            for i in range(m):
                base[i] = kap * MhM[i] + (ChC[i] + wgt * r_s[i])
        for i in range(n_p):
            rhs_p[i] = pf[i] + kap * (pm[i] * hM_p[i]) + (Chc_p[i] + wgt * r_p[i])
    else:
        hM_s, hC_s = _histories(s, sd, sdd, a0, a1, a2, a3, a4, a5)
        MhM, ChC = _mv(M[_ABM], hM_s, arrow, _BM), _mv(M[_ABC], hC_s, arrow, _BC)
        base = np.empty(m)
        for i in range(m):
            base[i] = MhM[i] + ChC[i]
        for i in range(n_p):
            rhs_p[i] = pf[i] + pm[i] * hM_p[i] + Chc_p[i]
    _scatter_sub(base, load_rows, load_values)
    # the pantograph alone: its solution does not depend on the slack set
    Q_p = _small_mv(inv_p, rhs_p)
    Qdd_p, Qd_p = np.empty(n_p), np.empty(n_p)
    for i in range(n_p):
        qdd = a0 * (Q_p[i] - y[i]) - a2 * yd[i] - a3 * ydd[i]
        Qdd_p[i] = qdd
        Qd_p[i] = yd[i] + h * ((1.0 - gamma) * ydd[i] + gamma * qdd)
    settled = False
    Q_s = s
    for _ in range(ipar[_MAXITER]):
        cnt[_ITER] += 1
        R = np.zeros(m)
        _slack_preload(R, slack, kslack, e0, B, Bp, Bj, Bv)
        for i in range(m):
            R[i] += base[i]
        Q_s = _solve(fac, R, arrow, fbd)
        if _any(slack):
            Z, Wt, S, S_inv = _slack_system(
                slack, h == dt, fac, B, kslack, ckey, cn, Zc, Wtc, Sc, Sinvc, arrow, fbd
            )
            u = _small_mv(S_inv, _wt_times(slack, kslack, Wt, Q_s, B, Bp, Bj, Bv))
            corr = _rows_t_dot(Z, u)
            for i in range(m):
                Q_s[i] -= corr[i]
        new_slack = _dropper_slack(Q_s, e0, B, Bp, Bj, Bv, arrow)
        if _equal(new_slack, slack):
            settled = True
            break
        slack = new_slack
    if not settled:
        cnt[_UNSETTLED] += 1
    if not (_is_finite(Q_s) and _is_finite(Q_p)):
        err[0], err[1] = BLOWUP_SOLVE, t1
        return st[:MONOLITHIC]
    Qdd_s, Qd_s = np.empty(m), np.empty(m)
    g1 = 1.0 - gamma
    for i in range(m):
        qdd = a0 * (Q_s[i] - s[i]) - a2 * sd[i] - a3 * sdd[i]
        Qdd_s[i] = qdd
        Qd_s[i] = sd[i] + h * (g1 * sdd[i] + gamma * qdd)
    return (t1, 0.0, False, Q_s, Qd_s, Qdd_s, Q_p, Qd_p, Qdd_p, slack)
