r"""The modal Newmark time loop compiled with numba (``modal-newmark``'s fast path).

For a mass-normalised modal structure (M, C, K exactly diagonal), compatibility contact by a
Lagrange multiplier and Newmark's scheme, the Python loop of :class:`~.newmark.NewmarkSolver`
(with :class:`~.base.Solver`'s ``run`` / ``advance`` / ``_advance_to``) spends almost all its
time in the interpreter: some forty numpy calls per step on vectors of ~1000-2300 basis
coordinates, and the orchestration around them. The kernels below are the same algorithm,
operation by operation, written for numba:

- :func:`_wire_at` — the contact wire under the head (Hermite functions of the element times
  its four contact-wire basis rows, plus the static height, slope and curvature);
- :func:`_step_contact` — ``NewmarkSolver._step_lagrange``: the multiplier, the slack-dropper
  active set with the Woodbury update, the projection (:func:`_project`);
- :func:`_step_free` — ``NewmarkSolver._step`` in free flight (structure and pantograph
  uncoupled, the slack droppers by Woodbury);
- :func:`_acc_contact`, :func:`_acc_free` — the consistent accelerations;
- :func:`_release`, :func:`_impact` — the contact events;
- :func:`_advance_to`, :func:`_advance` — a step cut at the mesh nodes, events located by
  linear interpolation of the force (loss) or of the gap (regain);
- :func:`run_chunk` — ``Solver.run`` for a range of steps, with its checks and the record.

A state is a tuple ``(t, force, in_contact, s, sd, sdd, y, yd, ydd, slack)`` of fresh arrays,
as the Python ``State``. Counters, the largest constraint error and drift and the impulse sum
live in small work arrays; an error (non-finite solution, runaway head) is returned as a
code, and :class:`FastModalNewmarkSolver` raises the Python path's ``SimulationError`` with
the same message. The results equal the Python path's to round-off (the products are the same
BLAS calls; a few small ones differ in summation order).
"""

from __future__ import annotations

import numba
import numpy as np

from ..fem.assembly import DOF_PER_NODE, WIRE_OFFSET
from .base import SimulationError, State
from .newmark import NewmarkSolver

# -- indices of the work arrays -------------------------------------------------------------
#: counters, in the order of Solver.counters
COUNTER_NAMES = (
    "steps",
    "contact_losses",
    "contact_regains",
    "dropper_iterations",
    "max_slack_droppers",
    "active_set_unsettled",
    "chatter_steps",
    "node_crossings",
)
_STEPS, _LOSSES, _REGAINS, _ITER, _MAXSLACK, _UNSETTLED, _CHATTER, _NODES = range(8)
#: floats: max constraint error [m], max constraint drift [m], impulse total [N s]
_ERR, _DRIFT, _IMPULSE = range(3)
#: error codes (err[0]); err[1] the time, err[2] the head's displacement
OK, BLOWUP_SOLVE, BLOWUP_STATE, RUNAWAY = 0, 1, 2, 3

# the model tuple (FastModalNewmarkSolver._model), in this order
(
    _DM,
    _DC,
    _DK,
    _INVM,
    _PM,
    _PC,
    _PK,
    _PF,
    _INVMP,
    _GP,
    _NODE_X,
    _WIRE_ROWS,
    _WIRE_STATIC,
    _B,
    _E0,
    _KSLACK,
    _SUPPORT_ROWS,
    _INV_REG,
    _INVP_REG,
) = range(19)

# params (float64): v, dt, x_start, t_end, beta, gamma, head share
_V, _DT, _X0, _TEND, _BETA, _GAMMA, _SHARE = range(7)


# -- small pieces ---------------------------------------------------------------------------
@numba.njit(cache=True)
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


@numba.njit(cache=True)
def _step_length(h, dt):
    """The regular step dt when h is dt up to round-off, else h (NewmarkSolver._step_length)."""
    return dt if abs(h - dt) <= 1e-9 * dt else h


