"""The constrained step in contact, compiled: compatibility imposed by a Lagrange multiplier
(:mod:`pantodyn.solvers.lagrange` is the same algorithm in Python, whose docstrings derive it).

:func:`_step_contact` is ``LagrangeCompatibility._step_lagrange``: the multiplier from one
Schur complement, the slack-dropper active set with the Woodbury update, the projection
(:func:`_project`); :func:`_acc_contact` the consistent accelerations in contact. HHT-alpha
(``ipar[_HHT]``): beta and gamma from alpha, the matrix K + a1 C + a0/(1+alpha) M,
alpha/(1+alpha) r_n of the step's start state on the right and the constraint imposed at
t_{n+1+alpha}; with Newmark's integrator the HHT branches are not taken.
"""

from __future__ import annotations

import numpy as np

from .band import (
    _any,
    _dot,
    _equal,
    _is_finite,
    _rows_dot,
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
    _axpy,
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
    _DRIFT,
    _DT,
    _FAC_M,
    _GAMMA,
    _GP,
    _INVMP,
    _ITER,
    _KAP,
    _KSLACK,
    _MAXITER,
    _PC,
    _PF,
    _PK,
    _PM,
    _SHARE,
    _UNITS_MASS,
    _UNITS_STEP,
    _UNSETTLED,
    _V,
    _WGT,
    _WIRE_ROWS,
    _X0,
    BLOWUP_SOLVE,
)
from .state import MONOLITHIC, messenger_at
from .wire import _local_solve, _reader_dot, _wire_at


@inlined
def _project(n, n1, zs, zs1, v, share, m0, Minv_n, s, sd, y, yd, rows, sparse):
    """Position and velocity back on the constraint along M^-1 Gc, in place (``Minv_n`` the
    structure's M^-1 n; ``rows``, ``sparse``: where n and n1 are nonzero, :func:`_reader_dot`);
    returns the drift removed [m] (NewmarkSolver._project)."""
    head = share / m0
    m = s.shape[0]
    den = _reader_dot(n, Minv_n, rows, sparse) + head
    g = y[0] - zs - _reader_dot(n, s, rows, sparse)
    c = g / den
    for i in range(m):
        s[i] += Minv_n[i] * c
    y[0] -= g * head / den
    gd = yd[0] - (v * zs1 + v * _reader_dot(n1, s, rows, sparse) + _reader_dot(n, sd, rows, sparse))
    c = gd / den
    for i in range(m):
        sd[i] += Minv_n[i] * c
    yd[0] -= gd * head / den
    return abs(g)


@kernel
def _acc_contact(st, element, M, W, par, arrow):
    """Consistent accelerations in contact (NewmarkSolver._accelerations_lagrange)."""
    t, _, _, s, sd, sdd, y, yd, ydd, slack = st[:MONOLITHIC]
    fac_M, pc = M[_FAC_M], M[_PC]
    pk, pf, invMp, gp = M[_PK], M[_PF], M[_INVMP], M[_GP]
    B, kslack = M[_B], M[_KSLACK]
    wval, w = W[3], W[4]
    v = par[_V]
    _wire_at(par[_X0] + v * t, element, M, W)
    n, n1, n2 = w[0], w[1], w[2]
    zs2 = wval[2]
    m = s.shape[0]
    Csd, Ks = _mv(M[_ABC], sd, arrow, _BC), _mv(M[_ABK], s, arrow, _BK)
    rhs_s = np.empty(m)
    for i in range(m):
        rhs_s[i] = -Csd[i] - Ks[i]
    e0 = messenger_at(rhs_s, st, M, par)  # (IMEX: the messenger's load added)
    Bp, Bj, Bv = M[_BP], M[_BJ], M[_BV]
    _slack_preload(rhs_s, slack, kslack, e0, B, Bp, Bj, Bv)
    for i in range(slack.shape[0]):
        if slack[i]:
            _row_sub(rhs_s, kslack[i] * _row_dot(i, s, 1.0, B, Bp, Bj, Bv), i, B, Bp, Bj, Bv)
    rhs_p = _pantograph_load(pf, pc, yd, pk, y)
    x0_s = _mass_solve(fac_M, rhs_s, arrow)
    x1_s = _local_solve(fac_M, n, M, W, arrow, np.int64(_UNITS_MASS))
    x0_p, x1_p = _small_mv(invMp, rhs_p), _small_mv(invMp, gp)
    rows, sparse = W[12], M[_WIRE_ROWS].shape[0] == 0
    rest = v * v * zs2 + 2.0 * v * _reader_dot(n1, sd, rows, sparse)
    rest += v * v * _reader_dot(n2, s, rows, sparse)
    ka_x0 = x0_p[0] - _reader_dot(n, x0_s, rows, sparse)
    ka_x1 = x1_p[0] - _reader_dot(n, x1_s, rows, sparse)
    lam = (rest - ka_x0) / ka_x1
    sdd_new = np.empty(m)
    for i in range(m):
        sdd_new[i] = x0_s[i] + lam * x1_s[i]
    ydd_new = _axpy(x0_p, lam, x1_p)
    return (t, lam, True, s, sd, sdd_new, y, yd, ydd_new, slack) + st[MONOLITHIC:]


