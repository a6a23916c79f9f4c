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

import numpy as np

from ..linalg.banded import common_band, common_diagonal
from ..linalg.lowrank import LowRank, woodbury_solve
from .base import SimulationError, Solver, State
from .block_solve import BlockSolve
from .lagrange import LagrangeCompatibility
from .structure import matvec


class NewmarkSolver(LagrangeCompatibility, Solver):
    """Implicit Newmark (or HHT-alpha) on the structure's coordinates (FE or modal).

    Parameters
    ----------
    beta, gamma : float — Newmark's parameters (integrator 'newmark')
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
        integrator: str = "newmark",
        alpha: float = -0.05,
        **kwargs,
    ):
        super().__init__(*args, **kwargs)
        #: the contact law imposed by a Lagrange multiplier (the law says: law.imposition)
        self.lagrange = self.law.imposition == "lagrange"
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
        self._M_s_solve = BlockSolve(st.M, np.zeros((0, 0)))
        # (a bordered-diagonal structure is not banded: its band would be the whole width)
        bordered = getattr(st, "bordered", None) is not None
        self._band = None if bordered else common_band(st.K, st.M, st.C)
        #: the diagonals of M, C, K when all three are diagonal (a modal basis), else None
        self._diagonals = common_diagonal(st.K, st.M, st.C)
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

    def _base(self, h: float, dofs: np.ndarray) -> BlockSolve:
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
            solver = BlockSolve(
                None, A_p, banded=abK + a0 * abM + a1 * abC, n_s=st.n, reused=regular
            )
        elif self._diagonals is not None:
            dK, dM, dC = self._diagonals
            solver = BlockSolve(dK + a0 * dM + a1 * dC, A_p, reused=regular)
        else:
            solver = BlockSolve(st.K + a0 * st.M + a1 * st.C, A_p, reused=regular)
        if regular:
            self._base_cache[key] = solver
        return solver

    def _mass_base(self, dofs: np.ndarray) -> BlockSolve:
        key = tuple(dofs)
        if key not in self._mass_cache:
            self._mass_cache[key] = BlockSolve(self.structure.M, np.diag(self.pan.mass[dofs]))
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
        penalty = self.law.imposition == "penalty"
        touching = state.in_contact if penalty else in_contact
        ns = self.structure.n
        eliminated = self.law.imposition == "elimination" and in_contact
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