@numba.njit(cache=True)
def _shape_functions(xi, h):
    """(3, 4) Hermite N, dN/dx, d2N/dx2 (fem.beam.shape_functions_scalar)."""
    xi2 = xi * xi
    xi3 = xi2 * xi
    S = np.empty((3, 4))
    S[0, 0] = 1 - 3 * xi2 + 2 * xi3
    S[0, 1] = h * (xi - 2 * xi2 + xi3)
    S[0, 2] = 3 * xi2 - 2 * xi3
    S[0, 3] = h * (xi3 - xi2)
    S[1, 0] = (-6 * xi + 6 * xi2) / h
    S[1, 1] = 1 - 4 * xi + 3 * xi2
    S[1, 2] = (6 * xi - 6 * xi2) / h
    S[1, 3] = 3 * xi2 - 2 * xi
    S[2, 0] = (-6 + 12 * xi) / (h * h)
    S[2, 1] = (-4 + 6 * xi) / h
    S[2, 2] = (6 - 12 * xi) / (h * h)
    S[2, 3] = (6 * xi - 2) / h
    return S


#: reductions may be reordered (vectorised): sums and dot products differ from BLAS' only in
#: round-off; nothing else is relaxed (NaN and inf propagate as without it)
_REDUCE = {"reassoc"}


@numba.njit(cache=True, fastmath=_REDUCE)
def _dot(a, b):
    """a . b for 1-D arrays, vectorised."""
    acc = 0.0
    for i in range(a.shape[0]):
        acc += a[i] * b[i]
    return acc


@numba.njit(cache=True, fastmath=_REDUCE)
def _is_finite(a):
    """Whether the sum of a is finite (a non-finite entry makes it so: Solver._check)."""
    acc = 0.0
    for i in range(a.shape[0]):
        acc += a[i]
    return np.isfinite(acc)


@numba.njit(cache=True)
def _small_mv(A, x):
    """A @ x for the pantograph's few DOFs (a loop: BLAS' call costs more than the sum)."""
    n = A.shape[0]
    out = np.empty(n)
    for i in range(n):
        acc = 0.0
        for j in range(x.shape[0]):
            acc += A[i, j] * x[j]
        out[i] = acc
    return out


@numba.njit(cache=True)
def _wire_at(x, element, node_x, wire_rows, wire_static, wkey, wval, w):
    """The contact wire at x on ``element`` (< 0: the element containing x, the right one at
    a node), as Structure.wire_point: fills ``w`` (3, m) with n, n1, n2 and ``wval`` with zs,
    zs1, zs2. The last (x, element) is kept in ``wkey``: read again, nothing is recomputed."""
    n_nodes = node_x.shape[0]
    if element < 0:
        e = np.searchsorted(node_x, x, side="right") - 1
    else:
        e = element
    e = min(max(e, 0), n_nodes - 2)
    if wkey[2] != 0.0 and wkey[0] == x and wkey[1] == e:
        return
    h = node_x[e + 1] - node_x[e]
    S = _shape_functions((x - node_x[e]) / h, h)
    # the element's DOFs (w_e, w'_e, w_e+1, w'_e+1): basis rows of nodes e and e + 1
    r0, r1 = wire_rows[e, 0], wire_rows[e, 1]
    r2, r3 = wire_rows[e + 1, 0], wire_rows[e + 1, 1]
    for k in range(3):
        s0, s1, s2, s3 = S[k, 0], S[k, 1], S[k, 2], S[k, 3]
        wk = w[k]
        for j in range(wk.shape[0]):
            wk[j] = s0 * r0[j] + s1 * r1[j] + s2 * r2[j] + s3 * r3[j]
    u = (wire_static[e, 0], wire_static[e, 1], wire_static[e + 1, 0], wire_static[e + 1, 1])
    for k in range(3):
        wval[k] = S[k, 0] * u[0] + S[k, 1] * u[1] + S[k, 2] * u[2] + S[k, 3] * u[3]
    wkey[0], wkey[1], wkey[2] = x, e, 1.0


@numba.njit(cache=True)
def _regular_or(h, dt, inv_reg, invp_reg, dM, dC, dK, pm, pc, pk, a0, a1):
    """The factorised base K + a0 M + a1 C (diagonal) and the pantograph block's inverse:
    kept for the regular step, made afresh for the pieces (NewmarkSolver._base)."""
    if h == dt:
        return inv_reg, invp_reg
    inv_s = np.empty(dM.shape[0])
    for i in range(inv_s.shape[0]):
        inv_s[i] = 1.0 / (dK[i] + a0 * dM[i] + a1 * dC[i])
    A_p = pk + a0 * np.diag(pm) + a1 * pc
    return inv_s, np.ascontiguousarray(np.linalg.inv(A_p))


