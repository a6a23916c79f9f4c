"""The IMEX steps: compiled.contact_step / free_step on the contact wire's DOFs, with the
messenger's explicit predictor before and its acceleration and velocity corrector after.

State tuple: (t, force, contact, s, sd, sdd, y, yd, ydd, slack, dm, vm, am): s.. the contact
wire's free DOFs, dm, vm, am the messenger's (lumped, explicit).

The messenger enters the contact wire's equations as a known load, -K_cm (dm + beta vm)
(stiffness and Rayleigh beta K coupling of the droppers), and through the droppers' effective
static elongation e0 + B_m dm (tension-only test, slack compensation). With HHT-alpha the load
is weighted as every force: its value at t_{n+1} (predicted dm, vm) on the right-hand side
less alpha/(1+alpha) of its value at t_n.
"""

from __future__ import annotations

import numpy as np

from ..compiled.band import _any, _band_mv, _csr_mv, _equal, _is_finite, _small_mv, banded_solve
from ..compiled.droppers import (
    _dropper_slack,
    _row_dot,
    _row_sub,
    _slack_preload,
    _slack_system,
    _wt_times,
)
from ..compiled.integrator import _coefficients, _regular_or, _step_length
from ..compiled.jit import inlined, kernel
from ..compiled.layout import (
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
    _E0,
    _FAC_M,
    _GAMMA,
    _GP,
    _HHT,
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
from ..compiled.contact_step import _project
from ..compiled.wire import _local_solve, _reader_dot, _wire_at
from .layout import (
    _ABKMM,
    _BM_J,
    _BM_P,
    _BM_V,
    _KCM_J,
    _KCM_P,
    _KCM_V,
    _KMC_J,
    _KMC_P,
    _KMC_V,
    _ML,
    _HSUB,
    _RA,
    _RB,
)


# -- the messenger ---------------------------------------------------------------------------
@kernel
def _mess_predict(dm, vm, am, h, b):
    """Explicit Newmark (beta 0, gamma 1/2) predictor: d_{n+1}, v~ = v + h/2 a, and
    d_{n+1} + beta_R v~ (what K_mm multiplies: stiffness and Rayleigh beta damping)."""
    n = dm.shape[0]
    dm1, vt, xb = np.empty(n), np.empty(n), np.empty(n)
    hh, h2 = 0.5 * h * h, 0.5 * h
    for i in range(n):
        d = dm[i] + h * vm[i] + hh * am[i]
        v = vm[i] + h2 * am[i]
        dm1[i], vt[i], xb[i] = d, v, d + b * v
    return dm1, vt, xb


@kernel
def _e0_of(dm, e0, Mp, Mj, Mv):
    """The droppers' static elongation with the messenger's ends moved: e0 + B_m dm."""
    bm = _csr_mv(Mp, Mj, Mv, dm)
    out = np.empty(e0.shape[0])
    for i in range(e0.shape[0]):
        out[i] = e0[i] + bm[i]
    return out


@kernel
def _coupling_sub(out, dm, vm, b, scale, Kr, Kc, Kv):
    """out -= scale K_cm (dm + beta vm) in place, over K_cm's entries (the droppers' messenger
    ends on the contact wire: a few per dropper; COO rows Kr, columns Kc, values Kv)."""
    for q in range(Kr.shape[0]):
        j = Kc[q]
        out[Kr[q]] -= scale * (Kv[q] * (dm[j] + b * vm[j]))


@kernel
def _mess_acc(xb, vt, s, sd, slack, e0_eff, h, M, par):
    """The messenger's acceleration from the forces at t_{n+1}: K_mm (dm + beta v~), K_mc
    (s + beta sd), the slack droppers' change (with the contact wire's s and the slack set the
    implicit step settled), alpha M_l v~, over the lumped mass (M[_ML] holds its inverse);
    and the corrected velocity v~ + h/2 a. Returns (a, v)."""
    n = xb.shape[0]
    b, a = par[_RB], par[_RA]
    f = _band_mv(M[_ABKMM], xb)
    _coupling_sub(f, s, sd, b, -1.0, M[_KMC_P], M[_KMC_J], M[_KMC_V])  # f += K_mc (s + b sd)
    iml = M[_ML]
    B, Bp, Bj, Bv = M[_B], M[_BP], M[_BJ], M[_BV]
    Mp, Mj, Mv = M[_BM_P], M[_BM_J], M[_BM_V]
    kslack = M[_KSLACK]
    for i in range(slack.shape[0]):
        if slack[i]:
            c = kslack[i] * (_row_dot(i, s, 1.0, B, Bp, Bj, Bv) + e0_eff[i])
            for q in range(Mp[i], Mp[i + 1]):
                f[Mj[q]] += c * Mv[q]
    am, vm = np.empty(n), np.empty(n)
    h2 = 0.5 * h
    for i in range(n):
        acc = -f[i] * iml[i] - a * vt[i]
        am[i] = acc
        vm[i] = vt[i] + h2 * acc
    return am, vm


@kernel
def _mess_subcycle(dm, vm, am, s, sd, sdd, slack, h, M, par):
    """The messenger over a piece h in n = ceil(h / par[_HSUB]) explicit sub-steps tau = h/n
    (sub-cycling; n = 1 where h is within the limit): the first n - 1 complete, with the
    contact wire's displacement and velocity extrapolated from its state at the piece's start
    (Taylor: s + t sd + t^2/2 sdd) and the start's slack set; the last one's predictor.
    Returns (d_{n+1}, v~_{n+1}, d_{n+1} + beta v~_{n+1}, tau)."""
    b = par[_RB]
    nsub = max(1, int(np.ceil(h / par[_HSUB] - 1e-9)))
    tau = h / nsub
    mc = s.shape[0]
    for k in range(nsub - 1):
        dm, vt, xb = _mess_predict(dm, vm, am, tau, b)
        t = (k + 1) * tau
        sc, sdc = np.empty(mc), np.empty(mc)
        for i in range(mc):
            sc[i] = s[i] + t * sd[i] + 0.5 * t * t * sdd[i]
            sdc[i] = sd[i] + t * sdd[i]
        e0_k = _e0_of(dm, M[_E0], M[_BM_P], M[_BM_J], M[_BM_V])
        am, vm = _mess_acc(xb, vt, sc, sdc, slack, e0_k, tau, M, par)
    dm1, vt, xb = _mess_predict(dm, vm, am, tau, b)
    return dm1, vt, xb, tau


# -- HHT's previous-step forces with the messenger's elongation ------------------------------
@kernel
def _hht_forces_e(st, n0, rows, sparse, e0, M, par):
    """compiled.integrator._hht_forces with the droppers' elongation offset e0 given (the
    messenger's part of it at the state), on the contact wire's DOFs."""
    force, s, y, yd, slack = st[1], st[3], st[6], st[7], st[9]
    B, kslack = M[_B], M[_KSLACK]
    m = s.shape[0]
    r_s = _band_mv(M[_ABK], s)
    Bp, Bj, Bv = M[_BP], M[_BJ], M[_BV]
    for i in range(slack.shape[0]):
        if slack[i]:
            c = kslack[i] * (_row_dot(i, s, 1.0, B, Bp, Bj, Bv) + e0[i])
            _row_sub(r_s, -c, i, B, Bp, Bj, Bv)  # r_s += c B_i
    if force != 0.0:
        for q in range(4 if sparse else m):
            j = rows[q] if sparse else q
            if j >= 0:
                r_s[j] -= force * n0[j]
    r_p = _small_mv(M[_PC], yd) + _small_mv(M[_PK], y) - M[_PF]
    r_p[0] += par[_SHARE] * force
    return r_s, r_p


# -- consistent accelerations ------------------------------------------------------------------
@kernel
def _acc_free(st, M, par):
    """Consistent accelerations in free flight (compiled.free_step._acc_free) of the contact
    wire, with the messenger's load; the messenger's acceleration is kept."""
    t, _, _, s, sd, sdd, y, yd, ydd, slack, dm, vm, am = st
    fac_M, pc = M[_FAC_M], M[_PC]
    pk, pf, invMp, B = M[_PK], M[_PF], M[_INVMP], M[_B]
    kslack = M[_KSLACK]
    e0 = _e0_of(dm, M[_E0], M[_BM_P], M[_BM_J], M[_BM_V])
    m = s.shape[0]
    rhs_s = np.zeros(m)
    Bp, Bj, Bv = M[_BP], M[_BJ], M[_BV]
    _slack_preload(rhs_s, slack, kslack, e0, B, Bp, Bj, Bv)
    Csd, Ks = _band_mv(M[_ABC], sd), _band_mv(M[_ABK], s)
    for i in range(m):
        rhs_s[i] = rhs_s[i] - Csd[i] - Ks[i]
    _coupling_sub(rhs_s, dm, vm, par[_RB], 1.0, M[_KCM_P], M[_KCM_J], M[_KCM_V])
    for i in range(slack.shape[0]):
        if slack[i]:
            c = _row_dot(i, s, kslack[i], B, Bp, Bj, Bv)
            if c != 0.0:
                _row_sub(rhs_s, c, i, B, Bp, Bj, Bv)
    rhs_p = pf - _small_mv(pc, yd) - _small_mv(pk, y)
    sdd_new = banded_solve(fac_M, rhs_s)
    return (t, 0.0, False, s, sd, sdd_new, y, yd, _small_mv(invMp, rhs_p), slack, dm, vm, am)


@kernel
def _acc_contact(st, element, M, W, par):
    """Consistent accelerations in contact (compiled.contact_step._acc_contact) of the contact
    wire, with the messenger's load; the messenger's acceleration is kept."""
    t, _, _, s, sd, sdd, y, yd, ydd, slack, dm, vm, am = st
    fac_M, pc = M[_FAC_M], M[_PC]
    pk, pf, invMp, gp = M[_PK], M[_PF], M[_INVMP], M[_GP]
    B, kslack = M[_B], M[_KSLACK]
    e0 = _e0_of(dm, M[_E0], M[_BM_P], M[_BM_J], M[_BM_V])
    wval, w = W[3], W[4]
    v = par[_V]
    _wire_at(par[_X0] + v * t, element, M, W)
    n, n1, n2 = w[0], w[1], w[2]
    zs2 = wval[2]
    m = s.shape[0]
    Csd, Ks = _band_mv(M[_ABC], sd), _band_mv(M[_ABK], s)
    rhs_s = np.empty(m)
    for i in range(m):
        rhs_s[i] = -Csd[i] - Ks[i]
    _coupling_sub(rhs_s, dm, vm, par[_RB], 1.0, M[_KCM_P], M[_KCM_J], M[_KCM_V])
    Bp, Bj, Bv = M[_BP], M[_BJ], M[_BV]
    _slack_preload(rhs_s, slack, kslack, e0, B, Bp, Bj, Bv)
    for i in range(slack.shape[0]):
        if slack[i]:
            _row_sub(rhs_s, kslack[i] * _row_dot(i, s, 1.0, B, Bp, Bj, Bv), i, B, Bp, Bj, Bv)
    rhs_p = pf - _small_mv(pc, yd) - _small_mv(pk, y)
    x0_s = banded_solve(fac_M, rhs_s)
    x1_s = _local_solve(fac_M, n, W[12], W[13][_UNITS_MASS], W[14][_UNITS_MASS], W[15][_UNITS_MASS])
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
    return (t, lam, True, s, sd, sdd_new, y, yd, x0_p + lam * x1_p, slack, dm, vm, am)


# -- the steps ---------------------------------------------------------------------------------
@inlined
def _step_contact(st, h, element, M, W, par, ipar):
    """One IMEX step in contact: the messenger's predictor, the contact wire's HHT step
    (compiled.contact_step._step_contact with the messenger's load), the messenger's
    acceleration and velocity."""
    t, _, _, s, sd, sdd, y, yd, ydd, slack, dm, vm, am = st
    fac_M, pm, pc, pf = M[_FAC_M], M[_PM], M[_PC], M[_PF]
    gp, B, kslack = M[_GP], M[_B], M[_KSLACK]
    Bp, Bj, Bv = M[_BP], M[_BJ], M[_BV]
    cnt, fst, wkey, wval, w, err, ckey, cn, Zc, Wtc, Sc, Sinvc = W[:12]
    v, dt = par[_V], par[_DT]
    hht = ipar[_HHT] != 0
    kap, wgt = par[_KAP], par[_WGT]
    t1 = t + h
    h = _step_length(h, dt)
    # the messenger, predicted; its load on the contact wire at t_{n+1} and t_n
    frozen = ipar.shape[0] > 3 and ipar[3] != 0  # timing only: the messenger not stepped
    if frozen:
        dm1, vt, xb, tau = dm, vm, dm, h
    else:
        dm1, vt, xb, tau = _mess_subcycle(dm, vm, am, s, sd, sdd, slack, h, M, par)
    e0_1 = _e0_of(dm1, M[_E0], M[_BM_P], M[_BM_J], M[_BM_V])
    a0, a1, a2, a3, a4, a5 = _coefficients(h, par[_BETA], par[_GAMMA])
    m = s.shape[0]
    rows, sparse = W[12], M[_WIRE_ROWS].shape[0] == 0
    n_sup = 4 if sparse else m
    if hht:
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
    a0_m = a0 * kap if hht else a0
    fac, inv_p = _regular_or(h, dt, M, a0_m, a1)
    hM_s, hC_s = np.empty(m), np.empty(m)
    c_s, vn1 = np.empty(m), np.empty(m)
    m2v, mvv = -2.0 * v, -v * v
    na = np.empty(m) if hht else n
    for q in range(n_sup):
        i = rows[q] if sparse else q
        if i < 0:
            continue
        if hht:
            na[i] = n[i] - wgt * n0[i]
        vn1[i] = m2v * n1[i]
        c_s[i] = a0 * -na[i] + a1 * vn1[i] + mvv * n2[i]
    rhs_s = np.empty(m)
    if hht:
        e0_0 = _e0_of(dm, M[_E0], M[_BM_P], M[_BM_J], M[_BM_V])
        vC = np.empty(m)
        for i in range(m):
            hM_s[i] = a0 * s[i] + a2 * sd[i] + a3 * sdd[i]
            hC_s[i] = a1 * s[i] + a4 * sd[i] + a5 * sdd[i]
            vC[i] = hC_s[i] + wgt * sd[i]
        r_s, r_p = _hht_forces_e(st, n0, rows, sparse, e0_0, M, par)
        MhM, ChC = _band_mv(M[_ABM], hM_s), _band_mv(M[_ABC], vC)
        for i in range(m):
            rhs_s[i] = kap * MhM[i] + ChC[i] + wgt * r_s[i]
        _coupling_sub(rhs_s, dm, vm, par[_RB], -wgt, M[_KCM_P], M[_KCM_J], M[_KCM_V])
    else:
        for i in range(m):
            hM_s[i] = a0 * s[i] + a2 * sd[i] + a3 * sdd[i]
            hC_s[i] = a1 * s[i] + a4 * sd[i] + a5 * sdd[i]
        MhM, ChC = _band_mv(M[_ABM], hM_s), _band_mv(M[_ABC], hC_s)
        for i in range(m):
            rhs_s[i] = MhM[i] + ChC[i]
    _coupling_sub(rhs_s, dm1, vt, par[_RB], 1.0, M[_KCM_P], M[_KCM_J], M[_KCM_V])
    if h == dt:
        x1_s = _local_solve(
            fac, n, W[12], W[13][_UNITS_STEP], W[14][_UNITS_STEP], W[15][_UNITS_STEP]
        )
    else:
        x1_s = banded_solve(fac, n)
    hM_p, hC_p = a0 * y + a2 * yd + a3 * ydd, a1 * y + a4 * yd + a5 * ydd
    if hht:
        rhs_p = pf + kap * (pm * hM_p) + _small_mv(pc, hC_p) + wgt * r_p
        c_p0 = a0 * kap
        g_n = m2v * _reader_dot(n10, sd, rows, sparse) + mvv * _reader_dot(n20, s, rows, sparse)
        g_n += mvv * zs2_0
        d1 = v * v * zs2 + wgt * g_n + (kap * hM_p[0] - _reader_dot(na, hM_s, rows, sparse))
        d1 += _reader_dot(vn1, hC_s, rows, sparse)
    else:
        rhs_p = pf + pm * hM_p + _small_mv(pc, hC_p)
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
        rhs = rhs_s.copy()
        _slack_preload(rhs, slack, kslack, e0_1, B, Bp, Bj, Bv)
        x0_s = banded_solve(fac, rhs)
        cx0 = _reader_dot(c_s, x0_s, rows, sparse) + c_p0 * x0_p[0]
        Q_s = np.empty(m)
        if _any(slack):
            Z, Wt, S, S_inv = _slack_system(
                slack, h == dt, fac, B, kslack, ckey, cn, Zc, Wtc, Sc, Sinvc
            )
            u0 = np.dot(S_inv, _wt_times(slack, kslack, Wt, x0_s, B, Bp, Bj, Bv))
            u1 = np.dot(S_inv, _wt_times(slack, kslack, Wt, x1_s, B, Bp, Bj, Bv))
            cZ = np.empty(Z.shape[0])
            for j in range(Z.shape[0]):
                cZ[j] = _reader_dot(c_s, Z[j], rows, sparse)
            lam = (d1 - (cx0 - np.dot(cZ, u0))) / (cx1 - np.dot(cZ, u1))
            corr = np.dot(Z.T, u0 + lam * u1)
            for i in range(m):
                Q_s[i] = x0_s[i] + lam * x1_s[i] - corr[i]
        else:
            lam = (d1 - cx0) / cx1
            for i in range(m):
                Q_s[i] = x0_s[i] + lam * x1_s[i]
        new_slack = _dropper_slack(Q_s, e0_1, B, Bp, Bj, Bv)
        if _equal(new_slack, slack):
            settled = True
            break
        slack = new_slack
    Q_p = x0_p + lam * x1_p
    if not settled:
        cnt[_UNSETTLED] += 1
    if not (_is_finite(Q_s) and _is_finite(Q_p)):
        err[0], err[1] = BLOWUP_SOLVE, t1
        return st
    Qdd_s, Qd_s = np.empty(m), np.empty(m)
    for i in range(m):
        Qdd_s[i] = a0 * Q_s[i] - hM_s[i]
        Qd_s[i] = a1 * Q_s[i] - hC_s[i]
    Qdd_p, Qd_p = a0 * Q_p - hM_p, a1 * Q_p - hC_p
    Minv_n = _local_solve(
        fac_M, n, W[12], W[13][_UNITS_MASS], W[14][_UNITS_MASS], W[15][_UNITS_MASS]
    )
    drift = _project(
        n, n1, zs, zs1, v, par[_SHARE], pm[0], Minv_n, Q_s, Qd_s, Q_p, Qd_p, rows, sparse
    )
    fst[_DRIFT] = max(fst[_DRIFT], drift)
    if frozen:
        am1, vm1 = am, vm
    else:
        am1, vm1 = _mess_acc(xb, vt, Q_s, Qd_s, slack, e0_1, tau, M, par)
    return (t1, lam, True, Q_s, Qd_s, Qdd_s, Q_p, Qd_p, Qdd_p, slack, dm1, vm1, am1)


@inlined
def _step_free(st, h, M, W, par, ipar):
    """One IMEX step in free flight (compiled.free_step._step_free with the messenger)."""
    t, _, _, s, sd, sdd, y, yd, ydd, slack, dm, vm, am = st
    pm, pc, pf, B = M[_PM], M[_PC], M[_PF], M[_B]
    kslack = M[_KSLACK]
    Bp, Bj, Bv = M[_BP], M[_BJ], M[_BV]
    cnt, fst, wkey, wval, w, err, ckey, cn, Zc, Wtc, Sc, Sinvc = W[:12]
    dt, gamma = par[_DT], par[_GAMMA]
    hht = ipar[_HHT] != 0
    kap, wgt = par[_KAP], par[_WGT]
    t1 = t + h
    h = _step_length(h, dt)
    frozen = ipar.shape[0] > 3 and ipar[3] != 0  # timing only: the messenger not stepped
    if frozen:
        dm1, vt, xb, tau = dm, vm, dm, h
    else:
        dm1, vt, xb, tau = _mess_subcycle(dm, vm, am, s, sd, sdd, slack, h, M, par)
    e0_1 = _e0_of(dm1, M[_E0], M[_BM_P], M[_BM_J], M[_BM_V])
    a0, a1, a2, a3, a4, a5 = _coefficients(h, par[_BETA], gamma)
    a0_m = a0 * kap if hht else a0
    fac, inv_p = _regular_or(h, dt, M, a0_m, a1)
    m = s.shape[0]
    hM_s, hC_s = np.empty(m), np.empty(m)
    for i in range(m):
        hM_s[i] = a0 * s[i] + a2 * sd[i] + a3 * sdd[i]
        hC_s[i] = a1 * s[i] + a4 * sd[i] + a5 * sdd[i]
    hM_p, hC_p = a0 * y + a2 * yd + a3 * ydd, a1 * y + a4 * yd + a5 * ydd
    base = np.empty(m)
    if hht:
        e0_0 = _e0_of(dm, M[_E0], M[_BM_P], M[_BM_J], M[_BM_V])
        r_s, r_p = _hht_forces_e(st, sd, W[12], M[_WIRE_ROWS].shape[0] == 0, e0_0, M, par)
        vC = np.empty(m)
        for i in range(m):
            vC[i] = hC_s[i] + wgt * sd[i]
        MhM, ChC = _band_mv(M[_ABM], hM_s), _band_mv(M[_ABC], vC)
        for i in range(m):
            base[i] = kap * MhM[i] + (ChC[i] + wgt * r_s[i])
        _coupling_sub(base, dm, vm, par[_RB], -wgt, M[_KCM_P], M[_KCM_J], M[_KCM_V])
        rhs_p = pf + kap * (pm * hM_p) + (_small_mv(pc, hC_p) + wgt * r_p)
    else:
        MhM, ChC = _band_mv(M[_ABM], hM_s), _band_mv(M[_ABC], hC_s)
        for i in range(m):
            base[i] = MhM[i] + ChC[i]
        rhs_p = pf + pm * hM_p + _small_mv(pc, hC_p)
    _coupling_sub(base, dm1, vt, par[_RB], 1.0, M[_KCM_P], M[_KCM_J], M[_KCM_V])
    Q_p = _small_mv(inv_p, rhs_p)
    Qdd_p = a0 * (Q_p - y) - a2 * yd - a3 * ydd
    Qd_p = yd + h * ((1.0 - gamma) * ydd + gamma * Qdd_p)
    settled = False
    Q_s = s
    for _ in range(ipar[_MAXITER]):
        cnt[_ITER] += 1
        R = np.zeros(m)
        _slack_preload(R, slack, kslack, e0_1, B, Bp, Bj, Bv)
        for i in range(m):
            R[i] += base[i]
        Q_s = banded_solve(fac, R)
        if _any(slack):
            Z, Wt, S, S_inv = _slack_system(
                slack, h == dt, fac, B, kslack, ckey, cn, Zc, Wtc, Sc, Sinvc
            )
            corr = np.dot(Z.T, np.linalg.solve(S, _wt_times(slack, kslack, Wt, Q_s, B, Bp, Bj, Bv)))
            for i in range(m):
                Q_s[i] -= corr[i]
        new_slack = _dropper_slack(Q_s, e0_1, B, Bp, Bj, Bv)
        if _equal(new_slack, slack):
            settled = True
            break
        slack = new_slack
    if not settled:
        cnt[_UNSETTLED] += 1
    if not (_is_finite(Q_s) and _is_finite(Q_p)):
        err[0], err[1] = BLOWUP_SOLVE, t1
        return st
    Qdd_s, Qd_s = np.empty(m), np.empty(m)
    g1 = 1.0 - gamma
    for i in range(m):
        qdd = a0 * (Q_s[i] - s[i]) - a2 * sd[i] - a3 * sdd[i]
        Qdd_s[i] = qdd
        Qd_s[i] = sd[i] + h * (g1 * sdd[i] + gamma * qdd)
    if frozen:
        am1, vm1 = am, vm
    else:
        am1, vm1 = _mess_acc(xb, vt, Q_s, Qd_s, slack, e0_1, tau, M, par)
    return (t1, 0.0, False, Q_s, Qd_s, Qdd_s, Q_p, Qd_p, Qdd_p, slack, dm1, vm1, am1)
