"""The structure's linear algebra, diagonal (modal) or sparse banded (FE), for numba.

M, C, K are held in LAPACK's upper band form (a modal matrix is a band of width 0): products
by :func:`_band_mv` (the banded Cholesky factorisation and its solve are
:mod:`.cholesky`'s); row operators (droppers, supports) dense (modal) or CSR (FE); and the
small vector helpers of the loop. Shapes: n the structure's coordinates, u the band's half
width.
"""

from __future__ import annotations

import numpy as np

from .jit import entry, inlined, kernel, reduction_kernel

#: reductions may be reordered (vectorised): sums and dot products differ from BLAS' only in
#: round-off; nothing else is relaxed (NaN and inf propagate as without it)
_REDUCE = {"reassoc"}


@reduction_kernel(_REDUCE)
def _dot(a, b):
    """a . b for 1-D arrays, vectorised."""
    acc = 0.0
    for i in range(a.shape[0]):
        acc += a[i] * b[i]
    return acc


@reduction_kernel(_REDUCE)
def _scaled_dot(c, a, b):
    """(c a) . b for 1-D arrays, vectorised as :func:`_dot` (without the array c a: an array
    expression is much more code to compile than this loop)."""
    acc = 0.0
    for i in range(a.shape[0]):
        acc += (c * a[i]) * b[i]
    return acc


@reduction_kernel(_REDUCE)
def _is_finite(a):
    """Whether the sum of a is finite (a non-finite entry makes it so: Solver._check)."""
    acc = 0.0
    for i in range(a.shape[0]):
        acc += a[i]
    return np.isfinite(acc)


@inlined
def _copy(dst, src):
    """dst[:] = src for 1-D arrays of one length (a loop: numba's slice assignment compiles
    a shape check whose error message alone is more code than the loop)."""
    for i in range(src.shape[0]):
        dst[i] = src[i]


@kernel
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


@kernel
def _rows_dot(A, x):
    """A @ x for a dense (k, m) A, a vectorised dot product per row (numba's np.dot is BLAS'
    gemv behind several modules of checks to compile; for the few rows here, or the droppers'
    rows of a modal basis, memory-bound either way)."""
    out = np.empty(A.shape[0])
    for i in range(A.shape[0]):
        out[i] = _dot(A[i], x)
    return out


@kernel
def _rows_t_dot(A, u):
    """A.T @ u (m,) for a dense (k, m) A with k small: k passes over the rows."""
    out = np.zeros(A.shape[1])
    for j in range(A.shape[0]):
        uj, Aj = u[j], A[j]
        for i in range(A.shape[1]):
            out[i] += uj * Aj[i]
    return out


@kernel
def _small_inv(A):
    """The inverse of a small square matrix (k of a few: the slack droppers' Woodbury
    capacitance I + W^T Z, the pantograph's block) by Gauss-Jordan elimination with partial
    pivoting (numba's np.linalg.inv is LAPACK's getrf/getri behind modules of checks and
    messages that cost seconds to compile; for k of a few the loops are also quicker).
    A singular matrix gives inf or NaN entries, which the step's finiteness check reports."""
    k = A.shape[0]
    a = np.empty((k, k))
    inv = np.zeros((k, k))
    for i in range(k):
        inv[i, i] = 1.0
        for j in range(k):
            a[i, j] = A[i, j]
    for c in range(k):
        p = c
        for r in range(c + 1, k):
            if abs(a[r, c]) > abs(a[p, c]):
                p = r
        if p != c:
            for j in range(k):
                a[c, j], a[p, j] = a[p, j], a[c, j]
                inv[c, j], inv[p, j] = inv[p, j], inv[c, j]
        piv = a[c, c]
        d = 1.0 / piv if piv != 0.0 else np.inf  # singular: inf and NaN entries, no raise
        for j in range(k):
            a[c, j] *= d
            inv[c, j] *= d
        for r in range(k):
            if r != c:
                f = a[r, c]
                if f != 0.0:
                    for j in range(k):
                        a[r, j] -= f * a[c, j]
                        inv[r, j] -= f * inv[c, j]
    return inv