@numba.njit(cache=True)
def _slack_system(slack, regular, inv_s, B, kslack, cache_key, cache_n, Zc, Wtc, Sc, Sinvc):
    """The Woodbury pieces of the slack droppers (_BlockSolve.slack_system), one row per
    dropper: Z (k, m) = B_i / diag(A), Wt (k, m) = k_i B_i, S = I + Wt Z^T and its inverse.
    The last set of the regular step is kept in the cache arrays."""
    idx = np.flatnonzero(slack)
    k = idx.size
    if regular and cache_n[0] == k and np.array_equal(cache_key, slack):
        return Zc[:k], Wtc[:k], Sc[: k * k].reshape(k, k), Sinvc[: k * k].reshape(k, k)
    if regular:
        Z, Wt = Zc[:k], Wtc[:k]
    else:
        Z, Wt = np.empty((k, B.shape[1])), np.empty((k, B.shape[1]))
    for j in range(k):
        i = idx[j]
        Z[j] = B[i] * inv_s
        Wt[j] = kslack[i] * B[i]
    S = np.eye(k) + np.dot(Wt, Z.T)
    S_inv = np.ascontiguousarray(np.linalg.inv(S))
    if regular:
        Sc[: k * k] = S.reshape(k * k)
        Sinvc[: k * k] = S_inv.reshape(k * k)
        cache_key[:] = slack
        cache_n[0] = k
        return Zc[:k], Wtc[:k], Sc[: k * k].reshape(k, k), Sinvc[: k * k].reshape(k, k)
    return Z, Wt, S, S_inv


@numba.njit(cache=True)
def _dropper_slack(s, B, e0):
    """Dropper i slack: static elongation + (B s)_i < 0 (Solver.dropper_slack); B s is one
    BLAS product, (n_droppers, m) by m: the largest single cost of a step."""
    return (e0 + np.dot(B, s)) < 0.0


@numba.njit(cache=True)
def _slack_preload(rhs, slack, kslack, e0, B):
    """rhs less the slack droppers' preload change sum_i k_i e_i B_i, in place."""
    for i in np.flatnonzero(slack):
        c = kslack[i] * e0[i]
        Bi = B[i]
        for j in range(rhs.shape[0]):
            rhs[j] -= c * Bi[j]


@numba.njit(cache=True)
def _project(n, n1, zs, zs1, v, share, m0, invM, s, sd, y, yd):
    """Position and velocity back on the constraint along M^-1 Gc, in place; returns the
    drift removed [m] (NewmarkSolver._project)."""
    head = share / m0
    m = s.shape[0]
    Minv_n = np.empty(m)
    for i in range(m):
        Minv_n[i] = n[i] * invM[i]
    den = _dot(n, Minv_n) + head
    g = y[0] - zs - _dot(n, s)
    c = g / den
    for i in range(m):
        s[i] += Minv_n[i] * c
    y[0] -= g * head / den
    gd = yd[0] - (v * zs1 + v * _dot(n1, s) + _dot(n, sd))
    c = gd / den
    for i in range(m):
        sd[i] += Minv_n[i] * c
    yd[0] -= gd * head / den
    return abs(g)


# -- the two operations of fixed contact mode ----------------------------------------------
@numba.njit(cache=True)
def _acc_contact(st, element, M, W, par):
    """Consistent accelerations in contact (NewmarkSolver._accelerations_lagrange)."""
    t, _, _, s, sd, sdd, y, yd, ydd, slack = st
    dC, dK, invM, pc = M[_DC], M[_DK], M[_INVM], M[_PC]
    pk, pf, invMp, gp = M[_PK], M[_PF], M[_INVMP], M[_GP]
    node_x, wire_rows, wire_static, B = M[_NODE_X], M[_WIRE_ROWS], M[_WIRE_STATIC], M[_B]
    e0, kslack = M[_E0], M[_KSLACK]
    wkey, wval, w = W[2], W[3], W[4]
    v = par[_V]
    _wire_at(par[_X0] + v * t, element, node_x, wire_rows, wire_static, wkey, wval, w)
    n, n1, n2 = w[0], w[1], w[2]
    zs2 = wval[2]
    m = s.shape[0]
    rhs_s = np.empty(m)
    for i in range(m):
        rhs_s[i] = -(dC[i] * sd[i]) - dK[i] * s[i]
    _slack_preload(rhs_s, slack, kslack, e0, B)
    for i in np.flatnonzero(slack):
        c = kslack[i] * _dot(B[i], s)
        Bi = B[i]
        for j in range(m):
            rhs_s[j] -= c * Bi[j]
    rhs_p = pf - _small_mv(pc, yd) - _small_mv(pk, y)
    x0_s, x1_s = np.empty(m), np.empty(m)
    for i in range(m):
        x0_s[i] = rhs_s[i] * invM[i]
        x1_s[i] = n[i] * invM[i]
    x0_p, x1_p = _small_mv(invMp, rhs_p), _small_mv(invMp, gp)
    rest = v * v * zs2 + 2.0 * v * _dot(n1, sd) + v * v * _dot(n2, s)
    ka_x0 = x0_p[0] - _dot(n, x0_s)
    ka_x1 = x1_p[0] - _dot(n, x1_s)
    lam = (rest - ka_x0) / ka_x1
    sdd_new = np.empty(m)
    for i in range(m):
        sdd_new[i] = x0_s[i] + lam * x1_s[i]
    return (t, lam, True, s, sd, sdd_new, y, yd, x0_p + lam * x1_p, slack)


