r"""The Newmark (and HHT-alpha) time loop compiled with numba (the fast path of
``modal-newmark`` and ``direct-newmark``).

For compatibility contact by a Lagrange multiplier and Newmark's scheme, the Python loop of
:class:`~.newmark.NewmarkSolver` (with :class:`~.base.Solver`'s ``run`` / ``advance`` /
``_advance_to``) spends much of its time in the interpreter: some forty numpy calls per step
and the orchestration around them. The kernels below are the same algorithm, operation by
operation, written for numba, on either structure:

- a mass-normalised modal one (M, C, K exactly diagonal; dense dropper and support rows, the
  contact wire read through the basis rows), ~1000-2300 coordinates;
- the FE one (M, C, K sparse, symmetric, banded in the node-by-node DOF order: a band of
  5-6), ~4500 DOFs on the EN 50318 line.

The structure's linear algebra is written once for both: M, C, K in LAPACK's upper band form
(a modal matrix is a band of width 0) with the band product :func:`_band_mv`, the banded
Cholesky factorisation :func:`banded_cholesky` and solve :func:`banded_solve` (for a band of
0 the elementwise product with the inverse diagonal, to the last bit what the modal loop
always did); the dropper and support rows dense (modal, one BLAS product) or CSR (FE); the
contact-wire readers n, n1, n2 as dense vectors (FE: zero outside the element's free DOFs),
with A^-1 n combined from cached unit-vector solutions on the FE structure
(:func:`_local_solve`, ``_BlockSolve.local``).

- :func:`_wire_at` — the contact wire under the head (Hermite functions of the element, on
  its contact-wire basis rows or free DOFs, plus the static height, slope and curvature);
- :func:`_step_contact` — ``NewmarkSolver._step_lagrange``: the multiplier, the slack-dropper
  active set with the Woodbury update, the projection (:func:`_project`);
- :func:`_step_free` — ``NewmarkSolver._step`` in free flight (structure and pantograph
  uncoupled, the slack droppers by Woodbury);
- :func:`_acc_contact`, :func:`_acc_free` — the consistent accelerations;
- :func:`_release`, :func:`_impact` — the contact events;
- :func:`_advance_to`, :func:`_advance` — a step cut at the mesh nodes, events located by
  linear interpolation of the force (loss) or of the gap (regain);
- :func:`run_chunk` — ``Solver.run`` for a range of steps, with its checks and the record.

The factorisation of the regular step (h == dt, as ``_step_length`` decides) is made once;
the pieces that node crossings and events cut factorise afresh (``NewmarkSolver._base``).

HHT-alpha (``integrator = "hht-alpha"``) is the same loop with the Python solver's changes to
a step (:func:`_step_contact`, :func:`_step_free`): beta and gamma from alpha, the matrix
K + a1 C + a0/(1+alpha) M, alpha/(1+alpha) r_n of the step's start state on the right
(:func:`_hht_forces`) and, in contact, the constraint imposed at t_{n+1+alpha}. The
consistent accelerations and the events are Newmark's; with Newmark's integrator the HHT
branches are not taken, so its operations are exactly those of before.

A state is a tuple ``(t, force, in_contact, s, sd, sdd, y, yd, ydd, slack)`` of fresh arrays,
as the Python ``State``. Counters, the largest constraint error and drift and the impulse sum
live in small work arrays; an error (non-finite solution, runaway head) is returned as a
code, and :class:`FastNewmarkSolver` raises the Python path's ``SimulationError`` with the
same message. The results equal the Python path's to round-off (the same operations; sums and
products in another order: vectorised reductions, band against CSR products, loops against
LAPACK's substitutions).
"""

from __future__ import annotations

import numba
import numpy as np
import scipy.sparse as sp

from ..fem.assembly import DOF_PER_NODE, WIRE_OFFSET
from .base import SimulationError, State
from .newmark import NewmarkSolver, _common_band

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
#: floats: max constraint error [m], max constraint drift [m], impulse total [N s], force
#: integral [N s] (Solver.force_integral)
_ERR, _DRIFT, _IMPULSE, _FINT = range(4)
#: error codes (err[0]); err[1] the time, err[2] the head's displacement
OK, BLOWUP_SOLVE, BLOWUP_STATE, RUNAWAY = 0, 1, 2, 3

# the model tuple (FastModalNewmarkSolver._model), in this order
(
    _ABM,
    _ABC,
    _ABK,
    _FAC_M,
    _PM,
    _PC,
    _PK,
    _PF,
    _INVMP,
    _GP,
    _NODE_X,
    _WIRE_ROWS,
    _WIRE_IDX,
    _WIRE_STATIC,
    _B,
    _BP,
    _BJ,
    _BV,
    _E0,
    _KSLACK,
    _SUPPORT_ROWS,
    _SP,
    _SJ,
    _SV,
    _FAC_REG,
    _INVP_REG,
) = range(26)

