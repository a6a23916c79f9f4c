"""Newmark's and HHT-alpha's pieces of a compiled step: the coefficients a0..a5 for a step
h, the regular step's length, its factorised base K + a0 M + a1 C (HHT: the inertia divided by
1 + alpha) and the pantograph block's inverse, and HHT's previous-step forces r_n."""

from __future__ import annotations

import numpy as np

from .band import _small_inv, _small_mv
from .bordered import _BC, _BK, _BM, _FBREG, _mv2, bordered_factor
from .cholesky import banded_cholesky_of_sum
from .droppers import _row_dot, _row_sub
from .jit import inlined, kernel
from .layout import (
    _ABC,
    _ABK,
    _ABM,
    _B,
    _BJ,
    _BP,
    _BV,
    _FAC_REG,
    _INVP_REG,
    _KAP,
    _KSLACK,
    _PC,
    _PF,
    _PK,
    _PM,
    _RA,
    _RB,
    _SHARE,
    _WGT,
)


@inlined
def _coefficients(h, beta, gamma):
    """Newmark's a0..a5 for a step h (NewmarkSolver._newmark_coefficients)."""
    b, g = beta, gamma
    a0 = 1.0 / (b * h * h)
    a1 = g / (b * h)
    a2 = 1.0 / (b * h)
    a3 = 1.0 / (2 * b) - 1.0
    a4 = g / b - 1.0
    a5 = h * (g / (2 * b) - 1.0)
    return a0, a1, a2, a3, a4, a5


@inlined
def _step_length(h, dt):
    """The regular step dt when h is dt up to round-off, else h (NewmarkSolver._step_length)."""
    return dt if abs(h - dt) <= 1e-9 * dt else h


@inlined
def _histories(y, yd, ydd, a0, a1, a2, a3, a4, a5):
    """Newmark's histories hM = a0 y + a2 y' + a3 y'' and hC = a1 y + a4 y' + a5 y'' of a
    displacement, velocity and acceleration (n,) each (the structure's or the pantograph's), as
    a loop: numba lowers a 1-D array expression with broadcasting checks and an allocation per
    operand, several times the code of the loop, in the loop's module (compiled/jit.py); entry by
    entry the same operations."""
    n = y.shape[0]
    hM, hC = np.empty(n), np.empty(n)
    for i in range(n):
        hM[i] = a0 * y[i] + a2 * yd[i] + a3 * ydd[i]
        hC[i] = a1 * y[i] + a4 * yd[i] + a5 * ydd[i]
    return hM, hC


@inlined
def _axpy(x, a, y):
    """x + a y (new array), as a loop (see :func:`_histories`)."""
    out = np.empty(x.shape[0])
    for i in range(x.shape[0]):
        out[i] = x[i] + a * y[i]
    return out


@inlined
def _pantograph_load(pf, pc, yd, pk, y):
    """f_p - C_p y' - K_p y (n_p,), the pantograph's load less its damping and stiffness
    forces (the consistent accelerations' right-hand side), as a loop (see
    :func:`_histories`)."""
    Cy, Ky = _small_mv(pc, yd), _small_mv(pk, y)
    out = np.empty(pf.shape[0])
    for i in range(pf.shape[0]):
        out[i] = pf[i] - Cy[i] - Ky[i]
    return out


@kernel
def _regular_or(h, dt, M, a0, a1, arrow):
    """The factorised base K + a0 M + a1 C and the pantograph block's inverse: kept for the
    regular step, made afresh for the pieces (NewmarkSolver._base). Returns (fac, fbd, inv):
    ``fbd`` None for a banded structure (``arrow`` None), the factor's border for a
    bordered-diagonal one (:mod:`.bordered`)."""
    if h == dt:
        if arrow is None:
            return M[_FAC_REG], None, M[_INVP_REG]
        return M[_FAC_REG], arrow[_FBREG], M[_INVP_REG]
    # K + a0 M + a1 C (summed inside the factorisation) and pk + a0 diag(pm) + a1 pc,
    # elementwise as numpy would (loops: a 2-D array expression compiles to several times
    # the code)
    pm, pc, pk = M[_PM], M[_PC], M[_PK]
    n_p = pm.shape[0]
    A_p = np.empty((n_p, n_p))
    for i in range(n_p):
        for j in range(n_p):
            A_p[i, j] = pk[i, j] + a0 * (pm[i] if i == j else 0.0) + a1 * pc[i, j]
    if arrow is None:
        fac = banded_cholesky_of_sum(M[_ABK], M[_ABM], M[_ABC], a0, a1)
        return fac, None, _small_inv(A_p)
    fac, fbd = bordered_factor(
        M[_ABK], M[_ABM], M[_ABC], arrow[_BK], arrow[_BM], arrow[_BC], a0, a1
    )
    return fac, fbd, _small_inv(A_p)