@numba.njit(cache=True)
def _acc_free(st, M):
    """Consistent accelerations in free flight (NewmarkSolver._accelerations, general path:
    the slack droppers' stiffness change on the right-hand side, the mass diagonal)."""
    t, _, _, s, sd, sdd, y, yd, ydd, slack = st
    dC, dK, invM, pc = M[_DC], M[_DK], M[_INVM], M[_PC]
    pk, pf, invMp, B = M[_PK], M[_PF], M[_INVMP], M[_B]
    e0, kslack = M[_E0], M[_KSLACK]
    m = s.shape[0]
    rhs_s = np.zeros(m)
    _slack_preload(rhs_s, slack, kslack, e0, B)
    for i in range(m):
        rhs_s[i] = rhs_s[i] - dC[i] * sd[i] - dK[i] * s[i]
    for i in np.flatnonzero(slack):
        c = _dot(kslack[i] * B[i], s)
        if c != 0.0:
            Bi = B[i]
            for j in range(m):
                rhs_s[j] -= c * Bi[j]
    rhs_p = pf - _small_mv(pc, yd) - _small_mv(pk, y)
    sdd_new = np.empty(m)
    for i in range(m):
        sdd_new[i] = rhs_s[i] * invM[i]
    return (t, 0.0, False, s, sd, sdd_new, y, yd, _small_mv(invMp, rhs_p), slack)


