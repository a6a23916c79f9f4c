r"""Bordered-diagonal matrices: the Craig-Bampton coordinates' M, C, K and step matrices.

In the coordinates ``r = [q; u_b]`` of :class:`pantodyn.fem.components.CraigBampton` (nq
component coordinates, then nb interface DOFs) a structure matrix is

.. math:: A = \begin{bmatrix} D & E\\ E^T & F\end{bmatrix},

``D`` diagonal (nq,), ``E`` (nq, nb) nonzero only in blocks: the rows ``lo .. hi - 1`` of one
span (its coordinates) in the ``w`` columns ``s0 .. s0 + w - 1`` (the interface DOFs of its
two masts), ``F`` (nb, nb) dense. Stored as the band form of a diagonal (``ab``, (1, nq + nb):
D, then zeros on the interface) and a border ``bd = (Et (w, nq), spans (n_spans, 3) int64,
F (nb, nb))``: ``Et[k, i] = E[i, s0 + k]`` for row i of the span ``(lo, hi, s0)``, stored by
columns so that each of the w columns is a contiguous, vectorised pass over a span's rows.

A symmetric positive definite step matrix is factorised by eliminating q: its Schur
complement on the interface is

.. math:: S = F - E^T D^{-1} E = L L^T,

and ``A^-1 b`` is ``x_q = D^-1 (b_q - E x_b)`` with :math:`S x_b = b_b - E^T D^{-1} b_q`. The
factor is the diagonal's, ``fac`` (n, 2): sqrt(D), 1/D (the interface rows unused; the form
:func:`~.cholesky.banded_cholesky` had before it held its blocks of n rows) and ``fbd = (Gt,
spans, L)``, Gt the step matrix' border. A product or a solve costs
O((w + 1) nq + nb^2) operations: each span's coordinates read only their span's interface.

The loop takes one marker, ``arrow``: None for the FE structure and a diagonal modal basis
(numba prunes every branch below on ``arrow is None`` before typing, so those runs compile
what they did), else the tuple ``(bdK, bdM, bdC, fbdM, fbdREG, rowsB)``: the borders of K, M, C, the
factors' borders of M and of the regular step's matrix, and the dropper rows by span
(:func:`_span_rows_times`).
"""

from __future__ import annotations

import numpy as np

from .band import _REDUCE, _band_mv, _band_mv2, _dot
from .cholesky import banded_solve
from .jit import entry, inlined, kernel, reduction_kernel

#: indices in the marker tuple ``arrow``
_BK, _BM, _BC, _FBM, _FBREG, _ROWSB = range(6)


@reduction_kernel(_REDUCE)
def _dot3(c, a, b):
    """sum_i c_i a_i b_i for 1-D arrays, vectorised (as :func:`~.band._dot`)."""
    acc = 0.0
    for i in range(a.shape[0]):
        acc += (c[i] * a[i]) * b[i]
    return acc


@inlined
def _dense_mv_into(F, x, y):
    """y = F @ x for a small dense F (nb, nb), row by row."""
    for j in range(F.shape[0]):
        y[j] = _dot(F[j], x)


@kernel
def _bordered_mv(ab, bd, x):
    """A @ x for a bordered-diagonal A (``ab`` its diagonal's band form, ``bd`` its border):
    O((2w + 1) nq + nb^2), each span's border column by column."""
    Et, spans, F = bd
    w, nq = Et.shape
    nb = F.shape[0]
    y = np.empty(nq + nb)
    xb, yb = x[nq:], y[nq:]
    _dense_mv_into(F, xb, yb)
    d = ab[0]
    for i in range(nq):
        y[i] = d[i] * x[i]
    for c in range(spans.shape[0]):
        lo, hi, s0 = spans[c, 0], spans[c, 1], spans[c, 2]
        xq, yq = x[lo:hi], y[lo:hi]
        for k in range(w):
            e = Et[k, lo:hi]
            xk = xb[s0 + k]
            for i in range(hi - lo):
                yq[i] += e[i] * xk
            yb[s0 + k] += _dot(e, xq)
    return y


