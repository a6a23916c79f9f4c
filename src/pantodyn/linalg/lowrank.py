"""Low-rank terms on top of a constant block-diagonal system.

The coupled catenary-pantograph equations in the solver coordinates Q = [s; y_pan] read

    (M_b + sum_k l_k rM_k^T) Q'' + (C_b + sum_k l_k rC_k^T) Q' + (K_b + sum_k l_k rK_k^T) Q = R

where the base matrices M_b, C_b, K_b are constant (catenary block, pantograph block) and the
moving contact point, the pantograph coupling and the slack droppers add a few rank-one terms
``l r^T`` that change from step to step. Terms are grouped by their left vector, so the rank is
the number of distinct left vectors (3 to 5 plus the slack droppers). Systems are then solved
with the base factorisation and the Sherman-Morrison-Woodbury formula.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class LowRank:
    """Rank-one terms grouped by left vector, and the load vector R (all length n_Q)."""

    n: int
    R: np.ndarray = None
    keys: list = field(default_factory=list)
    left: list = field(default_factory=list)
    rM: list = field(default_factory=list)
    rC: list = field(default_factory=list)
    rK: list = field(default_factory=list)

    def __post_init__(self):
        if self.R is None:
            self.R = np.zeros(self.n)

    def add(self, key, left, rM=None, rC=None, rK=None) -> None:
        """Add ``left rM^T`` to M, ``left rC^T`` to C, ``left rK^T`` to K (None: nothing)."""
        try:
            i = self.keys.index(key)
        except ValueError:
            self.keys.append(key)
            self.left.append(left)
            self.rM.append(None)
            self.rC.append(None)
            self.rK.append(None)
            i = len(self.keys) - 1
        for store, r in ((self.rM, rM), (self.rC, rC), (self.rK, rK)):
            if r is not None:
                store[i] = r if store[i] is None else store[i] + r

    def apply(self, which: str, v: np.ndarray) -> np.ndarray:
        """(sum_k l_k r_k^T) v for which in 'M', 'C', 'K'."""
        rs = {"M": self.rM, "C": self.rC, "K": self.rK}[which]
        out = np.zeros(self.n)
        for left, r in zip(self.left, rs, strict=True):
            if r is None:
                continue
            c = r @ v
            if c != 0.0:
                out += c * left
        return out

    def matrices(self, cM: float, cC: float, cK: float):
        """Left vectors L (n, k) and right vectors W (n, k) of cM*M + cC*C + cK*K terms."""
        if not self.left:
            return np.zeros((self.n, 0)), np.zeros((self.n, 0))
        L = np.stack(self.left, axis=1)
        W = np.zeros((self.n, len(self.left)))
        for j, rs in enumerate(zip(self.rM, self.rC, self.rK, strict=True)):
            for c, r in zip((cM, cC, cK), rs, strict=True):
                if r is not None and c != 0.0:
                    W[:, j] += c * r
        return L, W


def woodbury_solve(base_solve, L: np.ndarray, W: np.ndarray, rhs: np.ndarray, Z=None):
    """Solve (A + L W^T) x = rhs given ``base_solve(b) = A^{-1} b`` (b may be 2-D).

    ``Z = A^{-1} L`` may be passed when known (cached columns).
    """
    x0 = base_solve(rhs)
    if L.shape[1] == 0:
        return x0
    if Z is None:
        Z = base_solve(L)
    S = np.eye(L.shape[1]) + W.T @ Z
    return x0 - Z @ np.linalg.solve(S, W.T @ x0)