@numba.njit(cache=True)
def _step_contact(st, h, element, M, W, par, ipar):
    """One Newmark step in contact (NewmarkSolver._step_lagrange): the multiplier, the
    slack-dropper active set (Woodbury), the projection."""
    t, _, _, s, sd, sdd, y, yd, ydd, slack = st
    dM, dC, dK, invM = M[_DM], M[_DC], M[_DK], M[_INVM]
    pm, pc, pk, pf = M[_PM], M[_PC], M[_PK], M[_PF]
    gp, node_x, wire_rows, wire_static = M[_GP], M[_NODE_X], M[_WIRE_ROWS], M[_WIRE_STATIC]
    B, e0, kslack, inv_reg = M[_B], M[_E0], M[_KSLACK], M[_INV_REG]
    invp_reg = M[_INVP_REG]
    cnt, fst, wkey, wval, w, err, ckey, cn, Zc, Wtc, Sc, Sinvc = W
    v, dt = par[_V], par[_DT]
    t1 = t + h
    h = _step_length(h, dt)
    a0, a1, a2, a3, a4, a5 = _coefficients(h, par[_BETA], par[_GAMMA])
    _wire_at(par[_X0] + v * t1, element, node_x, wire_rows, wire_static, wkey, wval, w)
    n, n1, n2 = w[0], w[1], w[2]
    zs, zs1, zs2 = wval[0], wval[1], wval[2]
    inv_s, inv_p = _regular_or(h, dt, inv_reg, invp_reg, dM, dC, dK, pm, pc, pk, a0, a1)
    m = s.shape[0]
    # Newmark: Q'' = a0 Q - hM, Q' = a1 Q - hC; the constraint c.Q = d1; x1 along Gc
    hM_s, hC_s, rhs_s = np.empty(m), np.empty(m), np.empty(m)
    c_s, x1_s, vn1 = np.empty(m), np.empty(m), np.empty(m)
    m2v, mvv = -2.0 * v, -v * v
    for i in range(m):
        hM = a0 * s[i] + a2 * sd[i] + a3 * sdd[i]
        hC = a1 * s[i] + a4 * sd[i] + a5 * sdd[i]
        hM_s[i], hC_s[i] = hM, hC
        rhs_s[i] = dM[i] * hM + dC[i] * hC
        vn1[i] = m2v * n1[i]
        c_s[i] = a0 * -n[i] + a1 * vn1[i] + mvv * n2[i]
        x1_s[i] = n[i] * inv_s[i]
    hM_p, hC_p = a0 * y + a2 * yd + a3 * ydd, a1 * y + a4 * yd + a5 * ydd
    rhs_p = pf + pm * hM_p + _small_mv(pc, hC_p)
    c_p0 = a0
    d1 = v * v * zs2 + (hM_p[0] - _dot(n, hM_s)) + _dot(vn1, hC_s)
    x1_p = _small_mv(inv_p, gp)
    x0_p = _small_mv(inv_p, rhs_p)
    cx1 = _dot(c_s, x1_s) + c_p0 * x1_p[0]
    settled = False
    lam = 0.0
    Q_s = x1_s
    for _ in range(ipar[0]):
        cnt[_ITER] += 1
        rhs = rhs_s.copy()
        _slack_preload(rhs, slack, kslack, e0, B)
        x0_s = np.empty(m)
        for i in range(m):
            x0_s[i] = rhs[i] * inv_s[i]
        cx0 = _dot(c_s, x0_s) + c_p0 * x0_p[0]
        Q_s = np.empty(m)
        if np.any(slack):
            # Woodbury: x_j -> x_j - Z u_j, u_j = S^-1 W^T x_j
            Z, Wt, S, S_inv = _slack_system(
                slack, h == dt, inv_s, B, kslack, ckey, cn, Zc, Wtc, Sc, Sinvc
            )
            u0 = np.dot(S_inv, np.dot(Wt, x0_s))
            u1 = np.dot(S_inv, np.dot(Wt, x1_s))
            cZ = np.dot(Z, c_s)
            lam = (d1 - (cx0 - np.dot(cZ, u0))) / (cx1 - np.dot(cZ, u1))
            corr = np.dot(Z.T, u0 + lam * u1)
            for i in range(m):
                Q_s[i] = x0_s[i] + lam * x1_s[i] - corr[i]
        else:
            lam = (d1 - cx0) / cx1
            for i in range(m):
                Q_s[i] = x0_s[i] + lam * x1_s[i]
        new_slack = _dropper_slack(Q_s, B, e0)
        if np.array_equal(new_slack, slack):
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
    drift = _project(n, n1, zs, zs1, v, par[_SHARE], pm[0], invM, Q_s, Qd_s, Q_p, Qd_p)
    fst[_DRIFT] = max(fst[_DRIFT], drift)
    return (t1, lam, True, Q_s, Qd_s, Qdd_s, Q_p, Qd_p, Qdd_p, slack)


