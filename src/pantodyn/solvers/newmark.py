r"""Implicit Newmark time integration of the coupled system (any Structure).

Newmark's family (Newmark 1959; Hughes, *The Finite Element Method*, 2000, sec. 9.1):

.. math::
    Q_{n+1} = Q_n + h\dot Q_n + h^2[(\tfrac12-\beta)\ddot Q_n + \beta \ddot Q_{n+1}], \qquad
    \dot Q_{n+1} = \dot Q_n + h[(1-\gamma)\ddot Q_n + \gamma \ddot Q_{n+1}]

with the equations of motion satisfied at t_{n+1}. beta = 1/4, gamma = 1/2 (average
acceleration, the default) is unconditionally stable for linear systems, second-order accurate
and adds no numerical damping; gamma > 1/2 damps high frequencies at the cost of first-order
accuracy. The time-varying coupling terms are evaluated at t_{n+1}. Each step solves
``(K + a0 M + a1 C) Q = rhs`` with the constant base matrix factorised once per step size and
the moving-contact and slack-dropper terms added by the Woodbury formula; the set of slack
droppers (and, for penalty contact, whether the head touches) is iterated to consistency.

HHT-alpha (Hilber, Hughes & Taylor 1977; Hughes 2000, sec. 9.3), ``integrator="hht-alpha"``:
the same update formulas with beta = (1 - alpha)^2 / 4, gamma = 1/2 - alpha, -1/3 <= alpha <= 0,
and the equations of motion

.. math::
    M \ddot Q_{n+1} + (1+\alpha)\,r_{n+1} - \alpha\, r_n = 0, \qquad
    r = C\dot Q + K Q - F

in which r holds every non-inertial force (structure, pantograph, slack droppers, contact
force, loads), each at its own instant (the previous step's with the previous step's contact
point, contact state and slack set, read from the State the step starts from). Divided by
(1 + alpha), a step solves ``(K + a1 C + a0/(1+alpha) M) Q = rhs`` (the same matrix as
a0 M + (1+alpha)(a1 C + K) up to the factor 1 + alpha, so the low-rank terms of stiffness and
damping keep their scale and only the inertia is divided), with
``alpha/(1+alpha) r_n`` added to the right-hand side. It is second-order accurate and damps
high frequencies (spectral radius (1 + alpha)/(1 - alpha) at omega h -> infinity); alpha = 0
is the trapezoidal rule. The consistent accelerations of a state (start, events, node
crossings) are the equations at one instant, as for Newmark.
"""

from __future__ import annotations

import bisect
from dataclasses import replace

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..contact.penalty import PenaltyContact
from .base import SimulationError, Solver, State
from .lowrank import LowRank, woodbury_solve
from .structure import matvec


def _banded_upper(A: sp.spmatrix):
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
        if abs(A - A.T).max() <= 1e-12 * abs(A).max():
            ab = _banded_upper(A)
            if ab.shape[0] <= 64:
                try:
                    return _banded_cholesky_solver(ab)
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


def _common_band(K, M, C):
    """Upper band forms of K, M, C with one band width, if all are sparse, symmetric and
    narrow-banded (the FE matrices); else None."""
    mats = (K, M, C)
    if not all(sp.issparse(A) for A in mats):
        return None
    for A in mats:
        A = sp.csr_matrix(A)
        if A.nnz and abs(A - A.T).max() > 1e-12 * abs(A).max():
            return None
    forms = [_banded_upper(sp.csr_matrix(A)) for A in mats]
    u = max(f.shape[0] for f in forms)
    if u > 64:
        return None
    out = []
    for f in forms:
        g = np.zeros((u, f.shape[1]))
        g[u - f.shape[0] :] = f
        out.append(g)
    return tuple(out)


def _common_diagonal(K, M, C):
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


def _banded_cholesky_solver(ab: np.ndarray):
    cb = sla.cholesky_banded(ab, lower=False, check_finite=False)
    # LAPACK's pbtrs directly: scipy's cho_solve_banded wrapper costs as much as the solve
    pbtrs = sla.get_lapack_funcs("pbtrs", (cb,))

    def solve(b):
        x, info = pbtrs(cb, b, lower=0)
        if info != 0:  # pragma: no cover - only on a malformed call
            raise ValueError(f"LAPACK pbtrs failed (info = {info})")
        return x

    return solve