@entry
def bordered_factor(abK, abM, abC, bdK, bdM, bdC, a0, a1):
    """Factor (``fac``, ``fbd``) of K + a0 M + a1 C, each bordered-diagonal (module docstring):
    the diagonal's (n, 2) form (module docstring) and (Gt, spans, L), Gt the sum's border
    and L the lower Cholesky factor of the interface's Schur complement. A non-positive pivot
    gives NaN (the solution is then non-finite, which the loop reports)."""
    EK, FK = bdK[0], bdK[2]
    EM, spans, FM = bdM
    EC, FC = bdC[0], bdC[2]
    # (M's border sets the width; K's and C's are the same width or empty: K_qb dropped)
    w, nq = EM.shape
    nb = FK.shape[0]
    n = nq + nb
    fac = np.zeros((n, 2))
    G = np.empty((w, nq))
    S = np.empty((nb, nb))
    for j in range(nb):
        for k in range(nb):
            S[j, k] = FK[j, k] + a0 * FM[j, k] + a1 * FC[j, k]
    for i in range(nq):
        d = abK[0, i] + a0 * abM[0, i] + a1 * abC[0, i]
        fac[i, 0] = np.sqrt(d) if d > 0.0 else np.nan
        fac[i, 1] = 1.0 / d
    with_k, with_c = EK.shape[0] == w, EC.shape[0] == w
    for k in range(w):
        for i in range(nq):
            g = a0 * EM[k, i]
            if with_k:
                g += EK[k, i]
            if with_c:
                g += a1 * EC[k, i]
            G[k, i] = g
    inv = fac[:nq, 1].copy()
    for c in range(spans.shape[0]):  # S -= G_c^T D_c^-1 G_c, span by span (symmetric)
        lo, hi, s0 = spans[c, 0], spans[c, 1], spans[c, 2]
        for k in range(w):
            for q in range(k, w):
                v = _dot3(inv[lo:hi], G[k, lo:hi], G[q, lo:hi])
                S[s0 + k, s0 + q] -= v
                if q != k:
                    S[s0 + q, s0 + k] -= v
    L = np.zeros((nb, nb))
    for j in range(nb):
        acc = S[j, j]
        for k in range(j):
            acc -= L[j, k] * L[j, k]
        d = np.sqrt(acc) if acc > 0.0 else np.nan
        L[j, j] = d
        for i in range(j + 1, nb):
            acc = S[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = acc / d
    return fac, (G, spans.copy(), L)


@kernel
def _bordered_solve(fac, fbd, b):
    """A^-1 b with A's factor from :func:`bordered_factor`: x_q = D^-1 b_q, the interface's
    right-hand side b_b - G^T x_q, its Schur solve, then x_q -= D^-1 G x_b."""
    G, spans, L = fbd
    w, nq = G.shape
    nb = L.shape[0]
    x = np.empty(nq + nb)
    z = x[nq:]
    for j in range(nb):
        z[j] = b[nq + j]
    for i in range(nq):
        x[i] = b[i] * fac[i, 1]
    for c in range(spans.shape[0]):
        lo, hi, s0 = spans[c, 0], spans[c, 1], spans[c, 2]
        for k in range(w):
            z[s0 + k] -= _dot(G[k, lo:hi], x[lo:hi])
    for j in range(nb):  # L y = z
        acc = z[j]
        for k in range(j):
            acc -= L[j, k] * z[k]
        z[j] = acc / L[j, j]
    for j in range(nb - 1, -1, -1):  # L^T x_b = y
        acc = z[j]
        for k in range(j + 1, nb):
            acc -= L[k, j] * z[k]
        z[j] = acc / L[j, j]
    t = np.zeros(nq)  # G x_b
    for c in range(spans.shape[0]):
        lo, hi, s0 = spans[c, 0], spans[c, 1], spans[c, 2]
        tq = t[lo:hi]
        for k in range(w):
            g, zk = G[k, lo:hi], z[s0 + k]
            for i in range(hi - lo):
                tq[i] += g[i] * zk
    for i in range(nq):
        x[i] -= fac[i, 1] * t[i]
    return x


@inlined
def _mv(ab, x, arrow, which):
    """A @ x for the structure's K, M or C (``which``: _BK, _BM, _BC) in its band form ``ab``:
    banded (``arrow`` None) or bordered-diagonal (its border in ``arrow``)."""
    if arrow is None:
        return _band_mv(ab, x)
    return _bordered_mv(ab, arrow[which], x)


@inlined
def _mv2(aM, x, aK, y, arrow):
    """M @ x + K @ y (:func:`~.band._band_mv2`), banded or bordered-diagonal."""
    if arrow is None:
        return _band_mv2(aM, x, aK, y)
    out = _bordered_mv(aM, arrow[_BM], x)
    Ky = _bordered_mv(aK, arrow[_BK], y)
    for i in range(out.shape[0]):
        out[i] += Ky[i]
    return out


@inlined
def _solve(fac, b, arrow, fbd):
    """A^-1 b for a factor from :func:`~.cholesky.banded_cholesky` (``arrow`` None) or from
    :func:`bordered_factor` (its border ``fbd``)."""
    if arrow is None:
        return banded_solve(fac, b)
    return _bordered_solve(fac, fbd, b)


@inlined
def _mass_solve(fac_M, b, arrow):
    """M^-1 b for the mass matrix' factor ``fac_M`` (its border, if any, in ``arrow``)."""
    if arrow is None:
        return banded_solve(fac_M, b)
    return _bordered_solve(fac_M, arrow[_FBM], b)


@kernel
def _span_rows_times(rows, x):
    """R @ x for a row operator whose rows each read one span: ``rows = (Rq (k, L), where
    (k, 3) int64, Rb (k, w))``, row i being ``Rq[i, :hi - lo]`` on x[lo:hi] (its span's
    coordinates) and ``Rb[i]`` on x[b0 : b0 + w] (interface DOFs), ``where[i] = (lo, hi, b0)``
    (:func:`~.solver.span_rows`). Each row two contiguous, vectorised dot products (a CSR row
    of the same entries gathers each entry: 38 against ~5 us for the main job's droppers).
    """
    Rq, where, Rb = rows
    k = Rq.shape[0]
    w = Rb.shape[1]
    out = np.empty(k)
    for i in range(k):
        lo, hi, b0 = where[i, 0], where[i, 1], where[i, 2]
        out[i] = _dot(Rq[i, : hi - lo], x[lo:hi]) + _dot(Rb[i], x[b0 : b0 + w])
    return out