@numba.njit(cache=True)
def _step_free(st, h, M, W, par, ipar):
    """One Newmark step in free flight (NewmarkSolver._step, general path with compatibility
    contact out of contact): structure and pantograph apart, slack droppers by Woodbury."""
    t, _, _, s, sd, sdd, y, yd, ydd, slack = st
    dM, dC, dK, pm = M[_DM], M[_DC], M[_DK], M[_PM]
    pc, pk, pf, B = M[_PC], M[_PK], M[_PF], M[_B]
    e0, kslack, inv_reg, invp_reg = M[_E0], M[_KSLACK], M[_INV_REG], M[_INVP_REG]
    cnt, fst, wkey, wval, w, err, ckey, cn, Zc, Wtc, Sc, Sinvc = W
    dt, gamma = par[_DT], par[_GAMMA]
    t1 = t + h
    h = _step_length(h, dt)
    a0, a1, a2, a3, a4, a5 = _coefficients(h, par[_BETA], gamma)
    inv_s, inv_p = _regular_or(h, dt, inv_reg, invp_reg, dM, dC, dK, pm, pc, pk, a0, a1)
    m = s.shape[0]
    base = np.empty(m)
    for i in range(m):
        hM = a0 * s[i] + a2 * sd[i] + a3 * sdd[i]
        hC = a1 * s[i] + a4 * sd[i] + a5 * sdd[i]
        base[i] = dM[i] * hM + dC[i] * hC
    hM_p, hC_p = a0 * y + a2 * yd + a3 * ydd, a1 * y + a4 * yd + a5 * ydd
    rhs_p = pf + pm * hM_p + _small_mv(pc, hC_p)
    # the pantograph alone: its solution does not depend on the slack set
    Q_p = _small_mv(inv_p, rhs_p)
    Qdd_p = a0 * (Q_p - y) - a2 * yd - a3 * ydd
    Qd_p = yd + h * ((1.0 - gamma) * ydd + gamma * Qdd_p)
    settled = False
    Q_s = s
    for _ in range(ipar[0]):
        cnt[_ITER] += 1
        R = np.zeros(m)
        _slack_preload(R, slack, kslack, e0, B)
        Q_s = np.empty(m)
        for i in range(m):
            Q_s[i] = (R[i] + base[i]) * inv_s[i]
        if np.any(slack):
            Z, Wt, S, S_inv = _slack_system(
                slack, h == dt, inv_s, B, kslack, ckey, cn, Zc, Wtc, Sc, Sinvc
            )
            corr = np.dot(Z.T, np.linalg.solve(S, np.dot(Wt, Q_s)))
            for i in range(m):
                Q_s[i] -= corr[i]
        new_slack = _dropper_slack(Q_s, B, e0)
        if np.array_equal(new_slack, slack):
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
    return (t1, 0.0, False, Q_s, Qd_s, Qdd_s, Q_p, Qd_p, Qdd_p, slack)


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


# -- events ---------------------------------------------------------------------------------
@numba.njit(cache=True)
def _release(st, element, M, W, par):
    """Contact lost: the head flies free from here (Solver.release)."""
    W[0][_LOSSES] += 1
    t, _, _, s, sd, sdd, y, yd, ydd, slack = st
    return _acc_free((t, 0.0, False, s, sd, sdd, y, yd, ydd, slack), M)


@numba.njit(cache=True)
def _impact(st, element, M, W, par):
    """Contact regained: inelastic impact of head on wire, then in contact (Solver.impact)."""
    cnt, fst, wkey, wval, w = W[0], W[1], W[2], W[3], W[4]
    cnt[_REGAINS] += 1
    t, force, _, s, sd, sdd, y, yd, ydd, slack = st
    invM, pm = M[_INVM], M[_PM]
    node_x, wire_rows, wire_static = M[_NODE_X], M[_WIRE_ROWS], M[_WIRE_STATIC]
    v, share = par[_V], par[_SHARE]
    _wire_at(par[_X0] + v * t, element, node_x, wire_rows, wire_static, wkey, wval, w)
    n, n1 = w[0], w[1]
    zd = v * wval[1] + v * _dot(n1, s) + _dot(n, sd)
    Minv_n = n * invM
    P = max(yd[0] - zd, 0.0) / (share / pm[0] + _dot(n, Minv_n))
    fst[_IMPULSE] += P
    sd_new = sd + Minv_n * P
    yd_new = yd.copy()
    yd_new[0] -= share * P / pm[0]
    return _acc_contact((t, force, True, s, sd_new, sdd, y, yd_new, ydd, slack), element, M, W, par)


@numba.njit(cache=True)
def _gap(st, element, M, W, par):
    """Head height minus wire height under it [m] (Solver.gap)."""
    wkey, wval, w = W[2], W[3], W[4]
    node_x, wire_rows, wire_static = M[_NODE_X], M[_WIRE_ROWS], M[_WIRE_STATIC]
    _wire_at(par[_X0] + par[_V] * st[0], element, node_x, wire_rows, wire_static, wkey, wval, w)
    return st[6][0] - (wval[0] + _dot(w[0], st[3]))


