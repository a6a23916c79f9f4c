"""The contact wire under the head, for numba: the Hermite shape functions, the wire's
displacement, slope and curvature readers n, n1, n2 at x (dense over the modal basis rows, or
nonzero at the FE element's free DOFs only) with the static profile's height, slope and
curvature, and A^-1 n combined from cached unit-vector solutions on the FE structure."""

from __future__ import annotations

import numpy as np

from .band import _copy, _dot, _search_right
from .bordered import _FBM, _FBREG, _bordered_solve
from .cholesky import banded_solve
from .jit import inlined, kernel
from .layout import _NODE_X, _UNITS_MASS, _WIRE_IDX, _WIRE_ROWS, _WIRE_STATIC


@inlined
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


@kernel
def _reader_dot(a, x, rows, sparse):
    """a . x for a vector ``a`` (m,) nonzero only where the contact wire's readers are (n, n1,
    n2 of :func:`_wire_at` and their combinations, read on one element): on the FE structure
    (``sparse``) the element's free DOFs ``rows`` (W[12], -1: none), four terms summed in
    their order instead of a pass over m mostly zero products; on the modal one :func:`_dot`."""
    if not sparse:
        return _dot(a, x)
    acc = 0.0
    for j in range(4):
        r = rows[j]
        if r >= 0:
            acc += a[r] * x[r]
    return acc


@inlined
def _taken(used, k, slot):
    """Whether ``slot`` is among the first k of ``used``."""
    for q in range(k):
        if used[q] == slot:
            return True
    return False


@kernel
def _local_solve(fac, wk, M, W, arrow, slot):
    """A^-1 n for a contact-wire reader n (a row of ``w`` from :func:`_wire_at`), A the
    factorisation ``fac`` of the regular step (``slot`` _UNITS_STEP) or of the mass matrix
    (_UNITS_MASS): the slot of W[13..15] its kept solutions are in.

    Modal: n is dense, the solve elementwise. FE: n is nonzero only at the element's free
    DOFs (``rows``, W[12]), and A^-1 n is combined from the unit-vector solutions A^-1 e_r,
    kept for the last few DOFs (the head runs forward: a new element brings two new DOFs) as
    ``_BlockSolve.local`` does: ``ukey`` their DOFs, ``ucol`` them, ``unext[0]`` the next slot
    to replace; one cache per factorisation (W[13..15][_UNITS_STEP] for the regular step's,
    [_UNITS_MASS] for the mass matrix'), whose factorisation must stay the same for its
    lifetime. The Craig-Bampton coordinates (modal, ``arrow`` the borders, :mod:`.bordered`):
    n = sum_j wval[3 + j] wire_rows[rows[j]] over the element's four wire DOFs (``rows`` their
    flattened basis rows, node * 2 + DOF, and ``wval[3:7]`` the weights: as :func:`_wire_at`
    leaves them), combined the same way from the factor's solutions of those basis rows
    (``arrow[which]`` its border), kept in the same slots: a new element costs two solves, a
    step none, where a whole solve of n would cost one per call.
    """
    if fac.shape[1] == 1 and arrow is None:  # (a diagonal: cholesky.banded_cholesky's (3m, 1))
        return banded_solve(fac, wk)
    rows, wire_rows, wval = W[12], M[_WIRE_ROWS], W[3]
    ukey, ucol, unext = W[13][slot], W[14][slot], W[15][slot]
    which = _FBM if slot == _UNITS_MASS else _FBREG
    m = wk.shape[0]
    slots = ukey.shape[0]
    # the columns of the element's DOFs, in their order (a missing one made in the slot
    # replaced next, never one this call has found)
    used = np.empty(4, dtype=np.int64)
    coef = np.empty(4)
    k = 0
    for j in range(4):
        r = rows[j]
        if r < 0:
            continue
        slot = -1
        for q in range(slots):
            if ukey[q] == r:
                slot = q
                break
        if slot < 0:
            slot = unext[0]
            while _taken(used, k, slot):
                slot = (slot + 1) % slots
            unext[0] = (slot + 1) % slots
            if arrow is None:
                e = np.zeros(m)
                e[r] = 1.0
                _copy(ucol[slot], banded_solve(fac, e))
            else:
                _copy(ucol[slot], _bordered_solve(fac, arrow[which], wire_rows[r // 2, r % 2]))
            ukey[slot] = r
        used[k] = slot
        coef[k] = wk[r] if arrow is None else wval[3 + j]
        k += 1
    # sum_j n_j A^-1 e_j in one pass, each entry's terms added in the DOFs' order from 0 (as
    # four passes of out += n_j col_j would)
    if k == 0:
        return np.zeros(m)
    out = np.empty(m)
    for q in range(k, 4):  # (fewer DOFs: terms 0 x a column, which change no sum)
        used[q], coef[q] = used[0], 0.0
    c0, c1, c2, c3 = coef[0], coef[1], coef[2], coef[3]
    u0, u1, u2, u3 = ucol[used[0]], ucol[used[1]], ucol[used[2]], ucol[used[3]]
    for i in range(m):
        acc = 0.0
        acc += c0 * u0[i]
        acc += c1 * u1[i]
        acc += c2 * u2[i]
        acc += c3 * u3[i]
        out[i] = acc
    return out


@kernel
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
        e = _search_right(node_x, x) - 1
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
        # n's rows and weights (for _local_solve in the Craig-Bampton coordinates)
        for j in range(4):
            wprev[j] = 2 * e + j
            wval[3 + j] = S[0, j]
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