@inlined
def _any(a):
    """np.any(a) for a 1-D array (a loop: numpy's is one more module to compile)."""
    for i in range(a.shape[0]):
        if a[i]:
            return True
    return False


@inlined
def _equal(a, b):
    """np.array_equal(a, b) for 1-D arrays (a loop, as :func:`_any`)."""
    if a.shape[0] != b.shape[0]:
        return False
    for i in range(a.shape[0]):
        if a[i] != b[i]:
            return False
    return True


@inlined
def _count(a):
    """np.count_nonzero(a) for a 1-D bool array (a loop, as :func:`_any`)."""
    n = 0
    for i in range(a.shape[0]):
        if a[i]:
            n += 1
    return n


@inlined
def _search_left(a, x):
    """np.searchsorted(a, x, side="left") for a sorted 1-D float array: numba's own binary
    search and comparison (NaN last), inlined (numba's is three more modules to compile)."""
    lo, hi = 0, a.shape[0]
    while lo < hi:
        mid = lo + ((hi - lo) >> 1)
        am = a[mid]
        if am < x or (np.isnan(x) and not np.isnan(am)):
            lo = mid + 1
        else:
            hi = mid
    return lo


@inlined
def _search_right(a, x):
    """np.searchsorted(a, x, side="right"), as :func:`_search_left`."""
    lo, hi = 0, a.shape[0]
    while lo < hi:
        mid = lo + ((hi - lo) >> 1)
        if np.isnan(x) or a[mid] <= x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@inlined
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


#: entries of a block of :func:`_band_mv`: its vectors' pieces (4 kB each) stay in L1 while
#: every diagonal passes over them
_BLOCK = 512


@inlined
def _scatter_sub(y, rows, values):
    """y[rows[q]] -= values[q] in place (a load given by its entries; none: nothing)."""
    for q in range(rows.shape[0]):
        y[rows[q]] -= values[q]


@inlined
def _band_entry(ab, x, j, u, n):
    """Entry j of A @ x, its terms in :func:`_band_block`'s order: the diagonal's, then for
    each d the d-th super- and subdiagonal's."""
    acc = ab[u, j] * x[j]
    for d in range(1, u + 1):
        if j - d >= 0:
            acc += ab[u - d, j] * x[j - d]
        if j + d < n:
            acc += ab[u - d, j + d] * x[j + d]
    return acc


