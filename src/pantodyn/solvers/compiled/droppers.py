"""Slack droppers in the compiled step: which are slack (static elongation + B s < 0), the
preload change of the slack ones on the right-hand side, and the Woodbury pieces of their
rank-one stiffness change k_i B_i^T B_i (k_i = k_t (rho - 1)), the regular step's set cached."""

from __future__ import annotations

import numpy as np

from .band import _copy, _count, _equal, _rows_times, banded_solve
from .jit import inlined, kernel


@kernel
def _slack_system(slack, regular, fac, B, kslack, cache_key, cache_n, Zc, Wtc, Sc, Sinvc):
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
        _copy(Z[j], banded_solve(fac, B[i]))
        Bi, Wtj, ki = B[i], Wt[j], kslack[i]
        for q in range(Bi.shape[0]):
            Wtj[q] = ki * Bi[q]
        j += 1
    S = np.dot(Wt, Z.T)
    for i in range(k):  # I + Wt Z^T, elementwise as np.eye(k) + ... would
        for q in range(k):
            S[i, q] = (1.0 if i == q else 0.0) + S[i, q]
    S_inv = np.ascontiguousarray(np.linalg.inv(S))
    if regular:
        _copy(Sc[: k * k], S.reshape(k * k))
        _copy(Sinvc[: k * k], S_inv.reshape(k * k))
        for q in range(slack.shape[0]):
            cache_key[q] = slack[q]
        cache_n[0] = k
        return Zc[:k], Wtc[:k], Sc[: k * k].reshape(k, k), Sinvc[: k * k].reshape(k, k)
    return Z, Wt, S, S_inv


@kernel
def _dropper_slack(s, e0, B, Bp, Bj, Bv):
    """Dropper i slack: static elongation + (B s)_i < 0 (Solver.dropper_slack); modal, one
    BLAS product (n_droppers, m) by m, the largest single cost of a step; FE, sparse (B's
    CSR form ``Bp, Bj, Bv``)."""
    return (e0 + _rows_times(B, Bp, Bj, Bv, s)) < 0.0


@inlined
def _slack_preload(rhs, slack, kslack, e0, B):
    """rhs less the slack droppers' preload change sum_i k_i e_i B_i, in place."""
    for i in range(slack.shape[0]):
        if not slack[i]:
            continue
        c = kslack[i] * e0[i]
        Bi = B[i]
        for j in range(rhs.shape[0]):
            rhs[j] -= c * Bi[j]
