"""The banded Cholesky factorisation and its solve, for numba (LAPACK's pbtrf and pbtrs,
unblocked: the bands are a few DOFs wide): :func:`banded_cholesky` and
:func:`banded_cholesky_of_sum` (a step's matrix K + a0 M + a1 C factorised without forming
the sum), :func:`banded_solve`. The matrix in LAPACK's upper band form (u + 1, n), as
:mod:`.band`'s products take it; the factor in three blocks of n rows (U, the forward and
the backward sweep's rows scaled by 1 / U_jj); for a band of 0 the solve is the elementwise
product with the inverse diagonal, to the last bit what the modal loop always did.
"""

from __future__ import annotations

import numpy as np

from .jit import entry, inlined

#: the rows the forward substitution keeps in registers (:func:`banded_solve`)
_WINDOW = 8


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