#: FE: unit-vector solutions kept per factorisation (an element's four DOFs and the next's)
_UNIT_SLOTS = 8

# params (float64): v, dt, x_start, t_end, beta, gamma, head share, and HHT-alpha's weights
# 1/(1+alpha) (the inertia's) and alpha/(1+alpha) (r_n's): 1 and 0 for Newmark
_V, _DT, _X0, _TEND, _BETA, _GAMMA, _SHARE, _KAP, _WGT = range(9)
# int params: max dropper iterations, max events per step, HHT-alpha (1) or Newmark (0)
_MAXITER, _MAXEVENTS, _HHT = range(3)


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


# -- the structure's linear algebra: diagonal (modal) or sparse banded (FE) -----------------
@numba.njit(cache=True)
def _csr_mv(indptr, indices, data, x):
    """A @ x for A in CSR form."""
    n = indptr.shape[0] - 1
    out = np.empty(n)
    for i in range(n):
        acc = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            acc += data[k] * x[indices[k]]
        out[i] = acc
    return out


@numba.njit(cache=True)
def _band_mv(ab, x):
    """A @ x for a symmetric A in upper band form ``ab`` (u + 1, n) (:func:`banded_cholesky`),
    diagonal by diagonal: 2u + 1 vectorised passes, each a fixed-length loop (the zeros
    inside the FE band cost less than a CSR loop's branches). For u = 0 (a diagonal modal
    matrix) it is the elementwise product, to the last bit."""
    u = ab.shape[0] - 1
    n = ab.shape[1]
    d0 = ab[u]
    y = np.empty(n)
    for j in range(n):
        y[j] = d0[j] * x[j]
    for d in range(1, u + 1):
        # the d-th super- and subdiagonal: a[j] = A[j, j + d] = A[j + d, j]; on views, the
        # loops vectorise (no index arithmetic inside)
        a = ab[u - d][d:]
        m = n - d
        x_lo, x_hi, y_lo, y_hi = x[:m], x[d:], y[:m], y[d:]
        for j in range(m):
            y_hi[j] += a[j] * x_lo[j]
        for j in range(m):
            y_lo[j] += a[j] * x_hi[j]
    return y


@numba.njit(cache=True)
def _mv_M(M, x):
    return _band_mv(M[_ABM], x)


@numba.njit(cache=True)
def _mv_C(M, x):
    return _band_mv(M[_ABC], x)


@numba.njit(cache=True)
def _mv_K(M, x):
    return _band_mv(M[_ABK], x)


@numba.njit(cache=True)
def _rows_times(dense, indptr, indices, data, x):
    """A @ x for a row operator given dense (modal: ``dense`` (k, m), one BLAS call; no CSR
    form, ``indptr`` empty) or in CSR form (FE)."""
    if indptr.shape[0] == 0:
        return np.dot(dense, x)
    return _csr_mv(indptr, indices, data, x)


@numba.njit(cache=True)
def banded_cholesky(ab):
    """Cholesky factor of a symmetric positive definite matrix given in LAPACK's upper band
    form (LAPACK's pbtrf, unblocked: the band is a few DOFs wide).

    Parameters
    ----------
    ab : (u + 1, n) — ``ab[u + i - j, j] = A[i, j]`` for ``max(0, j - u) <= i <= j``

    Returns
    -------
    fac : (n, u + 2) — A = U^T U with U's column j in row j, ``fac[j, u + i - j] = U[i, j]``
        (``scipy.linalg.cholesky_banded(ab, lower=False)`` transposed: a column of U, which
        both substitutions read, is contiguous), and ``fac[j, u + 1] = 1 / U[j, j]``. For
        u = 0 (a diagonal matrix) ``fac[:, 1]`` is 1 / A itself, so that the solve is the
        elementwise product the modal path always did. A non-positive pivot gives NaN (the
        solution is then non-finite, which the loop reports).
    """
    u = ab.shape[0] - 1
    n = ab.shape[1]
    fac = np.zeros((n, u + 2))
    if u == 0:
        for j in range(n):
            fac[j, 0] = np.sqrt(ab[0, j]) if ab[0, j] > 0.0 else np.nan
            fac[j, 1] = 1.0 / ab[0, j]
        return fac
    for j in range(n):
        k0 = max(0, j - u)
        for i in range(k0, j + 1):
            acc = ab[u + i - j, j]
            for k in range(max(k0, i - u), i):
                acc -= fac[i, u + k - i] * fac[j, u + k - j]
            if i < j:
                fac[j, u + i - j] = acc * fac[i, u + 1]
            else:
                d = np.sqrt(acc) if acc > 0.0 else np.nan
                fac[j, u] = d
                fac[j, u + 1] = 1.0 / d
    return fac


