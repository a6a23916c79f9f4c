"""The structure's linear algebra, diagonal (modal) or sparse banded (FE), for numba.

M, C, K are held in LAPACK's upper band form (a modal matrix is a band of width 0): products
by :func:`_band_mv`, the banded Cholesky factorisation :func:`banded_cholesky` and solve
:func:`banded_solve` (for a band of 0 the elementwise product with the inverse diagonal, to
the last bit what the modal loop always did); row operators (droppers, supports) dense (modal)
or CSR (FE); and the small vector helpers of the loop. Shapes: n the
structure's coordinates, u the band's half width.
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


#: the rows the forward substitution keeps in registers (:func:`banded_solve`)
_WINDOW = 8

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
    """A @ x for a symmetric A in upper band form ``ab`` (u + 1, n) (:func:`banded_cholesky`),
    diagonal by diagonal: 2u + 1 vectorised passes, each a fixed-length loop (the zeros
    inside the FE band cost less than a CSR loop's branches), over blocks of ``_BLOCK``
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


def banded_cholesky(ab):
    """Cholesky factor of a symmetric positive definite matrix given in LAPACK's upper band
    form (LAPACK's pbtrf, unblocked: the band is a few DOFs wide).

    Parameters
    ----------
    ab : (u + 1, n) — ``ab[u + i - j, j] = A[i, j]`` for ``max(0, j - u) <= i <= j``

    Returns
    -------
    fac : (3n, u + 1) — three blocks of n rows, each row j of a block one row of the matrix:

        - ``fac[j]``: A = U^T U with U's column j in row j, ``fac[j, u + i - j] = U[i, j]``
          (``scipy.linalg.cholesky_banded(ab, lower=False)`` transposed: a column of U is
          contiguous);
        - ``fac[n + j]``: the forward sweep's row (:func:`banded_solve`), U's column j scaled by
          r_j = 1 / U[j, j], ``fac[n + j, k] = U[j - u + k, j] r_j`` (k < u), and r_j itself
          at ``fac[n + j, u]``;
        - ``fac[2n + j]``: the backward sweep's, U's row j scaled by r_j, ``fac[2n + j, u - d]
          = U[j, j + d] r_j`` (1 <= d <= u, zero past the last row), and r_j.

        A sweep reads its own block only, (u + 1) floats a row: 48 bytes for the whole line's
        band (u = 5), 32 for the contact wire's (u = 3), as much as U alone did. For u = 0 (a
        diagonal matrix) ``fac[n + j, 0]`` is 1 / A_jj itself, so that the solve is the
        elementwise product the modal path always did. A non-positive pivot gives NaN (the
        solution is then non-finite, which the loop reports).
    """
    # ab + 0 ab + 0 ab is ab, to the last bit, for a finite ab: one compiled factorisation
    return banded_cholesky_of_sum(ab, ab, ab, 0.0, 0.0)


@entry
def banded_cholesky_of_sum(abK, abM, abC, a0, a1):
    """:func:`banded_cholesky` of abK + a0 abM + a1 abC (a step's matrix K + a0 M + a1 C, each
    (u + 1, n) in upper band form), its entries summed where the factorisation reads them,
    as numpy's ``abK + a0 * abM + a1 * abC`` would: the factor to the last bit, without the
    sum's array (a pass writing and one reading as much as a band)."""
    u = abK.shape[0] - 1
    n = abK.shape[1]
    # (uninitialised, the entries no row has set to zero: U's above the first row, the
    # backward rows' past the last; np.zeros cleared the whole factor, 0.5-6 MB, on every cut
    # piece)
    fac = np.empty((3 * n, u + 1))
    for j in range(min(u, n)):
        for q in range(u - j):
            fac[j, q] = 0.0
    for j in range(max(n - u, 0), n):
        for d in range(n - j, u + 1):
            fac[2 * n + j, u - d] = 0.0
    if u == 0:
        for j in range(n):
            a = abK[0, j] + a0 * abM[0, j] + a1 * abC[0, j]
            fac[j, 0] = np.sqrt(a) if a > 0.0 else np.nan
            fac[n + j, 0] = fac[2 * n + j, 0] = 1.0 / a
        return fac
    # (u = 5 and 3, the whole line's band and the contact wire's alone: the rows past the
    # first u by straight-line code, the same operations in the same order, the same bits;
    # 185 against 470 us for the main job's 11 120-DOF step matrix)
    fixed = (u == 5 or u == 3) and n > u
    for j in range(min(n, u) if fixed else n):
        k0 = max(0, j - u)
        for i in range(k0, j + 1):
            r = u + i - j
            acc = abK[r, j] + a0 * abM[r, j] + a1 * abC[r, j]
            for k in range(max(k0, i - u), i):
                acc -= fac[i, u + k - i] * fac[j, u + k - j]
            if i < j:
                fac[j, u + i - j] = acc * fac[n + i, u]
            else:
                d = np.sqrt(acc) if acc > 0.0 else np.nan
                fac[j, u] = d
                fac[n + j, u] = 1.0 / d
    # (the first u rows' scaled rows, all of them in the general loop; the fixed loops scale
    # the rows they write, and the backward rows above them, as they go)
    _scale_rows(fac, u, min(n, u) if fixed else n, n)
    n2 = 2 * n
    if fixed and u == 5:
        r5, r4, r3, r2, r1 = fac[n, 5], fac[n + 1, 5], fac[n + 2, 5], fac[n + 3, 5], fac[n + 4, 5]
        for j in range(5, n):
            # U[j - 5 + q, j] = e_q: the band's entry less the products with the earlier
            # entries of both columns, over U[i, i] (times r_i, kept from the rows before)
            f4, f3, f2, f1 = fac[j - 4], fac[j - 3], fac[j - 2], fac[j - 1]
            e0 = (abK[0, j] + a0 * abM[0, j] + a1 * abC[0, j]) * r5
            acc = abK[1, j] + a0 * abM[1, j] + a1 * abC[1, j]
            e1 = (acc - f4[4] * e0) * r4
            acc = abK[2, j] + a0 * abM[2, j] + a1 * abC[2, j]
            e2 = (acc - f3[3] * e0 - f3[4] * e1) * r3
            acc = abK[3, j] + a0 * abM[3, j] + a1 * abC[3, j]
            e3 = (acc - f2[2] * e0 - f2[3] * e1 - f2[4] * e2) * r2
            acc = abK[4, j] + a0 * abM[4, j] + a1 * abC[4, j]
            e4 = (acc - f1[1] * e0 - f1[2] * e1 - f1[3] * e2 - f1[4] * e3) * r1
            acc = abK[5, j] + a0 * abM[5, j] + a1 * abC[5, j]
            acc = acc - e0 * e0 - e1 * e1 - e2 * e2 - e3 * e3 - e4 * e4
            d = np.sqrt(acc) if acc > 0.0 else np.nan
            r = 1.0 / d
            p = fac[j]
            p[0], p[1], p[2], p[3], p[4], p[5] = e0, e1, e2, e3, e4, d
            # the sweeps' rows (_scale_rows): this row's forward one, and the backward ones
            # of the rows above whose U[i, j] this row holds
            q = fac[n + j]
            q[0], q[1], q[2], q[3], q[4], q[5] = e0 * r, e1 * r, e2 * r, e3 * r, e4 * r, r
            bk = fac[n2 + j - 5 : n2 + j + 1]  # (the backward rows j - 5 .. j)
            bk[0, 0], bk[1, 1], bk[2, 2] = e0 * r5, e1 * r4, e2 * r3
            bk[3, 3], bk[4, 4], bk[5, 5] = e3 * r2, e4 * r1, r
            r5, r4, r3, r2, r1 = r4, r3, r2, r1, r
    elif fixed:
        r3, r2, r1 = fac[n, 3], fac[n + 1, 3], fac[n + 2, 3]
        for j in range(3, n):
            f2, f1 = fac[j - 2], fac[j - 1]
            e0 = (abK[0, j] + a0 * abM[0, j] + a1 * abC[0, j]) * r3
            acc = abK[1, j] + a0 * abM[1, j] + a1 * abC[1, j]
            e1 = (acc - f2[2] * e0) * r2
            acc = abK[2, j] + a0 * abM[2, j] + a1 * abC[2, j]
            e2 = (acc - f1[1] * e0 - f1[2] * e1) * r1
            acc = abK[3, j] + a0 * abM[3, j] + a1 * abC[3, j]
            acc = acc - e0 * e0 - e1 * e1 - e2 * e2
            d = np.sqrt(acc) if acc > 0.0 else np.nan
            r = 1.0 / d
            p = fac[j]
            p[0], p[1], p[2], p[3] = e0, e1, e2, d
            q = fac[n + j]
            q[0], q[1], q[2], q[3] = e0 * r, e1 * r, e2 * r, r
            bk = fac[n2 + j - 3 : n2 + j + 1]  # (the backward rows j - 3 .. j)
            bk[0, 0], bk[1, 1], bk[2, 2], bk[3, 3] = e0 * r3, e1 * r2, e2 * r1, r
            r3, r2, r1 = r2, r1, r
    return fac


@inlined
def _scale_rows(fac, u, rows, n):
    """The sweeps' rows of :func:`banded_cholesky`'s factor (its second and third blocks) for
    its first ``rows`` rows, from U and r: each U entry times its row's r, so that a sweep's
    row is ``x_j = b_j r_j - sum_k c_jk x_k``, the newest x entering by one product and one
    difference (the sweep is a chain through it: a product, a difference and the product by
    r before; 31 against 21 us for the contact wire's 5560 rows, in cache). The backward rows
    read U of the rows below: those past ``rows`` must be factorised already (the general
    loop's), or they are written by the fixed loops as they reach them."""
    for j in range(rows):
        r = fac[n + j, u]
        for k in range(u):
            fac[n + j, k] = fac[j, k] * r
        fac[2 * n + j, u] = r
        for d in range(1, u + 1):
            if j + d < rows:
                fac[2 * n + j, u - d] = fac[j + d, u - d] * r


@entry
def banded_solve(fac, b):
    """A^-1 b with A's factor from :func:`banded_cholesky` (LAPACK's pbtrs): U^T z = b
    forward, U x = z backward; past the first u rows every row has u band entries.

    The forward sweep is a chain: row j needs the u rows before it. Their values are kept in
    registers (a window of the last :data:`_WINDOW`; a wider band reads its older rows from
    x) rather than read back from x just after being stored there, which made the sweep's
    cost depend on where the vectors happened to lie (a load of x aliasing a recent store:
    120 to 430 us for the same 11 120-DOF solve; 85-90 us with the window). In the general
    loops the terms are LAPACK's, read from U by columns, subtracted in the same order (the
    oldest row first). The two bands of this package's structures (u = 5 and 3) read the
    factor's scaled rows instead (its second block forward, its third backward:
    :func:`_scale_rows`): the same terms, each multiplied by r before the sum rather than the
    sum after, so the chain through a row is one product and one difference (round-off
    apart, the same solution: 31 against 21 us for the contact wire's 5560 rows in cache).
    """
    u = fac.shape[1] - 1
    n = fac.shape[0] // 3
    x = np.empty(n)
    if u == 0:
        for j in range(n):
            x[j] = b[j] * fac[n + j, 0]
        return x
    top = min(u, n)
    for j in range(top):
        acc = b[j]
        for k in range(j):
            acc -= fac[j, u + k - j] * x[k]
        x[j] = acc * fac[n + j, u]
    # w7 = x[j - 1], w6 = x[j - 2], ..., w0 = x[j - 8]; those beyond u unused, the rows
    # beyond the window (u > 8) read from x (they were stored long before)
    w0 = w1 = w2 = w3 = w4 = w5 = w6 = w7 = 0.0
    for q in range(top):
        w0, w1, w2, w3, w4, w5, w6, w7 = w1, w2, w3, w4, w5, w6, w7, x[q]
    # (the two bands of this package's structures, u = 5 for the whole line and 3 for the
    # contact wire alone, by loops with constant offsets: the general loop's runtime u cost
    # the forward sweep 37 against 29 us on the main job's 11 120-DOF step matrix; their rows
    # scaled by r: x_j = b_j r_j - sum_k (U[k, j] r_j) x_k, the oldest row first)
    fixed = (u == 5 or u == 3) and n > 2 * u
    if fixed and u == 5:
        a0, a1, a2, a3, a4 = x[0], x[1], x[2], x[3], x[4]  # x[j - 5] .. x[j - 1]
        for j in range(5, n):
            f = fac[n + j]
            xj = b[j] * f[5] - f[0] * a0 - f[1] * a1 - f[2] * a2 - f[3] * a3 - f[4] * a4
            x[j] = xj
            a0, a1, a2, a3, a4 = a1, a2, a3, a4, xj
    elif fixed:
        a0, a1, a2 = x[0], x[1], x[2]
        for j in range(3, n):
            f = fac[n + j]
            xj = b[j] * f[3] - f[0] * a0 - f[1] * a1 - f[2] * a2
            x[j] = xj
            a0, a1, a2 = a1, a2, xj
    for j in range(n if fixed else top, n):
        f = fac[j]
        acc = b[j]
        for k in range(u - _WINDOW):
            acc -= f[k] * x[j - u + k]
        if u >= 8:
            acc -= f[u - 8] * w0
        if u >= 7:
            acc -= f[u - 7] * w1
        if u >= 6:
            acc -= f[u - 6] * w2
        if u >= 5:
            acc -= f[u - 5] * w3
        if u >= 4:
            acc -= f[u - 4] * w4
        if u >= 3:
            acc -= f[u - 3] * w5
        if u >= 2:
            acc -= f[u - 2] * w6
        acc -= f[u - 1] * w7
        xj = acc * fac[n + j, u]
        x[j] = xj
        w0, w1, w2, w3, w4, w5, w6, w7 = w1, w2, w3, w4, w5, w6, w7, xj
    if fixed:
        # backward row by row from the last, x_j = (z_j - sum_d U[j, j + d] x_{j + d}) /
        # U[j, j] with U[j, j + d] = fac[j + d, u - d], the terms from d = u down to 1: the
        # order in which the sweep by columns below subtracts them, the newest values in
        # registers; the sweep by columns chains every row through stores and loads of x (58
        # against 31 us backward on the main job's step matrix); past the last u rows from
        # the third block's scaled rows, x_j = z_j r_j - sum_d (U[j, j + d] r_j) x_{j + d}
        for j in range(n - 1, n - 1 - u, -1):
            acc = x[j]
            for d in range(n - 1 - j, 0, -1):
                acc -= fac[j + d, u - d] * x[j + d]
            x[j] = acc * fac[n + j, u]
        n2 = 2 * n
        if u == 5:
            c1, c2, c3, c4, c5 = x[n - 5], x[n - 4], x[n - 3], x[n - 2], x[n - 1]
            for j in range(n - 6, -1, -1):
                f = fac[n2 + j]
                xj = x[j] * f[5] - f[0] * c5 - f[1] * c4 - f[2] * c3 - f[3] * c2
                xj = xj - f[4] * c1
                x[j] = xj
                c5, c4, c3, c2, c1 = c4, c3, c2, c1, xj
        else:
            c1, c2, c3 = x[n - 3], x[n - 2], x[n - 1]
            for j in range(n - 4, -1, -1):
                f = fac[n2 + j]
                xj = x[j] * f[3] - f[0] * c3 - f[1] * c2 - f[2] * c1
                x[j] = xj
                c3, c2, c1 = c2, c1, xj
        return x
    for j in range(n - 1, top - 1, -1):
        f = fac[j]
        xj = x[j] * fac[n + j, u]
        x[j] = xj
        base = j - u
        for k in range(u):
            x[base + k] -= f[k] * xj
    for j in range(top - 1, -1, -1):
        xj = x[j] * fac[n + j, u]
        x[j] = xj
        for k in range(j):
            x[k] -= fac[j, u + k - j] * xj
    return x
