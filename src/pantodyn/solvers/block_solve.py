"""Solves with the block-diagonal base matrix of a Newmark step: structure and pantograph.

The base matrix blockdiag(A_s, A_p) (A_s = K + a0 M + a1 C of the structure, A_p the
pantograph's few DOFs) is factorised once per step length; :class:`BlockSolve` keeps the
solutions a regular step asks for again (unit vectors at the contact point's element, the
slack droppers' columns and their Woodbury systems), so that a step with a reused
factorisation does one triangular solve, for its load.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..linalg.banded import banded_cholesky_solver, structure_solver
from ..linalg.lowrank import LowRank

#: how many unit-vector solutions a factorisation keeps: the head runs forward along the line,
#: so only the DOFs of the last few elements are asked for again
_UNIT_CACHE_SIZE = 64
#: a reader touching more entries than this (the FE reader touches an element's four DOFs) is
#: solved directly, not combined from unit-vector solutions
_UNITS_PER_READER = 8


class BlockSolve:
    """Solves with blockdiag(A_s, A_p): A_s from :func:`structure_solver` (or its upper band
    form, factorised by banded Cholesky), A_p small dense.

    Keeps the solutions A_s^{-1} e_j for the few unit vectors the contact point touches (its
    element's DOFs) and A_s^{-1} B_i^T for the droppers that go slack, so that a time step with
    a reused factorisation does one triangular solve, for its load, and nothing else.
    """

    def __init__(
        self,
        A_s,
        A_p: np.ndarray,
        banded: np.ndarray | None = None,
        n_s=None,
        reused: bool = True,
    ):
        if banded is not None:
            self.ns = int(n_s)
            self.solve_s = banded_cholesky_solver(banded)
        else:
            self.ns = A_s.shape[0]
            self.solve_s = structure_solver(A_s)
        #: unit-vector solutions pay off only with a sparse (FE) structure block and a
        #: factorisation that is reused (not the one-off ones of the pieces events cut)
        self._units_pay = reused and (banded is not None or sp.issparse(A_s))
        self._reused = reused
        # the pantograph block has at most a few rows: an explicit inverse is the cheapest
        self._inv_p = np.linalg.inv(A_p) if A_p.size else None
        self._units: dict = {}
        self._blocks: dict = {}
        self._slack_sets: dict = {}
        self._droppers: dict = {}

    def __call__(self, b: np.ndarray) -> np.ndarray:
        out = np.empty_like(b, dtype=float)
        out[: self.ns] = self.solve_s(b[: self.ns])
        if self._inv_p is not None:
            out[self.ns :] = self._inv_p @ b[self.ns :]
        return out

    def solve_p(self, b: np.ndarray) -> np.ndarray:
        return self._inv_p @ b

    def local(self, rows: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """A_s^{-1} b for b with entries ``weights`` at ``rows`` (a contact-wire reader)."""
        # (a dense reader, e.g. the Craig-Bampton coordinates' sparse matrices: one solve)
        if not self._units_pay or len(rows) > _UNITS_PER_READER:
            b = np.zeros(self.ns)
            b[rows] = weights
            return self.solve_s(b)
        key = tuple(rows.tolist())
        block = self._blocks.get(key)
        if block is None:
            if len(self._blocks) >= _UNIT_CACHE_SIZE // 4:
                del self._blocks[next(iter(self._blocks))]
            # column-major: the product with the weights is then one contiguous BLAS pass
            block = self._blocks[key] = np.array([self._unit(r) for r in key]).T
        return block @ weights

    def _unit(self, r: int) -> np.ndarray:
        col = self._units.get(r)
        if col is None:
            if len(self._units) >= _UNIT_CACHE_SIZE:
                del self._units[next(iter(self._units))]
            e = np.zeros(self.ns)
            e[r] = 1.0
            col = self._units[r] = self.solve_s(e)
        return col

    def dropper_columns(self, idx: np.ndarray, dropper_rows) -> np.ndarray:
        """(n_s, len(idx)): A_s^{-1} B_i^T for the droppers i in idx."""
        cols = []
        for i in idx.tolist():
            col = self._droppers.get(i)
            if col is None:
                c, v = dropper_rows[i]
                b = np.zeros(self.ns)
                b[c] = v
                col = self.solve_s(b)
                if self._reused:
                    self._droppers[i] = col
            cols.append(col)
        return np.array(cols).T  # (n_s, k), column-major

    def slack_system(self, idx: np.ndarray, dropper_rows, stiffness: np.ndarray):
        """The Woodbury pieces of the slack droppers ``idx`` (rank-one stiffness terms
        ``k_i B_i^T B_i``), kept per set of slack droppers while this factorisation is reused
        (the set changes rarely from step to step).

        Returns
        -------
        Z : (n_s, k) — A_s^{-1} B_i^T
        cols : (p,) int, Wt : (k, p) — ``W^T x = Wt @ x[cols]`` (W^T = k_i B_i)
        S_inv : (k, k) — (I + W^T Z)^{-1}
        """
        key = tuple(idx.tolist())
        got = self._slack_sets.get(key)
        if got is None:
            Z = self.dropper_columns(idx, dropper_rows)
            cols = np.unique(np.concatenate([dropper_rows[i][0] for i in key]))
            Wt = np.zeros((len(key), len(cols)))
            for j, i in enumerate(key):
                c, v = dropper_rows[i]
                Wt[j, np.searchsorted(cols, c)] = stiffness[i] * v
            S_inv = np.linalg.inv(np.eye(len(key)) + Wt @ Z[cols])
            got = (Z, cols, Wt, S_inv)
            if self._reused:
                if len(self._slack_sets) >= _UNIT_CACHE_SIZE:  # oldest first out
                    del self._slack_sets[next(iter(self._slack_sets))]
                self._slack_sets[key] = got
        return got

    def lowrank_columns(self, lr: LowRank, dropper_rows) -> np.ndarray:
        """A^{-1} L for the low-rank terms' left vectors, dropper columns from the cache."""
        cols = []
        for key, left in zip(lr.keys, lr.left, strict=True):
            if isinstance(key, tuple) and key[0] == "dropper":
                col = np.zeros(len(left))
                col[: self.ns] = self.dropper_columns(np.array([key[1]]), dropper_rows)[:, 0]
                cols.append(col)
            else:
                cols.append(self(left))
        return np.stack(cols, axis=1) if cols else np.zeros((len(lr.R), 0))