@kernel
def _hht_rayleigh(s, sd, sdd, a, M, par, arrow):
    """Newmark's histories and HHT's structure load where C = alpha M + beta K, in one pass:
    hM = a0 s + a2 s' + a3 s'', hC = a1 s + a4 s' + a5 s'' and the load kap M hM + C vC +
    w K s (vC = hC + w s', the C s'_n of r_n folded in) as M (kap hM + alpha vC) + K (beta vC
    + w s): two band products instead of three (the band arrays are read from memory, which
    makes a product's cost: ~29 us each on the main job's line), summed block by block
    (:func:`~.band._band_mv2`); the same sum in another order than C's own product
    (round-off). ``a`` = (a0, a1, a2, a3, a4, a5) (:func:`_coefficients`); kap, w: HHT-alpha's
    weights, alpha, beta: par[_RA], par[_RB] (Structure.rayleigh); ``arrow``: the structure's
    borders or None (:mod:`.bordered`). Returns (hM, hC, load)."""
    a0, a1, a2, a3, a4, a5 = a
    kap, wgt, ra, rb = par[_KAP], par[_WGT], par[_RA], par[_RB]
    m = s.shape[0]
    hM_s, hC_s = np.empty(m), np.empty(m)
    X, Y = np.empty(m), np.empty(m)
    for i in range(m):
        si, sdi, sddi = s[i], sd[i], sdd[i]
        hm = a0 * si + a2 * sdi + a3 * sddi
        hc = a1 * si + a4 * sdi + a5 * sddi
        vc = hc + wgt * sdi
        hM_s[i], hC_s[i] = hm, hc
        X[i] = kap * hm + ra * vc
        Y[i] = rb * vc + wgt * si
    return hM_s, hC_s, _mv2(M[_ABM], X, M[_ABK], Y, arrow)


@kernel
def _hht_forces(r_s, scale, st, n0, rows, sparse, e0, M, par):
    """HHT's previous-step forces at the state ``st`` (NewmarkSolver._hht_forces) but for the
    structure's K s and C s': adds scale (sum_slack k_i (B_i s + e_i) B_i^T - n0 F) to
    ``r_s`` in place (the caller takes K s into r_s first, or, where C = alpha M + beta K,
    into its own M and K products, and folds C s' into its C product; e_i the droppers'
    static elongation ``e0``: the model's, or with ``direct-imex`` moved by the messenger) and
    returns r_p = C_p y' + K_p y - f_p + (1 - c) F e_0; n0 the contact wire's reader at the
    state (read only when F != 0, and only where readers are nonzero: ``rows``, ``sparse`` as
    :func:`~.wire._reader_dot`). With scale 1 the operations of r_s = K s + ... itself."""
    force, s, y, yd, slack = st[1], st[3], st[6], st[7], st[9]
    B, kslack = M[_B], M[_KSLACK]
    m = s.shape[0]
    Bp, Bj, Bv = M[_BP], M[_BJ], M[_BV]
    for i in range(slack.shape[0]):
        if slack[i]:
            c = scale * (kslack[i] * (_row_dot(i, s, 1.0, B, Bp, Bj, Bv) + e0[i]))
            _row_sub(r_s, -c, i, B, Bp, Bj, Bv)  # r_s += c B_i
    if force != 0.0:
        f = scale * force
        for q in range(4 if sparse else m):
            j = rows[q] if sparse else q
            if j >= 0:
                r_s[j] -= f * n0[j]
    Cy, Ky, pf = _small_mv(M[_PC], yd), _small_mv(M[_PK], y), M[_PF]
    r_p = np.empty(pf.shape[0])
    for i in range(pf.shape[0]):
        r_p[i] = Cy[i] + Ky[i] - pf[i]
    r_p[0] += par[_SHARE] * force
    return r_p
