"""Symmetric banded and sparse systems of the structure, solved with LAPACK and SuperLU.

The FE matrices M, C, K are sparse, symmetric and banded in the node-by-node DOF order (a band
of 5-6); a modal basis makes them diagonal. These helpers turn a structure matrix into LAPACK's
upper band form and into a solve ``b -> A^-1 b`` (banded Cholesky, sparse LU, dense LU, or the
elementwise product for a diagonal), as the Python time loops use them. The compiled loop's
own band kernels are :mod:`pantodyn.solvers.compiled.band`.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla


def bandwidth(A: sp.spmatrix) -> int:
    """The upper half-bandwidth u of a sparse matrix: A[i, j] = 0 for j - i > u."""
    A = sp.coo_matrix(A)
    return int(np.maximum(A.col - A.row, 0).max()) if A.nnz else 0


def banded_upper(A: sp.spmatrix):
    """Upper band storage (for scipy.linalg.cholesky_banded) of a symmetric sparse matrix."""
    A = sp.triu(A, format="coo")
    u = int((A.col - A.row).max()) if A.nnz else 0
    ab = np.zeros((u + 1, A.shape[0]))
    ab[u + A.row - A.col, A.col] = A.data
    return ab


def structure_solver(A):
    """A function b -> A^{-1} b for a structure matrix: banded Cholesky when A is sparse,
    symmetric and positive definite (the FE matrices are, in their node-by-node DOF order),
    sparse LU otherwise; dense LU for a dense (modal) matrix; elementwise for a diagonal one,
    or for a 1-D array (the diagonal itself)."""
    if np.ndim(A) == 1:  # the diagonal of a diagonal matrix (a modal basis)
        inv = 1.0 / np.asarray(A, dtype=float)
        return lambda b: b * (inv if np.ndim(b) == 1 else inv[:, None])
    if sp.issparse(A):
        A = sp.csr_matrix(A)
        # (a wide band, e.g. the Craig-Bampton coordinates' border, is not even formed)
        if bandwidth(A) < 64 and abs(A - A.T).max() <= 1e-12 * abs(A).max():
            ab = banded_upper(A)
            if ab.shape[0] <= 64:
                try:
                    return banded_cholesky_solver(ab)
                except np.linalg.LinAlgError:
                    pass
        lu = spla.splu(sp.csc_matrix(A))
        return lambda b: lu.solve(np.ascontiguousarray(b))
    A = np.asarray(A)
    d = np.diag(A)
    if np.array_equal(A, np.diag(d)):  # a modal basis: diagonal (often the identity)
        inv = 1.0 / d
        return lambda b: b * (inv if np.ndim(b) == 1 else inv[:, None])
    fac = sla.lu_factor(A, check_finite=False)
    return lambda b: sla.lu_solve(fac, b, check_finite=False)


def common_band(K, M, C):
    """Upper band forms of K, M, C with one band width, if all are sparse, symmetric and
    narrow-banded (the FE matrices); else None."""
    mats = (K, M, C)
    if not all(sp.issparse(A) for A in mats):
        return None
    if any(bandwidth(A) > 63 for A in mats):  # (the band form below would be > 64 rows)
        return None
    for A in mats:
        A = sp.csr_matrix(A)
        if A.nnz and abs(A - A.T).max() > 1e-12 * abs(A).max():
            return None
    forms = [banded_upper(sp.csr_matrix(A)) for A in mats]
    u = max(f.shape[0] for f in forms)
    if u > 64:
        return None
    out = []
    for f in forms:
        g = np.zeros((u, f.shape[1]))
        g[u - f.shape[0] :] = f
        out.append(g)
    return tuple(out)


def common_diagonal(K, M, C):
    """The diagonals of K, M, C if all three are dense and diagonal (a modal basis), else
    None: the effective matrix of a step is then built and solved elementwise."""
    out = []
    for A in (K, M, C):
        if sp.issparse(A):
            return None
        A = np.asarray(A)
        d = np.diag(A)
        if np.count_nonzero(A) != np.count_nonzero(d):
            return None
        out.append(d.astype(float))
    return tuple(out)


def banded_cholesky_solver(ab: np.ndarray):
    cb = sla.cholesky_banded(ab, lower=False, check_finite=False)
    # LAPACK's pbtrs directly: scipy's cho_solve_banded wrapper costs as much as the solve
    pbtrs = sla.get_lapack_funcs("pbtrs", (cb,))

    def solve(b):
        x, info = pbtrs(cb, b, lower=0)
        if info != 0:  # pragma: no cover - only on a malformed call
            raise ValueError(f"LAPACK pbtrs failed (info = {info})")
        return x

    return solve