@numba.njit(cache=True)
def banded_solve(fac, b):
    """A^-1 b with A's factor from :func:`banded_cholesky` (LAPACK's pbtrs): U^T z = b
    forward, U x = z backward, both reading U by columns; past the first u rows every row
    has u band entries (fixed-length inner loops on contiguous slices: twice as fast)."""
    u = fac.shape[1] - 2
    n = fac.shape[0]
    x = np.empty(n)
    if u == 0:
        for j in range(n):
            x[j] = b[j] * fac[j, 1]
        return x
    top = min(u, n)
    for j in range(top):
        acc = b[j]
        for k in range(j):
            acc -= fac[j, u + k - j] * x[k]
        x[j] = acc * fac[j, u + 1]
    for j in range(top, n):
        f = fac[j]
        xs = x[j - u : j]
        acc = b[j]
        for k in range(u):
            acc -= f[k] * xs[k]
        x[j] = acc * f[u + 1]
    for j in range(n - 1, top - 1, -1):
        f = fac[j]
        xj = x[j] * f[u + 1]
        x[j] = xj
        xs = x[j - u : j]
        for k in range(u):
            xs[k] -= f[k] * xj
    for j in range(top - 1, -1, -1):
        xj = x[j] * fac[j, u + 1]
        x[j] = xj
        for k in range(j):
            x[k] -= fac[j, u + k - j] * xj
    return x


@numba.njit(cache=True)
def _local_solve(fac, which, wk, W):
    """A^-1 n for a contact-wire reader n (a row of ``w`` from :func:`_wire_at`).

    Modal: n is dense, the solve elementwise. FE: n is nonzero only at the element's free
    DOFs (``W[12]``), and A^-1 n is combined from the unit-vector solutions A^-1 e_r, kept
    for the last few DOFs (the head runs forward: a new element brings two new DOFs) as
    ``_BlockSolve.local`` does; ``which`` names the factorisation (0: the regular step's,
    1: the mass matrix'), which must stay the same for the cache's lifetime.
    """
    if fac.shape[1] == 2:
        return banded_solve(fac, wk)
    rows, ukey, ucol, unext = W[12], W[13], W[14], W[15]
    m = wk.shape[0]
    slots = ukey.shape[1]
    out = np.zeros(m)
    for j in range(4):
        r = rows[j]
        if r < 0:
            continue
        slot = -1
        for q in range(slots):
            if ukey[which, q] == r:
                slot = q
                break
        if slot < 0:
            slot = unext[which]
            unext[which] = (slot + 1) % slots
            e = np.zeros(m)
            e[r] = 1.0
            ucol[which, slot] = banded_solve(fac, e)
            ukey[which, slot] = r
        c = wk[r]
        col = ucol[which, slot]
        for i in range(m):
            out[i] += c * col[i]
    return out


