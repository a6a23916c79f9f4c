r"""Bordered-diagonal matrices: the Craig-Bampton coordinates' M, C, K and step matrices.

In the coordinates ``r = [q; u_b]`` of :class:`pantodyn.fem.components.CraigBampton` (nq
component coordinates, then nb interface DOFs) a structure matrix is

.. math:: A = \begin{bmatrix} D & E\\ E^T & F\end{bmatrix},

``D`` diagonal (nq,), ``E`` (nq, nb) with row i nonzero only in the ``w`` columns
``start[i] .. start[i] + w - 1`` (the interface DOFs of the two masts of q_i's span), ``F``
(nb, nb) dense. Stored as the band form of a diagonal (``ab``, (1, nq + nb): D, then zeros on
the interface) and a border ``bd = (E_strip (nq, w), start (nq,) int64, F (nb, nb))``.

A symmetric positive definite step matrix is factorised by eliminating q: its Schur
complement on the interface is

.. math:: S = F - E^T D^{-1} E = L L^T,

and ``A^-1 b`` is ``x_q = D^-1 (b_q - E x_b)`` with :math:`S x_b = b_b - E^T D^{-1} b_q`. The
factor is :func:`~.band.banded_cholesky`'s form for the diagonal (``fac`` (n, 2): sqrt(D),
1/D; the interface rows unused) and ``fbd = (E_strip, start, L)``. A product or a solve costs
O((w + 1) nq + nb^2) operations: each span's coordinates read only their span's interface.

The loop takes one marker, ``arrow``: None for the FE structure and a diagonal modal basis
(numba prunes every branch below on ``arrow is None`` before typing, so those runs compile
what they did), else the tuple ``(bdK, bdM, bdC, fbdM, fbdREG)``: the borders of K, M, C and
the factors' borders of M and of the regular step's matrix.
"""

from __future__ import annotations

import numpy as np

from .band import _band_mv, _band_mv2, banded_solve
from .jit import entry, inlined, kernel

#: indices in the marker tuple ``arrow``
_BK, _BM, _BC, _FBM, _FBREG = range(5)


@kernel
def _bordered_mv(ab, bd, x):
    """A @ x for a bordered-diagonal A (``ab`` its diagonal's band form, ``bd`` its border)."""
    E, start, F = bd
    nq, w = E.shape
    nb = F.shape[0]
    y = np.empty(nq + nb)
    xb = x[nq:]
    yb = y[nq:]
    for j in range(nb):
        acc = 0.0
        for k in range(nb):
            acc += F[j, k] * xb[k]
        yb[j] = acc
    for i in range(nq):
        s0 = start[i]
        xi = x[i]
        acc = ab[0, i] * xi
        for k in range(w):
            e = E[i, k]
            acc += e * xb[s0 + k]
            yb[s0 + k] += e * xi
        y[i] = acc
    return y


@entry
def bordered_factor(abK, abM, abC, bdK, bdM, bdC, a0, a1):
    """Factor (``fac``, ``fbd``) of K + a0 M + a1 C, each bordered-diagonal (module docstring):
    the diagonal's :func:`~.band.banded_cholesky` form and (E_strip, start, L), L the lower
    Cholesky factor of the interface's Schur complement. A non-positive pivot gives NaN (the
    solution is then non-finite, which the loop reports)."""
    EK, start, FK = bdK
    EM, FM = bdM[0], bdM[2]
    EC, FC = bdC[0], bdC[2]
    nq, w = EK.shape
    nb = FK.shape[0]
    n = nq + nb
    fac = np.zeros((n, 2))
    G = np.empty((nq, w))
    S = np.empty((nb, nb))
    for j in range(nb):
        for k in range(nb):
            S[j, k] = FK[j, k] + a0 * FM[j, k] + a1 * FC[j, k]
    for i in range(nq):
        d = abK[0, i] + a0 * abM[0, i] + a1 * abC[0, i]
        fac[i, 0] = np.sqrt(d) if d > 0.0 else np.nan
        inv = 1.0 / d
        fac[i, 1] = inv
        s0 = start[i]
        for k in range(w):
            G[i, k] = EK[i, k] + a0 * EM[i, k] + a1 * EC[i, k]
        for k in range(w):
            gk = G[i, k] * inv
            for q in range(w):
                S[s0 + k, s0 + q] -= gk * G[i, q]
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
    return fac, (G, start.copy(), L)


@kernel
def _bordered_solve(fac, fbd, b):
    """A^-1 b with A's factor from :func:`bordered_factor`."""
    G, start, L = fbd
    nq, w = G.shape
    nb = L.shape[0]
    x = np.empty(nq + nb)
    z = x[nq:]
    for j in range(nb):
        z[j] = b[nq + j]
    for i in range(nq):
        xi = b[i] * fac[i, 1]
        x[i] = xi
        s0 = start[i]
        for k in range(w):
            z[s0 + k] -= G[i, k] * xi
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
    for i in range(nq):
        s0 = start[i]
        acc = 0.0
        for k in range(w):
            acc += G[i, k] * z[s0 + k]
        x[i] -= fac[i, 1] * acc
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
    """A^-1 b for a factor from :func:`~.band.banded_cholesky` (``arrow`` None) or from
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