#: how many unit-vector solutions a factorisation keeps: the head runs forward along the line,
#: so only the DOFs of the last few elements are asked for again
_UNIT_CACHE_SIZE = 64


class _BlockSolve:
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
            self.solve_s = _banded_cholesky_solver(banded)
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
        if not self._units_pay:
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


class NewmarkSolver(Solver):
    """Implicit Newmark (or HHT-alpha) on the structure's coordinates (FE or modal).

    Parameters
    ----------
    beta, gamma : float — Newmark's parameters (integrator 'newmark')
    lagrange : bool — compatibility by a Lagrange multiplier (True) or by elimination
    integrator : 'newmark' or 'hht-alpha'
    alpha : float — HHT's alpha in [-1/3, 0] (integrator 'hht-alpha'; beta and gamma are then
        (1 - alpha)^2 / 4 and 1/2 - alpha, the arguments beta and gamma are not used)
    """

    name = "newmark"

    def __init__(
        self,
        *args,
        beta: float = 0.25,
        gamma: float = 0.5,
        lagrange: bool = True,
        integrator: str = "newmark",
        alpha: float = -0.05,
        **kwargs,
    ):
        super().__init__(*args, **kwargs)
        #: compatibility by a Lagrange multiplier (True) or by the seed's elimination (False)
        self.lagrange = bool(lagrange) and self._compat
        if integrator not in ("newmark", "hht-alpha"):
            raise ValueError(f"integrator = {integrator!r}: allowed 'newmark', 'hht-alpha'")
        self.integrator = integrator
        self.hht = integrator == "hht-alpha"
        if self.hht:
            alpha = float(alpha)
            if not -1.0 / 3.0 <= alpha <= 0.0:
                raise ValueError(f"HHT alpha = {alpha:g}: must lie in [-1/3, 0]")
            self.alpha = alpha
            beta, gamma = (1.0 - alpha) ** 2 / 4.0, 0.5 - alpha
        else:
            self.alpha = 0.0
        #: HHT's weights in the divided form: the inertia's 1/(1+alpha), r_n's alpha/(1+alpha)
        self._kappa = 1.0 / (1.0 + self.alpha)
        self._w = self.alpha / (1.0 + self.alpha)
        self.beta, self.gamma = float(beta), float(gamma)
        self._base_cache: dict = {}
        self._mass_cache: dict = {}
        st = self.structure
        self._M_s_solve = _BlockSolve(st.M, np.zeros((0, 0)))
        self._band = _common_band(st.K, st.M, st.C)
        #: the diagonals of M, C, K when all three are diagonal (a modal basis), else None
        self._diagonals = _common_diagonal(st.K, st.M, st.C)
        self._all_dofs = np.arange(self.pan.n)
        self._pan_blocks: dict = {}
        self._coef_cache: dict = {}
        self._mass_all = self._mass_base(self._all_dofs)
        self._M_times, self._C_times, self._K_times = (matvec(A) for A in (st.M, st.C, st.K))
        self.max_constraint_drift = 0.0  # [m] largest drift removed by the projection
        self._g_p = None  # the contact force's direction on the pantograph (_head_share)

    # -- matrices ---------------------------------------------------------------------------
    def _pan_block(self, dofs):
        key = tuple(dofs)
        if key not in self._pan_blocks:
            p = self.pan
            ix = np.ix_(dofs, dofs)
            self._pan_blocks[key] = p.mass[dofs], p.damping[ix], p.stiffness[ix]
        return self._pan_blocks[key]

    def _coefficients(self, h: float):
        got = self._coef_cache.get(h)
        if got is None:
            got = self._coef_cache[h] = self._newmark_coefficients(h)
        return got

    def _newmark_coefficients(self, h: float):
        b, g = self.beta, self.gamma
        a0 = 1.0 / (b * h * h)
        a1 = g / (b * h)
        a2 = 1.0 / (b * h)
        a3 = 1.0 / (2 * b) - 1.0
        a4 = g / b - 1.0
        a5 = h * (g / (2 * b) - 1.0)
        return a0, a1, a2, a3, a4, a5

    def _step_length(self, h: float) -> float:
        """The step length the Newmark coefficients and the factorisation use: the regular
        step ``dt`` when h is dt up to the round-off of the time that ends it (t + dt - t
        differs from dt by ~eps t / dt relatively, 1e-12 late in a run), else h."""
        return self.dt if abs(h - self.dt) <= 1e-9 * self.dt else h

    def _base(self, h: float, dofs: np.ndarray) -> _BlockSolve:
        """Factorised K + a0 M + a1 C (HHT-alpha: K + a1 C + a0/(1+alpha) M): kept for the
        regular step, made afresh for the pieces that node crossings and contact events cut
        (cheap for the banded FE matrices)."""
        regular = h == self.dt
        key = tuple(dofs)
        if regular and key in self._base_cache:
            return self._base_cache[key]
        a0, a1, *_ = self._coefficients(h)
        if self.hht:  # (a0 M + (1+alpha)(a1 C + K)) / (1+alpha)
            a0 = a0 * self._kappa
        st = self.structure
        m, c, k = self._pan_block(dofs)
        A_p = k + a0 * np.diag(m) + a1 * c
        if self._band is not None:
            abK, abM, abC = self._band
            solver = _BlockSolve(
                None, A_p, banded=abK + a0 * abM + a1 * abC, n_s=st.n, reused=regular
            )
        elif self._diagonals is not None:
            dK, dM, dC = self._diagonals
            solver = _BlockSolve(dK + a0 * dM + a1 * dC, A_p, reused=regular)
        else:
            solver = _BlockSolve(st.K + a0 * st.M + a1 * st.C, A_p, reused=regular)
        if regular:
            self._base_cache[key] = solver
        return solver

    def _mass_base(self, dofs: np.ndarray) -> _BlockSolve:
        key = tuple(dofs)
        if key not in self._mass_cache:
            self._mass_cache[key] = _BlockSolve(self.structure.M, np.diag(self.pan.mass[dofs]))
        return self._mass_cache[key]

    def _structure_mass_solve(self, b: np.ndarray) -> np.ndarray:
        return self._M_s_solve(b)

    def _apply_base(self, which: str, v: np.ndarray, dofs) -> np.ndarray:
        ns = self.structure.n
        m, c, k = self._pan_block(dofs)
        times_s = {"M": self._M_times, "C": self._C_times, "K": self._K_times}[which]
        out = np.empty(len(v))
        out[:ns] = times_s(v[:ns])
        out[ns:] = m * v[ns:] if which == "M" else {"C": c, "K": k}[which] @ v[ns:]
        return out

    def _terms(self, cp, dofs, in_contact: bool, slack, inertia_scale: float = 1.0) -> LowRank:
        lr = LowRank(self.structure.n + len(dofs))
        if inertia_scale == 1.0:
            self.law.add_terms(lr, cp, self.pan, self.structure.n, in_contact)
        else:
            self.law.add_terms(lr, cp, self.pan, self.structure.n, in_contact, inertia_scale)
        self.slack_terms(lr, slack)
        return lr

    def _hht_forces(self, state: State, element=None, wp=None):
        """HHT's previous-step forces r_n = C Q' + K Q - F of the full coupled system at
        ``state``, the contact force as an external force (+n F on the wire, -(1 - c) F on the
        head) and the slack droppers of ``state.slack``, less the structure's C s' (the caller
        folds it into its C product: one sparse product per step instead of two).

        Returns
        -------
        r_s : (n_s,) — K s + sum_slack k_i (B_i s + e_i) B_i^T - n F
        r_p : (n_p,) — C_p y' + K_p y - f_p + (1 - c) F e_0 (every pantograph mass)
        """
        s = state.s
        r_s = np.array(self._K_times(s), dtype=float)
        for i in np.flatnonzero(state.slack).tolist():
            cols, vals = self.dropper_rows[i]
            k = self._slack_stiffness[i] * (vals @ s[cols] + self._static_elongation[i])
            r_s[cols] += k * vals
        force = float(state.force)
        if force != 0.0:
            # n is continuous across nodes: the element of the piece reads it at its start
            if wp is None:
                wp = self.wire_point(state.t, element)
            r_s[wp.rows] -= force * wp.weights[0]
        pan = self.pan
        r_p = pan.damping @ state.yd + pan.stiffness @ state.y - pan.force
        r_p[0] += self.law.head_share * force
        return r_s, r_p

    def _pack(self, state: State, dofs):
        return (
            np.concatenate([state.s, state.y[dofs]]),
            np.concatenate([state.sd, state.yd[dofs]]),
            np.concatenate([state.sdd, state.ydd[dofs]]),
        )

    def _unpack(self, t, cp, Q, Qd, Qdd, dofs, in_contact, slack) -> State:
        ns = self.structure.n
        s, sd, sdd = Q[:ns], Qd[:ns], Qdd[:ns]
        y, yd, ydd, force = self.law.pantograph_state(
            cp, self.pan, s, sd, sdd, Q[ns:], Qd[ns:], Qdd[ns:], in_contact
        )
        return State(
            t=t,
            s=s,
            sd=sd,
            sdd=sdd,
            y=y,
            yd=yd,
            ydd=ydd,
            force=force,
            in_contact=in_contact,
            slack=slack,
        )

    # -- the two operations the loop needs ---------------------------------------------------
    # -- compatibility contact as a constraint: Lagrange multiplier at acceleration level ------
    #
    # Written on the sparse contact reader (WirePoint: the contact wire's displacement, slope
    # and curvature as weights on a few coordinates of s) and on the factorisation's cached
    # unit-vector and dropper solutions: a regular step costs one triangular solve. In
    # Q = [s; y] the constraint reads ka.Q'' + kv.Q' + kp.Q = d with ka = [-n; e_0],
    # kv = [-2v n'; 0], kp = [-v^2 n''; 0], d = v^2 z_s'', and the contact force acts along
    # Gc = [n; g_p] (g_p: the head's share, -1 on the head).
    def _head_share(self) -> np.ndarray:
        """Pantograph part of the contact force's direction Gc: -(1 - c) on the head, c the
        law's vertical friction factor (the multiplier is the contact force itself)."""
        if self._g_p is None:  # the same every step: made once
            self._g_p = np.zeros(self.pan.n)
            self._g_p[0] = -self.law.head_share
        return self._g_p

    def _slack_load(self, rhs_s: np.ndarray, slack_idx: np.ndarray) -> np.ndarray:
        """rhs_s less the slack droppers' preload change, sum_i k_i e_i B_i^T (a copy)."""
        rhs = rhs_s.copy()
        for i in slack_idx.tolist():
            cols, vals = self.dropper_rows[i]
            rhs[cols] -= self._slack_stiffness[i] * self._static_elongation[i] * vals
        return rhs

    def _project(self, wp, s, sd, y, yd) -> float:
        """Put position and velocity back on the constraint, weighted by the mass (so the
        light wire takes most of the correction and the head's momentum is barely touched);
        in place; returns the drift removed [m]."""
        r, (n, n1, _) = wp.rows, wp.weights
        # along M^-1 Gc, the direction the contact force itself moves things in: the head's
        # inverse mass counts with its share (1 - c) of the force
        head = self.law.head_share / self.pan.mass[0]
        Minv_n = self._mass_all.local(r, n)
        den = float(n @ Minv_n[r]) + head
        g = y[0] - wp.zs - n @ s[r]
        s += Minv_n * (g / den)
        y[0] -= g * head / den
        gd = yd[0] - (self.v * wp.zs1 + self.v * (n1 @ s[r]) + n @ sd[r])
        sd += Minv_n * (gd / den)
        yd[0] -= gd * head / den
        return abs(float(g))

    def _accelerations_lagrange(self, state: State, element=None) -> State:
        pan, v = self.pan, self.v
        wp = self.wire_point(state.t, element)
        r, (n, n1, n2) = wp.rows, wp.weights
        solve = self._mass_all
        slack_idx = np.flatnonzero(state.slack)
        # what the mass must accelerate: R - C Q' - K Q, with the slack droppers' terms
        rhs_s = self._slack_load(-self._C_times(state.sd) - self._K_times(state.s), slack_idx)
        for i in slack_idx.tolist():
            cols, vals = self.dropper_rows[i]
            rhs_s[cols] -= self._slack_stiffness[i] * (vals @ state.s[cols]) * vals
        rhs_p = pan.force - pan.damping @ state.yd - pan.stiffness @ state.y
        x0_s, x1_s = solve.solve_s(rhs_s), solve.local(r, n)
        x0_p, x1_p = solve.solve_p(rhs_p), solve.solve_p(self._head_share())
        # ka.Q'' = d - kv.Q' - kp.Q with Q'' = x0 + lam x1
        rest = v * v * wp.zs2 + 2.0 * v * (n1 @ state.sd[r]) + v * v * (n2 @ state.s[r])
        ka_x0 = x0_p[0] - n @ x0_s[r]
        ka_x1 = x1_p[0] - n @ x1_s[r]
        lam = (rest - ka_x0) / ka_x1
        return replace(
            state,
            sdd=x0_s + lam * x1_s,
            ydd=x0_p + lam * x1_p,
            force=float(lam),
            in_contact=True,
        )

    def _step_lagrange(self, state: State, h: float, element=None) -> State:
        r"""One step with the contact force as a Lagrange multiplier lambda = F_c.

        Newmark: the constraint at acceleration level at t_{n+1} (``ka.Q'' + kv.Q' + kp.Q =
        d``) and ``M Q'' + C Q' + K Q = F + Gc lambda`` at t_{n+1}; with Q'' = a0 Q - hM,
        Q' = a1 Q - hC both are linear in (Q, lambda): Q = x0 + lambda x1, one Schur
        complement.

        HHT-alpha. The contact force is a force of the coupled system like the others, so it
        is weighted like them. With r = C Q' + K Q - F (slack droppers included) the step's
        equations are

        .. math::
            M \ddot Q_{n+1} + (1+\alpha)(r_{n+1} - G_{n+1}\lambda_{n+1})
                - \alpha (r_n - G_n \lambda_n) = 0,

        G = Gc = [n; -(1 - c) e_0] at each instant's contact point. Inserting
        Q'' = a0 Q - hM, Q' = a1 Q - hC and dividing by (1 + alpha), w = alpha/(1 + alpha):

        .. math::
            (K + a_1 C + \tfrac{a_0}{1+\alpha} M) Q_{n+1}
              = \tfrac{1}{1+\alpha} M h_M + C h_C + F_{n+1} + G_{n+1}\lambda_{n+1}
                + w (r_n - G_n\lambda_n),

        the Newmark system with the inertia divided by 1 + alpha and a known load added:
        lambda_{n+1} enters with the same vector G_{n+1} and coefficient 1, so x1 (and the
        cached unit-vector solutions behind it) is Newmark's and x0 takes the extra load.
        The previous terms come from ``state`` (its s, s', y, y', slack set and force
        lambda_n: :meth:`_hht_forces`), which is what a piece cut by an event starts from.

        The constraint. HHT's equations are, to second order, the equations of motion at
        t_{n+1+alpha} = t_{n+1} + alpha h with the acceleration Q''_{n+1} standing for
        Q''(t_{n+1+alpha}) (the forces' weighted mean is their value there); Q_{n+1} and
        Q'_{n+1} are second-order values at t_{n+1}. Imposing ka.Q'' + kv.Q' + kp.Q = d at
        t_{n+1} with Q''_{n+1} would mix the two instants, an O(alpha h) error in lambda (a
        first-order force: measured on the two-span catenary, 20 Hz force against a fine-step
        reference, ratios 3.1, 2.7, 2.7 per halving). It is therefore imposed at t_{n+1+alpha}
        as well, every time-dependent term weighted like the forces (ka = [-n; e_0] moves with
        the contact point):

        .. math::
            [(1+\alpha) k_{a,n+1} - \alpha k_{a,n}] \cdot \ddot Q_{n+1}
              + (1+\alpha)(k_v \cdot \dot Q + k_p \cdot Q - d)_{n+1}
              - \alpha (k_v \cdot \dot Q + k_p \cdot Q - d)_n = 0,

        still one linear equation in Q_{n+1} (the ratios become 3.9, 4.0, 4.2). Position and
        velocity are then projected onto the constraint at t_{n+1} as for Newmark. The force
        reported is lambda_{n+1} (a second-order value at t_{n+1}); the combination
        (1 + alpha) lambda_{n+1} - alpha lambda_n is what acts in the step's equations.
        """
        pan, v = self.pan, self.v
        t1 = state.t + h
        h = self._step_length(h)
        a0, a1, a2, a3, a4, a5 = self._coefficients(h)
        wp = self.wire_point(t1, element)
        r, (n, n1, n2) = wp.rows, wp.weights
        solve = self._base(h, self._all_dofs)
        s, sd, sdd, y, yd, ydd = state.s, state.sd, state.sdd, state.y, state.yd, state.ydd
        # Newmark: Q'' = a0 Q - hM, Q' = a1 Q - hC
        hM_s, hC_s = a0 * s + a2 * sd + a3 * sdd, a1 * s + a4 * sd + a5 * sdd
        hM_p, hC_p = a0 * y + a2 * yd + a3 * ydd, a1 * y + a4 * yd + a5 * ydd
        if self.hht:
            # inertia / (1 + alpha), alpha / (1 + alpha) (r_n - G_n lambda_n) on the right
            kap, w = self._kappa, self._w
            if element is None:  # a step called on its own: wp's element, the one under t1
                xs = self._node_x
                e1 = bisect.bisect_right(xs, self.x_start + v * t1) - 1
                element = min(max(e1, 0), len(xs) - 2)
            wp0 = self.wire_point(state.t, element)  # the piece's element: the rows of wp
            r_s, r_p = self._hht_forces(state, element, wp0)
            rhs_s = kap * self._M_times(hM_s) + self._C_times(hC_s + w * sd) + w * r_s
            rhs_p = pan.force + kap * (pan.mass * hM_p) + pan.damping @ hC_p + w * r_p
        else:
            rhs_s = self._M_times(hM_s) + self._C_times(hC_s)
            rhs_p = pan.force + pan.mass * hM_p + pan.damping @ hC_p
        # the constraint, linear in Q: c.Q = d1
        if self.hht:
            # the acceleration-level constraint weighted like the forces (see the docstring):
            # (ka_{n+1} - w ka_n).Q'' + (kv.Q' + kp.Q - d)_{n+1} - w (kv.Q' + kp.Q - d)_n = 0
            w = self._w
            n0, n10, n20 = wp0.weights
            na = n - w * n0
            g_n = -2.0 * v * (n10 @ sd[r]) - v * v * (n20 @ s[r]) - v * v * wp0.zs2
            c_s = a0 * -na + a1 * (-2.0 * v * n1) + -v * v * n2
            c_p0 = a0 * self._kappa
            d1 = (
                v * v * wp.zs2
                + w * g_n
                + (self._kappa * hM_p[0] - na @ hM_s[r])
                + (-2.0 * v * n1) @ hC_s[r]
            )
        else:
            c_s = a0 * -n + a1 * (-2.0 * v * n1) + -v * v * n2
            c_p0 = a0  # ka = e_0 on the pantograph, kv = kp = 0
            d1 = v * v * wp.zs2 + (hM_p[0] - n @ hM_s[r]) + (-2.0 * v * n1) @ hC_s[r]
        # Q = x0 + lam x1: x0 for the load, x1 for the contact force's direction Gc
        x1_s, x1_p = solve.local(r, n), solve.solve_p(self._head_share())
        x0_p = solve.solve_p(rhs_p)
        slack = state.slack
        for _ in range(self.max_dropper_iterations):
            self.counters["dropper_iterations"] += 1
            slack_idx = np.flatnonzero(slack)
            x0_s = solve.solve_s(self._slack_load(rhs_s, slack_idx))
            cx0, cx1 = c_s @ x0_s[r] + c_p0 * x0_p[0], c_s @ x1_s[r] + c_p0 * x1_p[0]
            if slack_idx.size:
                # Woodbury: x_j -> x_j - Z u_j, u_j = S^{-1} W^T x_j; only the combination
                # x0 + lam x1 is formed on all DOFs
                Z, cols, Wt, S_inv = solve.slack_system(
                    slack_idx, self.dropper_rows, self._slack_stiffness
                )
                u0, u1 = S_inv @ (Wt @ x0_s[cols]), S_inv @ (Wt @ x1_s[cols])
                cZ = c_s @ Z[r]
                lam = (d1 - (cx0 - cZ @ u0)) / (cx1 - cZ @ u1)
                Q_s = x0_s + lam * x1_s - Z @ (u0 + lam * u1)
            else:
                lam = (d1 - cx0) / cx1
                Q_s = x0_s + lam * x1_s
            Q_p = x0_p + lam * x1_p
            new_slack = self.dropper_slack(Q_s)
            if np.array_equal(new_slack, slack):
                break
            slack = new_slack
        else:
            self.counters["active_set_unsettled"] += 1
        if not (np.isfinite(Q_s.sum()) and np.isfinite(Q_p.sum())):
            raise SimulationError(f"numerical blow-up at t = {t1:.4f} s: non-finite solution")
        # Newmark's Q'' = a0 Q - hM, Q' = a1 Q - hC with the history vectors at hand
        Qdd_s, Qdd_p = a0 * Q_s - hM_s, a0 * Q_p - hM_p
        Qd_s, Qd_p = a1 * Q_s - hC_s, a1 * Q_p - hC_p
        drift = self._project(wp, Q_s, Qd_s, Q_p, Qd_p)
        self.max_constraint_drift = max(self.max_constraint_drift, drift)
        return State(
            t=t1,
            s=Q_s,
            sd=Qd_s,
            sdd=Qdd_s,
            y=Q_p,
            yd=Qd_p,
            ydd=Qdd_p,
            force=float(lam),
            in_contact=True,
            slack=slack,
        )

    # -- the general path: penalty contact, the elimination, free flight ------------------------
    def _load_less_internal(self, lr: LowRank, Q, Qd, dofs) -> np.ndarray:
        """R - C Q' - K Q, base and low-rank parts: what the mass must accelerate."""
        return (
            lr.R
            - self._apply_base("C", Qd, dofs)
            - lr.apply("C", Qd)
            - self._apply_base("K", Q, dofs)
            - lr.apply("K", Q)
        )

    def _history(self, state: State, h: float, dofs, element):
        """What every Newmark step needs: end time, the step length used (see _step_length),
        contact point, coefficients, the state packed, the history vectors hM, hC (Q'' = a0 Q -
        hM, Q' = a1 Q - hC), their base products, and the factorised base matrix."""
        t1 = state.t + h
        h = self._step_length(h)
        coef = a0, a1, a2, a3, a4, a5 = self._coefficients(h)
        cp = self.contact_point(t1, element)
        Qn, Qdn, Qddn = self._pack(state, dofs)
        hM = a0 * Qn + a2 * Qdn + a3 * Qddn
        hC = a1 * Qn + a4 * Qdn + a5 * Qddn
        if self.hht:
            # HHT: inertia / (1 + alpha); the structure's C s'_n of r_n folded into C hC
            vC = hC.copy()
            vC[: self.structure.n] += self._w * state.sd
            base = (
                self._kappa * self._apply_base("M", hM, dofs),
                self._apply_base("C", vC, dofs),
            )
        else:
            base = (self._apply_base("M", hM, dofs), self._apply_base("C", hC, dofs))
        return t1, h, cp, coef, (Qn, Qdn, Qddn), (hM, hC), base, self._base(h, dofs)

    def _accelerations(self, state: State, in_contact: bool, element=None) -> State:
        if self.lagrange and in_contact:
            return self._accelerations_lagrange(state, element)
        dofs = self.law.pan_dofs(self.pan, in_contact)
        cp = self.contact_point(state.t, element)
        Q, Qd, _ = self._pack(state, dofs)
        lr = self._terms(cp, dofs, in_contact, state.slack)
        rhs = self._load_less_internal(lr, Q, Qd, dofs)
        L, W = lr.matrices(1.0, 0.0, 0.0)
        solve = self._mass_base(dofs)
        Z = solve.lowrank_columns(lr, self.dropper_rows)
        Qdd = woodbury_solve(solve, L, W, rhs, Z=Z)
        return self._unpack(state.t, cp, Q, Qd, Qdd, dofs, in_contact, state.slack)

    def _step(self, state: State, h: float, in_contact: bool, element=None) -> State:
        """One step of penalty contact, the compatibility elimination or free flight.

        HHT-alpha: as in :meth:`_step_lagrange`, the equations divided by 1 + alpha, the
        inertia scaled by 1/(1 + alpha) (base mass and the law's inertia terms: the head's
        mass and the convective parts of its acceleration under the elimination) and
        alpha/(1 + alpha) r_n added, r_n the non-inertial forces at ``state`` with its contact
        point, contact force and slack set (:meth:`_hht_forces`). Penalty contact and free
        flight: Q holds every pantograph mass and r_n is used as it is. The elimination
        premultiplies the full equations by T_{n+1}^T (y = T Q + zs, the head on the wire
        at t_{n+1}), which removes G_{n+1} lambda_{n+1} but not the previous step's
        contact force: T_{n+1}^T r_n = [r_s + n_{n+1} r_0 / (1 - c); r_rest] (r_0 the head's
        row, lambda_n in it). The force is then the head's HHT equation solved for
        lambda_{n+1} (m0 y0'' + (1+alpha)(r_0 + (1-c) lambda)_{n+1} - alpha(...)_n = 0).
        """
        if self.lagrange and in_contact:
            return self._step_lagrange(state, h, element)
        dofs = self.law.pan_dofs(self.pan, in_contact)
        t1, h, cp, (a0, a1, a2, a3, _, _), (Qn, Qdn, Qddn), (hM, hC), (base_M, base_C), solve = (
            self._history(state, h, dofs, element)
        )
        slack = state.slack
        penalty = isinstance(self.law, PenaltyContact)
        touching = state.in_contact if penalty else in_contact
        ns = self.structure.n
        eliminated = self._compat and in_contact
        kap = 1.0
        if self.hht:
            kap, w = self._kappa, self._w
            r_s, r_p = self._hht_forces(state, element)
            if eliminated:
                share = self.law.head_share
                base_C = base_C + w * np.concatenate([r_s + cp.n * (r_p[0] / share), r_p[dofs]])
            else:
                base_C = base_C + w * np.concatenate([r_s, r_p])
        for _ in range(self.max_dropper_iterations):
            self.counters["dropper_iterations"] += 1
            lr = self._terms(cp, dofs, touching, slack, kap)
            rhs = lr.R + base_M + lr.apply("M", hM) + base_C + lr.apply("C", hC)
            L, W = lr.matrices(a0, a1, 1.0)
            Q = woodbury_solve(solve, L, W, rhs, Z=solve.lowrank_columns(lr, self.dropper_rows))
            Qdd = a0 * (Q - Qn) - a2 * Qdn - a3 * Qddn
            Qd = Qdn + h * ((1.0 - self.gamma) * Qddn + self.gamma * Qdd)
            new_slack = self.dropper_slack(Q[:ns])
            new_touch = touching
            if penalty:
                new_touch = self.law.force(cp, Q[:ns], Qd[:ns], Q[ns], Qd[ns]) > 0.0
            if np.array_equal(new_slack, slack) and new_touch == touching:
                break
            slack, touching = new_slack, new_touch
        else:
            self.counters["active_set_unsettled"] += 1
        if not np.all(np.isfinite(Q)):
            raise SimulationError(f"numerical blow-up at t = {t1:.4f} s: non-finite solution")
        new = self._unpack(t1, cp, Q, Qd, Qdd, dofs, touching, slack)
        if self.hht and eliminated:
            # the head's HHT equation for lambda_{n+1}: the law's force is the instantaneous
            # (F0 - m0 y0'' - (C y')_0 - (K y)_0) / (1 - c)
            pan = self.pan
            r0 = pan.damping[0] @ new.yd + pan.stiffness[0] @ new.y - pan.force[0]
            new.force = float(kap * new.force + w * (r_p[0] - r0) / self.law.head_share)
        return new