# -- the loop ----------------------------------------------------------------------------------
@numba.njit(cache=True)
def _advance_to(st, t_end, element, M, W, par, ipar):
    """Advance to t_end on one element, contact events located inside (Solver._advance_to)."""
    err = W[5]
    dt = par[_DT]
    tiny = 1e-9 * dt
    for _ in range(ipar[1]):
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
                st = _step(st, theta * rest, True, element, M, W, par, ipar)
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
                    st = _step(st, theta * rest, False, element, M, W, par, ipar)
                    if err[0] != OK:
                        return st
                st = _impact(st, element, M, W, par)
                continue
        return new
    W[0][_CHATTER] += 1
    return _step(st, t_end - st[0], st[2], element, M, W, par, ipar)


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
def run_chunk(st, k0, k1, n_steps, M, W, par, ipar, rec_t, rec_f, rec_y, rec_c, rec_u):
    """Steps k0..k1-1 (1-based, as Solver.run) with the run's checks; step k recorded at k.

    Returns the state and the number of the last step taken (k0 - 1: none); a run that has
    reached its end returns ``n_steps + 1``; an error leaves its code in W[5].
    """
    cnt, fst, err = W[0], W[1], W[5]
    dt, t_end = par[_DT], par[_TEND]
    support_rows = M[_SUPPORT_ROWS]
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
        rec_u[k] = np.dot(support_rows, st[3])
    return st, k1 - 1


# -- the solver --------------------------------------------------------------------------------
def diagonal(A) -> np.ndarray | None:
    """The diagonal of a dense square matrix that is exactly diagonal, else None."""
    if not isinstance(A, np.ndarray) or A.ndim != 2 or A.shape[0] != A.shape[1]:
        return None
    d = np.diag(A).copy()
    return d if np.count_nonzero(A) == np.count_nonzero(d) else None


def supported(structure, contact, lagrange: bool) -> bool:
    """Whether the compiled loop applies: a modal structure with exactly diagonal M, C, K and
    compatibility contact by a Lagrange multiplier."""
    from ..contact.compatibility import CompatibilityContact

    if structure.kind != "modal" or not isinstance(contact, CompatibilityContact):
        return False
    if not lagrange:
        return False
    return all(diagonal(A) is not None for A in (structure.M, structure.C, structure.K))