@inlined
def _step_contact(st, h, element, drive, M, W, par, ipar, newmark, c_product, arrow):
    """One Newmark step in contact (NewmarkSolver._step_lagrange): the multiplier, the
    slack-dropper active set (Woodbury), the projection.

    HHT-alpha (``ipar[_HHT]``): the step's matrix K + a1 C + a0/(1+alpha) M, the inertia
    divided by 1 + alpha, alpha/(1+alpha) r_n added to the load (:func:`_hht_forces`, at
    ``st`` with its contact force and slack set), and the constraint imposed at
    t_{n+1+alpha}: its time-dependent terms weighted like the forces, those of the start
    read on this piece's element (NewmarkSolver._step_lagrange's docstring)."""
    t, _, _, s, sd, sdd, y, yd, ydd, slack = st[:MONOLITHIC]
    fac_M, pm, pc, pf = M[_FAC_M], M[_PM], M[_PC], M[_PF]
    gp, B, kslack = M[_GP], M[_B], M[_KSLACK]
    Bp, Bj, Bv = M[_BP], M[_BJ], M[_BV]
    cnt, fst, wkey, wval, w, err, ckey, cn, Zc, Wtc, Sc, Sinvc = W[:12]
    v, dt = par[_V], par[_DT]
    hht = newmark is None  # (HHT-alpha: the Newmark branches pruned before typing; loop.py)
    kap, wgt = par[_KAP], par[_WGT]
    t1 = t + h
    h = _step_length(h, dt)
    # the droppers' elongation offset at t_{n+1} and t_n and the messenger's load on the
    # structure: the model's and none (monolithic) or from the messenger's explicit predictor
    # (IMEX; compiled.state.messenger_predict)
    e0, e0_0, load_rows, load_values = drive
    a0, a1, a2, a3, a4, a5 = _coefficients(h, par[_BETA], par[_GAMMA])
    m = s.shape[0]
    # where the wire's readers are nonzero (the FE element's free DOFs; the start's and the
    # end's are on this piece's element: the same)
    rows, sparse = W[12], M[_WIRE_ROWS].shape[0] == 0
    # the vectors the readers make (n0.., na, vn1, c_s) are set where the readers are nonzero
    # only, the support: rows[q] for q < 4 (FE), every q < m (modal); nothing reads them
    # elsewhere (dot products by _reader_dot)
    n_sup = 4 if sparse else m
    if hht:
        # the wire at the start (before the end's reading: FE's _local_solve reads the
        # last reading's free DOFs)
        _wire_at(par[_X0] + v * t, element, M, W)
        n0, n10, n20 = np.empty(m), np.empty(m), np.empty(m)
        for q in range(n_sup):
            i = rows[q] if sparse else q
            if i >= 0:
                n0[i], n10[i], n20[i] = w[0, i], w[1, i], w[2, i]
        zs2_0 = wval[2]
    else:
        n0 = n10 = n20 = w[0]
        zs2_0 = 0.0
    _wire_at(par[_X0] + v * t1, element, M, W)
    n, n1, n2 = w[0], w[1], w[2]
    zs, zs1, zs2 = wval[0], wval[1], wval[2]
    # (the inertia's coefficient first: a conditional expression inside the call would make
    # numba merge the arguments before it, M among them, over its two branches: a copy of M)
    a0_m = a0 * kap if hht else a0
    fac, fbd, inv_p = _regular_or(h, dt, M, a0_m, a1, arrow)
    # Newmark: Q'' = a0 Q - hM, Q' = a1 Q - hC; the constraint c.Q = d1; x1 along Gc
    c_s, vn1 = np.empty(m), np.empty(m)
    m2v, mvv = -2.0 * v, -v * v
    # (ka_{n+1} - w ka_n).Q'' with HHT: ka's wire part -n weighted; kv, kp at t_{n+1} (the
    # start's are known: g_n below)
    na = np.empty(m) if hht else n
    for q in range(n_sup):
        i = rows[q] if sparse else q
        if i < 0:
            continue
        if hht:
            na[i] = n[i] - wgt * n0[i]
        vn1[i] = m2v * n1[i]
        c_s[i] = a0 * -na[i] + a1 * vn1[i] + mvv * n2[i]
    if hht:
        # inertia / (1 + alpha); w (r_n - G_n lambda_n) with the structure's C s'_n folded
        # into the C product
        if c_product is None:  # C = alpha M + beta K (loop.py; integrator._hht_rayleigh)
            hM_s, hC_s, rhs_s = _hht_rayleigh(s, sd, sdd, (a0, a1, a2, a3, a4, a5), M, par, arrow)
            r_p = _hht_forces(rhs_s, wgt, st, n0, rows, sparse, e0_0, M, par)
        else:
            hM_s, hC_s = _histories(s, sd, sdd, a0, a1, a2, a3, a4, a5)
            vC = np.empty(m)
            for i in range(m):
                vC[i] = hC_s[i] + wgt * sd[i]
            r_s = _mv(M[_ABK], s, arrow, _BK)
            r_p = _hht_forces(r_s, 1.0, st, n0, rows, sparse, e0_0, M, par)
            MhM, ChC = _mv(M[_ABM], hM_s, arrow, _BM), _mv(M[_ABC], vC, arrow, _BC)
            rhs_s = np.empty(m)
            for i in range(m):
                rhs_s[i] = kap * MhM[i] + ChC[i] + wgt * r_s[i]
    else:
        hM_s, hC_s = _histories(s, sd, sdd, a0, a1, a2, a3, a4, a5)
        MhM, ChC = _mv(M[_ABM], hM_s, arrow, _BM), _mv(M[_ABC], hC_s, arrow, _BC)
        rhs_s = np.empty(m)
        for i in range(m):
            rhs_s[i] = MhM[i] + ChC[i]
    _scatter_sub(rhs_s, load_rows, load_values)
    if h == dt:
        x1_s = _local_solve(fac, n, M, W, arrow, np.int64(_UNITS_STEP))
    else:
        x1_s = _solve(fac, n, arrow, fbd)
    hM_p, hC_p = _histories(y, yd, ydd, a0, a1, a2, a3, a4, a5)
    Chc_p = _small_mv(pc, hC_p)
    n_p = y.shape[0]
    rhs_p = np.empty(n_p)
    if hht:
        for i in range(n_p):
            rhs_p[i] = pf[i] + kap * (pm[i] * hM_p[i]) + Chc_p[i] + wgt * r_p[i]
        c_p0 = a0 * kap
        g_n = m2v * _reader_dot(n10, sd, rows, sparse) + mvv * _reader_dot(n20, s, rows, sparse)
        g_n += mvv * zs2_0
        d1 = v * v * zs2 + wgt * g_n + (kap * hM_p[0] - _reader_dot(na, hM_s, rows, sparse))
        d1 += _reader_dot(vn1, hC_s, rows, sparse)
    else:
        for i in range(n_p):
            rhs_p[i] = pf[i] + pm[i] * hM_p[i] + Chc_p[i]
        c_p0 = a0
        d1 = v * v * zs2 + (hM_p[0] - _reader_dot(n, hM_s, rows, sparse))
        d1 += _reader_dot(vn1, hC_s, rows, sparse)
    x1_p = _small_mv(inv_p, gp)
    x0_p = _small_mv(inv_p, rhs_p)
    cx1 = _reader_dot(c_s, x1_s, rows, sparse) + c_p0 * x1_p[0]
    settled = False
    lam = 0.0
    Q_s = x1_s
    for _ in range(ipar[_MAXITER]):
        cnt[_ITER] += 1
        if _any(slack):  # (none slack: no preload, the load itself; no copy)
            rhs = rhs_s.copy()
            _slack_preload(rhs, slack, kslack, e0, B, Bp, Bj, Bv)
        else:
            rhs = rhs_s
        x0_s = _solve(fac, rhs, arrow, fbd)
        cx0 = _reader_dot(c_s, x0_s, rows, sparse) + c_p0 * x0_p[0]
        Q_s = np.empty(m)
        if _any(slack):
            # Woodbury: x_j -> x_j - Z u_j, u_j = S^-1 W^T x_j
            Z, Wt, S, S_inv = _slack_system(
                slack, h == dt, fac, B, kslack, ckey, cn, Zc, Wtc, Sc, Sinvc, arrow, fbd
            )
            u0 = _small_mv(S_inv, _wt_times(slack, kslack, Wt, x0_s, B, Bp, Bj, Bv))
            u1 = _small_mv(S_inv, _wt_times(slack, kslack, Wt, x1_s, B, Bp, Bj, Bv))
            if sparse:
                cZ = np.empty(Z.shape[0])
                for j in range(Z.shape[0]):
                    cZ[j] = _reader_dot(c_s, Z[j], rows, sparse)
            else:
                cZ = _rows_dot(Z, c_s)
            lam = (d1 - (cx0 - _dot(cZ, u0))) / (cx1 - _dot(cZ, u1))
            corr = _rows_t_dot(Z, _axpy(u0, lam, u1))
            for i in range(m):
                Q_s[i] = x0_s[i] + lam * x1_s[i] - corr[i]
        else:
            lam = (d1 - cx0) / cx1
            for i in range(m):
                Q_s[i] = x0_s[i] + lam * x1_s[i]
        new_slack = _dropper_slack(Q_s, e0, B, Bp, Bj, Bv, arrow)
        if _equal(new_slack, slack):
            settled = True
            break
        slack = new_slack
    Q_p = _axpy(x0_p, lam, x1_p)
    if not settled:
        cnt[_UNSETTLED] += 1
    if not (_is_finite(Q_s) and _is_finite(Q_p)):
        err[0], err[1] = BLOWUP_SOLVE, t1
        return st[:MONOLITHIC]
    Qdd_s, Qd_s = np.empty(m), np.empty(m)
    for i in range(m):
        Qdd_s[i] = a0 * Q_s[i] - hM_s[i]
        Qd_s[i] = a1 * Q_s[i] - hC_s[i]
    Qdd_p, Qd_p = np.empty(n_p), np.empty(n_p)
    for i in range(n_p):
        Qdd_p[i] = a0 * Q_p[i] - hM_p[i]
        Qd_p[i] = a1 * Q_p[i] - hC_p[i]
    Minv_n = _local_solve(fac_M, n, M, W, arrow, np.int64(_UNITS_MASS))
    drift = _project(
        n, n1, zs, zs1, v, par[_SHARE], pm[0], Minv_n, Q_s, Qd_s, Q_p, Qd_p, rows, sparse
    )
    fst[_DRIFT] = max(fst[_DRIFT], drift)
    return (t1, lam, True, Q_s, Qd_s, Qdd_s, Q_p, Qd_p, Qdd_p, slack)