@numba.njit(cache=True)
def _wire_at(x, element, M, W):
    """The contact wire at x on ``element`` (< 0: the element containing x, the right one at
    a node), as Structure.wire_point: fills ``w`` (3, m) with n, n1, n2 (dense: modal, the
    Hermite functions times the element's contact-wire basis rows; FE, the Hermite functions
    at the element's free DOFs, zero elsewhere) and ``wval`` with zs, zs1, zs2. The last
    (x, element) is kept in ``wkey``: read again, nothing is recomputed."""
    node_x, wire_rows, wire_idx = M[_NODE_X], M[_WIRE_ROWS], M[_WIRE_IDX]
    wire_static = M[_WIRE_STATIC]
    wkey, wval, w, wprev = W[2], W[3], W[4], W[12]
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
    if wire_rows.shape[0] > 0:
        # the element's DOFs (w_e, w'_e, w_e+1, w'_e+1): basis rows of nodes e and e + 1
        r0, r1 = wire_rows[e, 0], wire_rows[e, 1]
        r2, r3 = wire_rows[e + 1, 0], wire_rows[e + 1, 1]
        for k in range(3):
            s0, s1, s2, s3 = S[k, 0], S[k, 1], S[k, 2], S[k, 3]
            wk = w[k]
            for j in range(wk.shape[0]):
                wk[j] = s0 * r0[j] + s1 * r1[j] + s2 * r2[j] + s3 * r3[j]
    else:
        # the element's free DOFs only: clear the last element's, set this one's
        for j in range(4):
            r = wprev[j]
            if r >= 0:
                w[0, r] = w[1, r] = w[2, r] = 0.0
        for j in range(4):
            r = wire_idx[e + j // 2, j % 2]
            wprev[j] = r
            if r >= 0:
                for k in range(3):
                    w[k, r] = S[k, j]
    u = (wire_static[e, 0], wire_static[e, 1], wire_static[e + 1, 0], wire_static[e + 1, 1])
    for k in range(3):
        wval[k] = S[k, 0] * u[0] + S[k, 1] * u[1] + S[k, 2] * u[2] + S[k, 3] * u[3]
    wkey[0], wkey[1], wkey[2] = x, e, 1.0


@numba.njit(cache=True)
def _regular_or(h, dt, M, a0, a1):
    """The factorised base K + a0 M + a1 C and the pantograph block's inverse: kept for the
    regular step, made afresh for the pieces (NewmarkSolver._base)."""
    if h == dt:
        return M[_FAC_REG], M[_INVP_REG]
    pm, pc, pk = M[_PM], M[_PC], M[_PK]
    fac = banded_cholesky(M[_ABK] + a0 * M[_ABM] + a1 * M[_ABC])
    A_p = pk + a0 * np.diag(pm) + a1 * pc
    return fac, np.ascontiguousarray(np.linalg.inv(A_p))


@numba.njit(cache=True)
def _slack_system(slack, regular, fac, B, kslack, cache_key, cache_n, Zc, Wtc, Sc, Sinvc):
    """The Woodbury pieces of the slack droppers (_BlockSolve.slack_system), one row per
    dropper: Z (k, m) = A^-1 B_i, Wt (k, m) = k_i B_i, S = I + Wt Z^T and its inverse.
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
        Z[j] = banded_solve(fac, B[i])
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
def _dropper_slack(s, M):
    """Dropper i slack: static elongation + (B s)_i < 0 (Solver.dropper_slack); modal, one
    BLAS product (n_droppers, m) by m, the largest single cost of a step; FE, sparse."""
    return (M[_E0] + _rows_times(M[_B], M[_BP], M[_BJ], M[_BV], s)) < 0.0


@numba.njit(cache=True)
def _slack_preload(rhs, slack, kslack, e0, B):
    """rhs less the slack droppers' preload change sum_i k_i e_i B_i, in place."""
    for i in np.flatnonzero(slack):
        c = kslack[i] * e0[i]
        Bi = B[i]
        for j in range(rhs.shape[0]):
            rhs[j] -= c * Bi[j]


@numba.njit(cache=True)
def _project(n, n1, zs, zs1, v, share, m0, fac_M, W, s, sd, y, yd):
    """Position and velocity back on the constraint along M^-1 Gc, in place; returns the
    drift removed [m] (NewmarkSolver._project)."""
    head = share / m0
    m = s.shape[0]
    Minv_n = _local_solve(fac_M, 1, n, W)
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
    fac_M, pc = M[_FAC_M], M[_PC]
    pk, pf, invMp, gp = M[_PK], M[_PF], M[_INVMP], M[_GP]
    B, e0, kslack = M[_B], M[_E0], M[_KSLACK]
    wval, w = W[3], W[4]
    v = par[_V]
    _wire_at(par[_X0] + v * t, element, M, W)
    n, n1, n2 = w[0], w[1], w[2]
    zs2 = wval[2]
    m = s.shape[0]
    Csd, Ks = _mv_C(M, sd), _mv_K(M, s)
    rhs_s = np.empty(m)
    for i in range(m):
        rhs_s[i] = -Csd[i] - Ks[i]
    _slack_preload(rhs_s, slack, kslack, e0, B)
    for i in np.flatnonzero(slack):
        c = kslack[i] * _dot(B[i], s)
        Bi = B[i]
        for j in range(m):
            rhs_s[j] -= c * Bi[j]
    rhs_p = pf - _small_mv(pc, yd) - _small_mv(pk, y)
    x0_s, x1_s = banded_solve(fac_M, rhs_s), _local_solve(fac_M, 1, n, W)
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
    the slack droppers' stiffness change on the right-hand side, the mass matrix)."""
    t, _, _, s, sd, sdd, y, yd, ydd, slack = st
    fac_M, pc = M[_FAC_M], M[_PC]
    pk, pf, invMp, B = M[_PK], M[_PF], M[_INVMP], M[_B]
    e0, kslack = M[_E0], M[_KSLACK]
    m = s.shape[0]
    rhs_s = np.zeros(m)
    _slack_preload(rhs_s, slack, kslack, e0, B)
    Csd, Ks = _mv_C(M, sd), _mv_K(M, s)
    for i in range(m):
        rhs_s[i] = rhs_s[i] - Csd[i] - Ks[i]
    for i in np.flatnonzero(slack):
        c = _dot(kslack[i] * B[i], s)
        if c != 0.0:
            Bi = B[i]
            for j in range(m):
                rhs_s[j] -= c * Bi[j]
    rhs_p = pf - _small_mv(pc, yd) - _small_mv(pk, y)
    sdd_new = banded_solve(fac_M, rhs_s)
    return (t, 0.0, False, s, sd, sdd_new, y, yd, _small_mv(invMp, rhs_p), slack)


@numba.njit(cache=True)
def _hht_forces(st, n0, M, par):
    """HHT's previous-step forces at the state ``st`` (NewmarkSolver._hht_forces): r_s =
    K s + sum_slack k_i (B_i s + e_i) B_i^T - n0 F (less the structure's C s', which the
    caller folds into its C product), r_p = C_p y' + K_p y - f_p + (1 - c) F e_0; n0 the
    contact wire's reader at the state (read only when F != 0)."""
    _, force, _, s, _, _, y, yd, _, slack = st
    B, e0, kslack = M[_B], M[_E0], M[_KSLACK]
    m = s.shape[0]
    r_s = _mv_K(M, s)
    for i in np.flatnonzero(slack):
        c = kslack[i] * (_dot(B[i], s) + e0[i])
        Bi = B[i]
        for j in range(m):
            r_s[j] += c * Bi[j]
    if force != 0.0:
        for j in range(m):
            r_s[j] -= force * n0[j]
    r_p = _small_mv(M[_PC], yd) + _small_mv(M[_PK], y) - M[_PF]
    r_p[0] += par[_SHARE] * force
    return r_s, r_p


@numba.njit(cache=True)
def _step_contact(st, h, element, M, W, par, ipar):
    """One Newmark step in contact (NewmarkSolver._step_lagrange): the multiplier, the
    slack-dropper active set (Woodbury), the projection.

    HHT-alpha (``ipar[_HHT]``): the step's matrix K + a1 C + a0/(1+alpha) M, the inertia
    divided by 1 + alpha, alpha/(1+alpha) r_n added to the load (:func:`_hht_forces`, at
    ``st`` with its contact force and slack set), and the constraint imposed at
    t_{n+1+alpha}: its time-dependent terms weighted like the forces, those of the start
    read on this piece's element (NewmarkSolver._step_lagrange's docstring)."""
    t, _, _, s, sd, sdd, y, yd, ydd, slack = st
    fac_M, pm, pc, pf = M[_FAC_M], M[_PM], M[_PC], M[_PF]
    gp, B, e0, kslack = M[_GP], M[_B], M[_E0], M[_KSLACK]
    cnt, fst, wkey, wval, w, err, ckey, cn, Zc, Wtc, Sc, Sinvc = W[:12]
    v, dt = par[_V], par[_DT]
    hht = ipar[_HHT] != 0
    kap, wgt = par[_KAP], par[_WGT]
    t1 = t + h
    h = _step_length(h, dt)
    a0, a1, a2, a3, a4, a5 = _coefficients(h, par[_BETA], par[_GAMMA])
    m = s.shape[0]
    if hht:
        # the wire at the start (before the end's reading: FE's _local_solve reads the
        # last reading's free DOFs)
        _wire_at(par[_X0] + v * t, element, M, W)
        n0, n10, n20 = w[0].copy(), w[1].copy(), w[2].copy()
        zs2_0 = wval[2]
    else:
        n0 = n10 = n20 = w[0]
        zs2_0 = 0.0
    _wire_at(par[_X0] + v * t1, element, M, W)
    n, n1, n2 = w[0], w[1], w[2]
    zs, zs1, zs2 = wval[0], wval[1], wval[2]
    fac, inv_p = _regular_or(h, dt, M, a0 * kap if hht else a0, a1)
    # Newmark: Q'' = a0 Q - hM, Q' = a1 Q - hC; the constraint c.Q = d1; x1 along Gc
    hM_s, hC_s = np.empty(m), np.empty(m)
    c_s, vn1 = np.empty(m), np.empty(m)
    m2v, mvv = -2.0 * v, -v * v
    if hht:
        # (ka_{n+1} - w ka_n).Q'': ka's wire part -n weighted; kv, kp at t_{n+1} (the
        # start's are known: g_n below)
        na = np.empty(m)
        for i in range(m):
            na[i] = n[i] - wgt * n0[i]
        for i in range(m):
            hM_s[i] = a0 * s[i] + a2 * sd[i] + a3 * sdd[i]
            hC_s[i] = a1 * s[i] + a4 * sd[i] + a5 * sdd[i]
            vn1[i] = m2v * n1[i]
            c_s[i] = a0 * -na[i] + a1 * vn1[i] + mvv * n2[i]
        # inertia / (1 + alpha); w (r_n - G_n lambda_n) with the structure's C s'_n folded
        # into the C product
        r_s, r_p = _hht_forces(st, n0, M, par)
        vC = np.empty(m)
        for i in range(m):
            vC[i] = hC_s[i] + wgt * sd[i]
        MhM, ChC = _mv_M(M, hM_s), _mv_C(M, vC)
        rhs_s = np.empty(m)
        for i in range(m):
            rhs_s[i] = kap * MhM[i] + ChC[i] + wgt * r_s[i]
    else:
        na = n
        for i in range(m):
            hM_s[i] = a0 * s[i] + a2 * sd[i] + a3 * sdd[i]
            hC_s[i] = a1 * s[i] + a4 * sd[i] + a5 * sdd[i]
            vn1[i] = m2v * n1[i]
            c_s[i] = a0 * -n[i] + a1 * vn1[i] + mvv * n2[i]
        MhM, ChC = _mv_M(M, hM_s), _mv_C(M, hC_s)
        rhs_s = np.empty(m)
        for i in range(m):
            rhs_s[i] = MhM[i] + ChC[i]
    x1_s = _local_solve(fac, 0, n, W) if h == dt else banded_solve(fac, n)
    hM_p, hC_p = a0 * y + a2 * yd + a3 * ydd, a1 * y + a4 * yd + a5 * ydd
    if hht:
        rhs_p = pf + kap * (pm * hM_p) + _small_mv(pc, hC_p) + wgt * r_p
        c_p0 = a0 * kap
        g_n = m2v * _dot(n10, sd) + mvv * _dot(n20, s) + mvv * zs2_0
        d1 = v * v * zs2 + wgt * g_n + (kap * hM_p[0] - _dot(na, hM_s)) + _dot(vn1, hC_s)
    else:
        rhs_p = pf + pm * hM_p + _small_mv(pc, hC_p)
        c_p0 = a0
        d1 = v * v * zs2 + (hM_p[0] - _dot(n, hM_s)) + _dot(vn1, hC_s)
    x1_p = _small_mv(inv_p, gp)
    x0_p = _small_mv(inv_p, rhs_p)
    cx1 = _dot(c_s, x1_s) + c_p0 * x1_p[0]
    settled = False
    lam = 0.0
    Q_s = x1_s
    for _ in range(ipar[_MAXITER]):
        cnt[_ITER] += 1
        rhs = rhs_s.copy()
        _slack_preload(rhs, slack, kslack, e0, B)
        x0_s = banded_solve(fac, rhs)
        cx0 = _dot(c_s, x0_s) + c_p0 * x0_p[0]
        Q_s = np.empty(m)
        if np.any(slack):
            # Woodbury: x_j -> x_j - Z u_j, u_j = S^-1 W^T x_j
            Z, Wt, S, S_inv = _slack_system(
                slack, h == dt, fac, B, kslack, ckey, cn, Zc, Wtc, Sc, Sinvc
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
        new_slack = _dropper_slack(Q_s, M)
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
    drift = _project(n, n1, zs, zs1, v, par[_SHARE], pm[0], fac_M, W, Q_s, Qd_s, Q_p, Qd_p)
    fst[_DRIFT] = max(fst[_DRIFT], drift)
    return (t1, lam, True, Q_s, Qd_s, Qdd_s, Q_p, Qd_p, Qdd_p, slack)


@numba.njit(cache=True)
def _step_free(st, h, M, W, par, ipar):
    """One Newmark step in free flight (NewmarkSolver._step, general path with compatibility
    contact out of contact): structure and pantograph apart, slack droppers by Woodbury."""
    t, _, _, s, sd, sdd, y, yd, ydd, slack = st
    pm, pc, pf, B = M[_PM], M[_PC], M[_PF], M[_B]
    e0, kslack = M[_E0], M[_KSLACK]
    cnt, fst, wkey, wval, w, err, ckey, cn, Zc, Wtc, Sc, Sinvc = W[:12]
    dt, gamma = par[_DT], par[_GAMMA]
    hht = ipar[_HHT] != 0
    kap, wgt = par[_KAP], par[_WGT]
    t1 = t + h
    h = _step_length(h, dt)
    a0, a1, a2, a3, a4, a5 = _coefficients(h, par[_BETA], gamma)
    fac, inv_p = _regular_or(h, dt, M, a0 * kap if hht else a0, a1)
    m = s.shape[0]
    hM_s, hC_s = np.empty(m), np.empty(m)
    for i in range(m):
        hM_s[i] = a0 * s[i] + a2 * sd[i] + a3 * sdd[i]
        hC_s[i] = a1 * s[i] + a4 * sd[i] + a5 * sdd[i]
    hM_p, hC_p = a0 * y + a2 * yd + a3 * ydd, a1 * y + a4 * yd + a5 * ydd
    base = np.empty(m)
    if hht:
        # HHT-alpha (NewmarkSolver._step): inertia / (1 + alpha), w r_n added (a free
        # state's contact force is 0: no wire term), the structure's C s'_n in the C product
        r_s, r_p = _hht_forces(st, sd, M, par)
        vC = np.empty(m)
        for i in range(m):
            vC[i] = hC_s[i] + wgt * sd[i]
        MhM, ChC = _mv_M(M, hM_s), _mv_C(M, vC)
        for i in range(m):
            base[i] = kap * MhM[i] + (ChC[i] + wgt * r_s[i])
        rhs_p = pf + kap * (pm * hM_p) + (_small_mv(pc, hC_p) + wgt * r_p)
    else:
        MhM, ChC = _mv_M(M, hM_s), _mv_C(M, hC_s)
        for i in range(m):
            base[i] = MhM[i] + ChC[i]
        rhs_p = pf + pm * hM_p + _small_mv(pc, hC_p)
    # the pantograph alone: its solution does not depend on the slack set
    Q_p = _small_mv(inv_p, rhs_p)
    Qdd_p = a0 * (Q_p - y) - a2 * yd - a3 * ydd
    Qd_p = yd + h * ((1.0 - gamma) * ydd + gamma * Qdd_p)
    settled = False
    Q_s = s
    for _ in range(ipar[_MAXITER]):
        cnt[_ITER] += 1
        R = np.zeros(m)
        _slack_preload(R, slack, kslack, e0, B)
        for i in range(m):
            R[i] += base[i]
        Q_s = banded_solve(fac, R)
        if np.any(slack):
            Z, Wt, S, S_inv = _slack_system(
                slack, h == dt, fac, B, kslack, ckey, cn, Zc, Wtc, Sc, Sinvc
            )
            corr = np.dot(Z.T, np.linalg.solve(S, np.dot(Wt, Q_s)))
            for i in range(m):
                Q_s[i] -= corr[i]
        new_slack = _dropper_slack(Q_s, M)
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


# -- the loop ----------------------------------------------------------------------------------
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


# -- the solver --------------------------------------------------------------------------------
def diagonal(A) -> np.ndarray | None:
    """The diagonal of a dense square matrix that is exactly diagonal, else None."""
    if not isinstance(A, np.ndarray) or A.ndim != 2 or A.shape[0] != A.shape[1]:
        return None
    d = np.diag(A).copy()
    return d if np.count_nonzero(A) == np.count_nonzero(d) else None


def cache_present() -> bool:
    """Whether numba's on-disk cache of these kernels exists (beside this module), i.e. whether
    the first compiled run of this install has happened; without it the first run compiles the
    loop, which takes minutes. A heuristic: numba may also keep its cache elsewhere
    (``NUMBA_CACHE_DIR``, or a user cache when this folder is read-only)."""
    import os
    from pathlib import Path

    folders = [Path(__file__).resolve().parent / "__pycache__"]
    if os.environ.get("NUMBA_CACHE_DIR"):
        folders.append(Path(os.environ["NUMBA_CACHE_DIR"]))
    return any(any(f.rglob("fastmodal.run_chunk*.nbi")) for f in folders if f.is_dir())


def supported(structure, contact, lagrange: bool) -> bool:
    """Whether the compiled loop applies: compatibility contact by a Lagrange multiplier on a
    modal structure with exactly diagonal M, C, K or on the FE structure (sparse, symmetric,
    narrow-banded M, C, K: :func:`~.newmark._common_band`)."""
    from ..contact.compatibility import CompatibilityContact

    if not isinstance(contact, CompatibilityContact) or not lagrange:
        return False
    if structure.kind == "modal":
        return all(diagonal(A) is not None for A in (structure.M, structure.C, structure.K))
    if structure.kind == "fe":
        return _common_band(structure.K, structure.M, structure.C) is not None
    return False


def _csr(A):
    """(indptr, indices, data) of a sparse matrix."""
    A = sp.csr_matrix(A)
    A.sort_indices()
    return (
        np.ascontiguousarray(A.indptr, dtype=np.int64),
        np.ascontiguousarray(A.indices, dtype=np.int64),
        np.ascontiguousarray(A.data, dtype=float),
    )


def _dense_or_csr(A, m: int, dense_rows: bool = False):
    """A row operator (k, m) for :func:`_rows_times`: (dense, indptr, indices, data), dense
    for a modal structure (an empty ``indptr``), CSR for the FE one (the dense array then
    holds its rows, which the kernels read one by one, or nothing)."""
    if sp.issparse(A):
        dense = np.ascontiguousarray(A.toarray()) if dense_rows else np.zeros((A.shape[0], 0))
        return (dense, *_csr(A))
    empty = np.zeros(0, dtype=np.int64)
    return (np.ascontiguousarray(A, dtype=float), empty, empty.copy(), np.zeros(0))


class FastNewmarkSolver(NewmarkSolver):
    """:class:`NewmarkSolver` with its time loop compiled, on a diagonal modal structure
    (``modal-newmark``) or on the FE structure (``direct-newmark``).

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
            raise ValueError(
                "the compiled loop needs diagonal modal or banded FE M, C, K and Lagrange contact"
            )
        self.impulse_total = 0.0
        self.force_integral = 0.0

    def _model(self):
        """The constant arrays the kernels read (see the tuple's unpacking in them)."""
        st, pan = self.structure, self.pan
        f = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
        a0, a1, *_ = self._coefficients(self.dt)
        if self.hht:  # the step's matrix K + a1 C + a0/(1+alpha) M (NewmarkSolver._base)
            a0 = a0 * self._kappa
        m = st.n
        fe = st.kind == "fe"
        if fe:
            abK, abM, abC = (f(a) for a in self._band)
        else:
            abK, abM, abC = (f(diagonal(A)[None, :]) for A in (st.K, st.M, st.C))
        # contact-wire displacement and slope DOFs per node (-1 where not free)
        mesh = st.cat.mesh
        n_nodes = len(mesh.x)
        base = DOF_PER_NODE * np.arange(n_nodes) + WIRE_OFFSET["contact_wire"]
        dofs = np.stack([base, base + 1], axis=1)  # (n_nodes, 2)
        idx = st._free_index[dofs]
        if fe:
            wire_rows = np.zeros((0, 2, 0))
            wire_idx = np.ascontiguousarray(idx, dtype=np.int64)
        else:
            # their basis rows (zero where not free)
            wire_rows = np.zeros((n_nodes, 2, m))
            ok = idx >= 0
            wire_rows[ok] = st.basis[idx[ok]]
            wire_idx = np.zeros((0, 2), dtype=np.int64)
        wire_static = f(st.cat.static.u[dofs])
        g_p = self._head_share()
        A_p = pan.stiffness + a0 * np.diag(pan.mass) + a1 * pan.damping
        B_ops = _dense_or_csr(self._B, m, dense_rows=True)
        return (
            abM,
            abC,
            abK,
            banded_cholesky(abM),
            f(pan.mass),
            f(pan.damping),
            f(pan.stiffness),
            f(pan.force),
            f(np.linalg.inv(np.diag(pan.mass))),
            f(g_p),
            f(mesh.x),
            wire_rows,
            wire_idx,
            wire_static,
            *B_ops,
            f(self._static_elongation),
            f(self._slack_stiffness),
            *_dense_or_csr(st.support_rows, m),
            banded_cholesky(abK + a0 * abM + a1 * abC),
            f(np.linalg.inv(A_p)),
        )

    def _work(self, m: int, n_d: int):
        return (
            np.zeros(len(COUNTER_NAMES), dtype=np.int64),  # counters
            np.zeros(4),  # max error, max drift, impulse, force integral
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
            np.full(4, -1, dtype=np.int64),  # FE: the wire's last free DOFs (-1: none)
            np.full((2, _UNIT_SLOTS), -1, dtype=np.int64),  # FE: unit solutions' DOFs
            np.zeros((2, _UNIT_SLOTS, m if self.structure.kind == "fe" else 0)),  # and them
            np.zeros(2, dtype=np.int64),  # the next slot to replace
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
        support uplift (n_rec, n_supports) [m], impulse total and force integral so far
        (n_rec,) [N s] each, and the number of recorded states.
        """
        state = self.initial_state()
        n_steps = int(np.ceil(self.t_end / self.dt - 1e-9))
        M = self._model()
        W = self._work(self.structure.n, self._B.shape[0])
        par = np.array(
            [
                self.v,
                self.dt,
                self.x_start,
                self.t_end,
                self.beta,
                self.gamma,
                self.law.head_share,
                self._kappa,
                self._w,
            ]
        )
        ipar = np.array(
            [self.max_dropper_iterations, self.max_events_per_step, int(self.hht)], dtype=np.int64
        )
        rec_t, rec_f = np.zeros(n_rec), np.zeros(n_rec)
        rec_y = np.zeros((n_rec, self.pan.n))
        rec_c = np.zeros(n_rec, dtype=bool)
        rec_u = np.zeros((n_rec, self.structure.support_rows.shape[0]))
        rec_j, rec_i = np.zeros(n_rec), np.zeros(n_rec)
        rec_t[0], rec_f[0], rec_y[0], rec_c[0] = state.t, state.force, state.y, state.in_contact
        rec_u[0] = self.structure.support_rows @ state.s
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
                st, k, k1, n_steps, M, W, par, ipar, rec_t, rec_f, rec_y, rec_c, rec_u, rec_j, rec_i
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
        return rec_t, rec_f, rec_y, rec_c, rec_u, rec_j, rec_i, count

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
        self.force_integral = float(fst[_FINT])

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
