"""Slack droppers in the compiled step: which are slack (static elongation + B s < 0), the
preload change of the slack ones on the right-hand side, and the Woodbury pieces of their
rank-one stiffness change k_i B_i^T B_i (k_i = k_t (rho - 1)), the regular step's set cached.

A dropper's row B_i (m,) is dense on the modal structure; on the FE one it has two nonzeros
(its ends' vertical DOFs), and its products and updates go through its CSR row (``Bp, Bj,
Bv``; :func:`_row_dot`, :func:`_row_sub`) instead of passes over m entries."""

from __future__ import annotations

import numpy as np

from .band import (
    _copy,
    _count,
    _dot,
    _equal,
    _rows_dot,
    _rows_times,
    _scaled_dot,
    _small_inv,
)
from .bordered import _ROWSB, _solve, _span_rows_times
from .jit import inlined, kernel


@kernel
def _row_dot(i, x, scale, B, Bp, Bj, Bv):
    """(scale B_i) . x: modal (``Bp`` empty), dense; FE, over B_i's CSR row."""
    if Bp.shape[0] == 0:
        return _dot(B[i], x) if scale == 1.0 else _scaled_dot(scale, B[i], x)
    acc = 0.0
    for q in range(Bp[i], Bp[i + 1]):
        acc += (scale * Bv[q]) * x[Bj[q]]
    return acc


@kernel
def _row_sub(y, c, i, B, Bp, Bj, Bv):
    """y -= c B_i in place (FE: at B_i's nonzeros only; elsewhere the pass would subtract 0)."""
    if Bp.shape[0] == 0:
        Bi = B[i]
        for j in range(y.shape[0]):
            y[j] -= c * Bi[j]
        return
    for q in range(Bp[i], Bp[i + 1]):
        y[Bj[q]] -= c * Bv[q]


@kernel
def _wt_times(slack, kslack, Wt, x, B, Bp, Bj, Bv):
    """Wt x (k,) for the Woodbury pieces' Wt (k, m) = k_i B_i of the slack droppers, in their
    order: modal, a dot product per row; FE, the CSR rows."""
    if Bp.shape[0] == 0:
        return _rows_dot(Wt, x)
    out = np.empty(Wt.shape[0])
    j = 0
    for i in range(slack.shape[0]):
        if slack[i]:
            out[j] = _row_dot(i, x, kslack[i], B, Bp, Bj, Bv)
            j += 1
    return out


@kernel
def _slack_system(
    slack, regular, fac, B, kslack, cache_key, cache_n, Zc, Wtc, Sc, Sinvc, arrow, fbd
):
    """The Woodbury pieces of the slack droppers (_BlockSolve.slack_system), one row per
    dropper: Z (k, m) = A^-1 B_i, Wt (k, m) = k_i B_i, S = I + Wt Z^T and its inverse.
    The last set of the regular step is kept in the cache arrays."""
    k = _count(slack)
    if regular and cache_n[0] == k and _equal(cache_key, slack):
        return Zc[:k], Wtc[:k], Sc[: k * k].reshape(k, k), Sinvc[: k * k].reshape(k, k)
    if regular:
        Z, Wt = Zc[:k], Wtc[:k]
    else:
        Z, Wt = np.empty((k, B.shape[1])), np.empty((k, B.shape[1]))
    j = 0
    for i in range(slack.shape[0]):  # row j: the j-th slack dropper i
        if not slack[i]:
            continue
        _copy(Z[j], _solve(fac, B[i], arrow, fbd))
        Bi, Wtj, ki = B[i], Wt[j], kslack[i]
        for q in range(Bi.shape[0]):
            Wtj[q] = ki * Bi[q]
        j += 1
    S = np.empty((k, k))
    for i in range(k):  # I + Wt Z^T
        for q in range(k):
            S[i, q] = (1.0 if i == q else 0.0) + _dot(Wt[i], Z[q])
    S_inv = _small_inv(S)
    if regular:
        _copy(Sc[: k * k], S.reshape(k * k))
        _copy(Sinvc[: k * k], S_inv.reshape(k * k))
        for q in range(slack.shape[0]):
            cache_key[q] = slack[q]
        cache_n[0] = k
        return Zc[:k], Wtc[:k], Sc[: k * k].reshape(k, k), Sinvc[: k * k].reshape(k, k)
    return Z, Wt, S, S_inv


@kernel
def _dropper_slack(s, e0, B, Bp, Bj, Bv, arrow):
    """Dropper i slack: static elongation + (B s)_i < 0 (Solver.dropper_slack); modal, a dense
    product (n_droppers, m) by m, the largest single cost of a step; FE, sparse (B's
    CSR form ``Bp, Bj, Bv``); the Craig-Bampton coordinates (``arrow`` not None), by span
    (:func:`~.bordered._span_rows_times`)."""
    if arrow is None:
        return (e0 + _rows_times(B, Bp, Bj, Bv, s)) < 0.0
    return (e0 + _span_rows_times(arrow[_ROWSB], s)) < 0.0


@inlined
def _slack_preload(rhs, slack, kslack, e0, B, Bp, Bj, Bv):
    """rhs less the slack droppers' preload change sum_i k_i e_i B_i, in place."""
    for i in range(slack.shape[0]):
        if slack[i]:
            _row_sub(rhs, kslack[i] * e0[i], i, B, Bp, Bj, Bv)