class FastModalNewmarkSolver(NewmarkSolver):
    """:class:`NewmarkSolver` on a diagonal modal structure with its time loop compiled.

    ``run`` (with an observer) is the Python loop, unchanged; :meth:`run_recorded` runs the
    compiled loop and returns what :func:`pantodyn.simulation.simulate` records.
    """

    name = "newmark-compiled"
    #: steps per call of the compiled kernel: between calls progress is reported and Ctrl-C
    #: is seen
    chunk = 500

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if not supported(self.structure, self.law, self.lagrange):
            raise ValueError("the compiled modal loop needs diagonal M, C, K and Lagrange contact")
        self.impulse_total = 0.0

    def _model(self):
        """The constant arrays the kernels read (see the tuple's unpacking in them)."""
        st, pan = self.structure, self.pan
        f = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
        dM, dC, dK = (diagonal(A) for A in (st.M, st.C, st.K))
        a0, a1, *_ = self._coefficients(self.dt)
        m = st.n
        # contact-wire displacement and slope basis rows per node (zero where not free)
        mesh = st.cat.mesh
        n_nodes = len(mesh.x)
        base = DOF_PER_NODE * np.arange(n_nodes) + WIRE_OFFSET["contact_wire"]
        dofs = np.stack([base, base + 1], axis=1)  # (n_nodes, 2)
        idx = st._free_index[dofs]
        wire_rows = np.zeros((n_nodes, 2, m))
        ok = idx >= 0
        wire_rows[ok] = st.basis[idx[ok]]
        wire_static = f(st.cat.static.u[dofs])
        g_p = self._head_share()
        A_p = pan.stiffness + a0 * np.diag(pan.mass) + a1 * pan.damping
        return (
            f(dM),
            f(dC),
            f(dK),
            f(1.0 / dM),
            f(pan.mass),
            f(pan.damping),
            f(pan.stiffness),
            f(pan.force),
            f(np.linalg.inv(np.diag(pan.mass))),
            f(g_p),
            f(mesh.x),
            wire_rows,
            wire_static,
            f(self._B),
            f(self._static_elongation),
            f(self._slack_stiffness),
            f(st.support_rows),
            f(1.0 / np.diag(st.K + a0 * st.M + a1 * st.C)),
            f(np.linalg.inv(A_p)),
        )

    def _work(self, m: int, n_d: int):
        return (
            np.zeros(len(COUNTER_NAMES), dtype=np.int64),  # counters
            np.zeros(3),  # max error, max drift, impulse
            np.zeros(3),  # wire cache key (x, element, valid)
            np.zeros(3),  # zs, zs1, zs2
            np.zeros((3, m)),  # n, n1, n2
            np.zeros(3),  # error code, t, y0
            np.zeros(n_d, dtype=np.bool_),  # slack system cache: its set
            np.full(1, -1, dtype=np.int64),  # its size (-1: empty)
            np.zeros((n_d, m)),
            np.zeros((n_d, m)),
            np.zeros(n_d * n_d),
            np.zeros(n_d * n_d),
        )

    def run_recorded(self, n_rec: int, progress=None):
        """Integrate from start_x to end_x in the compiled loop.

        Parameters
        ----------
        n_rec : int — length of the record (steps + 1: the initial state first)
        progress : callable(done, total), optional — called after every chunk of steps

        Returns
        -------
        t (n_rec,) [s], force (n_rec,) [N], y (n_rec, n_p) [m], in_contact (n_rec,) bool,
        support uplift (n_rec, n_supports) [m], and the number of recorded states.
        """
        state = self.initial_state()
        n_steps = int(np.ceil(self.t_end / self.dt - 1e-9))
        M = self._model()
        W = self._work(self.structure.n, self._B.shape[0])
        par = np.array(
            [self.v, self.dt, self.x_start, self.t_end, self.beta, self.gamma, self.law.head_share]
        )
        ipar = np.array([self.max_dropper_iterations, self.max_events_per_step], dtype=np.int64)
        rec_t, rec_f = np.zeros(n_rec), np.zeros(n_rec)
        rec_y = np.zeros((n_rec, self.pan.n))
        rec_c = np.zeros(n_rec, dtype=bool)
        rec_u = np.zeros((n_rec, self.structure.support_rows.shape[0]))
        rec_t[0], rec_f[0], rec_y[0], rec_c[0] = state.t, state.force, state.y, state.in_contact
        rec_u[0] = np.asarray(self.structure.support_rows) @ state.s
        st = (
            float(state.t),
            float(state.force),
            bool(state.in_contact),
            *(np.ascontiguousarray(a, dtype=float) for a in (state.s, state.sd, state.sdd)),
            *(np.ascontiguousarray(a, dtype=float) for a in (state.y, state.yd, state.ydd)),
            np.ascontiguousarray(state.slack, dtype=np.bool_),
        )
        last = 0
        k = 1
        while k <= n_steps:
            k1 = min(k + self.chunk, n_steps + 1)
            st, last = run_chunk(
                st, k, k1, n_steps, M, W, par, ipar, rec_t, rec_f, rec_y, rec_c, rec_u
            )
            self._collect(W)
            self._raise(W)
            if last > n_steps:  # the run ended early (h <= 1e-12)
                break
            k = k1
            if progress is not None:
                progress(last, n_steps)
        self.final_state = self._state(st)
        count = min(self.counters["steps"] + 1, n_rec)
        return rec_t, rec_f, rec_y, rec_c, rec_u, count

    @staticmethod
    def _state(st) -> State:
        t, force, contact, s, sd, sdd, y, yd, ydd, slack = st
        return State(
            t=t,
            s=s,
            sd=sd,
            sdd=sdd,
            y=y,
            yd=yd,
            ydd=ydd,
            force=force,
            in_contact=contact,
            slack=slack,
        )

    def _collect(self, W) -> None:
        cnt, fst = W[0], W[1]
        for i, name in enumerate(COUNTER_NAMES):
            self.counters[name] = int(cnt[i])
        self.max_constraint_error = float(fst[_ERR])
        self.max_constraint_drift = float(fst[_DRIFT])
        self.impulse_total = float(fst[_IMPULSE])

    def _raise(self, W) -> None:
        code, t, y0 = W[5]
        if code == BLOWUP_SOLVE:
            raise SimulationError(f"numerical blow-up at t = {t:.4f} s: non-finite solution")
        if code == BLOWUP_STATE:
            raise SimulationError(
                f"numerical blow-up at t = {t:.4f} s (x = "
                f"{self.x_start + self.v * t:.2f} m): non-finite state; "
                "reduce simulation.time_step"
            )
        if code == RUNAWAY:
            raise SimulationError(
                f"runaway at t = {t:.4f} s: pantograph head {y0:.2f} m from its "
                "working height; the run is unstable (reduce simulation.time_step)"
            )