@inlined
def _band_block(ab, x, yb, b0, b1):
    """Entries b0..b1-1 of A @ x into ``yb`` (b1 - b0,): :func:`_band_mv`'s block.

    The two bands of this package's structures (u = 3, the contact wire alone, and 5, the
    whole line) take every entry's 2u + 1 terms in one expression, in the same order as the
    passes below (the same bits), vectorised over the entries away from the ends: one load
    and store of y instead of one per pass (6.2 against 9.7 us for the contact wire's 5560
    entries)."""
    u = ab.shape[0] - 1
    n = ab.shape[1]
    d0 = ab[u]
    if (u == 3 or u == 5) and n > 2 * u:
        lo, hi = max(b0, u), min(b1, n - u)
        for j in range(b0, min(lo, b1)):
            yb[j - b0] = _band_entry(ab, x, j, u, n)
        if hi > lo:
            # (on views from the segment's start, few of them and indexed by constant
            # offsets: no index that might be negative inside, and few enough arrays for
            # LLVM's aliasing checks, so that the loop vectorises)
            y, dc = yb[lo - b0 : hi - b0], d0[lo:hi]
            if u == 3:
                xs, a1, a2, a3 = (
                    x[lo - 3 : hi + 3],
                    ab[2, lo : hi + 1],
                    ab[1, lo : hi + 2],
                    ab[0, lo : hi + 3],
                )
                for k in range(hi - lo):
                    y[k] = (
                        dc[k] * xs[k + 3]
                        + a1[k] * xs[k + 2]
                        + a1[k + 1] * xs[k + 4]
                        + a2[k] * xs[k + 1]
                        + a2[k + 2] * xs[k + 5]
                        + a3[k] * xs[k]
                        + a3[k + 3] * xs[k + 6]
                    )
            else:
                xs = x[lo - 5 : hi + 5]
                a1, a2, a3 = ab[4, lo : hi + 1], ab[3, lo : hi + 2], ab[2, lo : hi + 3]
                a4, a5 = ab[1, lo : hi + 4], ab[0, lo : hi + 5]
                for k in range(hi - lo):
                    y[k] = (
                        dc[k] * xs[k + 5]
                        + a1[k] * xs[k + 4]
                        + a1[k + 1] * xs[k + 6]
                        + a2[k] * xs[k + 3]
                        + a2[k + 2] * xs[k + 7]
                        + a3[k] * xs[k + 2]
                        + a3[k + 3] * xs[k + 8]
                        + a4[k] * xs[k + 1]
                        + a4[k + 4] * xs[k + 9]
                        + a5[k] * xs[k]
                        + a5[k + 5] * xs[k + 10]
                    )
        for j in range(max(hi, b0), b1):
            yb[j - b0] = _band_entry(ab, x, j, u, n)
        return
    for j in range(b0, b1):
        yb[j - b0] = d0[j] * x[j]
    for d in range(1, u + 1):
        # the d-th super- and subdiagonal, a[j] = ab[u - d, j] = A[j - d, j]: y[i] +=
        # A[i, i - d] x[i - d] = a[i] x[i - d], then y[i] += A[i, i + d] x[i + d] =
        # a[i + d] x[i + d]; on views, the loops vectorise (no index arithmetic inside)
        a = ab[u - d]
        lo = max(b0, d)
        a_hi, x_hi, y_hi = a[lo:b1], x[lo - d : b1 - d], yb[lo - b0 : b1 - b0]
        for j in range(b1 - lo):
            y_hi[j] += a_hi[j] * x_hi[j]
        hi = min(b1, n - d)
        if hi > b0:
            a_lo, x_lo, y_lo = a[b0 + d : hi + d], x[b0 + d : hi + d], yb[: hi - b0]
            for j in range(hi - b0):
                y_lo[j] += a_lo[j] * x_lo[j]


@entry
def _band_mv(ab, x):
    """A @ x for a symmetric A in upper band form ``ab`` (u + 1, n)
    (:func:`~.cholesky.banded_cholesky`), diagonal by diagonal: 2u + 1 vectorised passes,
    each a fixed-length loop (the zeros inside the FE band cost less than a CSR loop's
    branches), over blocks of ``_BLOCK``
    entries of y, so that x's and y's pieces stay in L1 across the passes (unblocked, in the
    loop, each pass read them again from beyond L2: the step's working set is larger). Every
    entry of y sums the same terms in the same order either way: the diagonal, then for each
    d the d-th super- and subdiagonal's terms; the bands u = 3 and 5 take them in one
    expression per entry (:func:`_band_block`: the same bits, 6.8 against 9.7 us for the
    contact wire, 20 against 28 us for the whole line). For u = 0 (a diagonal modal matrix) it
    is the elementwise product, to the last bit."""
    n = ab.shape[1]
    y = np.empty(n)
    for b0 in range(0, n, _BLOCK):
        b1 = min(b0 + _BLOCK, n)
        _band_block(ab, x, y[b0:b1], b0, b1)
    return y


@kernel
def _band_mv2(aa, x, ab, y):
    """A @ x + B @ y for two symmetric band matrices of one size (:func:`_band_mv`'s form):
    the two products, then their sum, entry by entry: the bits of the two products summed.
    (Block by block, each block's B y added to its A x while both were in L1, it was 0.9 us
    quicker on the contact wire, 13 against 13.8 us, but a second copy of the products'
    code to compile: 2.1 against 0.6 s of the first run.)"""
    out = _band_mv(aa, x)
    t = _band_mv(ab, y)
    for j in range(out.shape[0]):
        out[j] += t[j]
    return out


@kernel
def _rows_times(dense, indptr, indices, data, x):
    """A @ x for a row operator given dense (modal: ``dense`` (k, m), a dot product per row;
    no CSR form, ``indptr`` empty) or in CSR form (FE)."""
    if indptr.shape[0] == 0:
        return _rows_dot(dense, x)
    return _csr_mv(indptr, indices, data, x)
