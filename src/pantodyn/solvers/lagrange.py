r"""Compatibility contact imposed by a Lagrange multiplier in the Newmark (HHT-alpha) step.

While in contact the head's height, velocity and acceleration are those of the contact wire
under it (seed Eqs. 8-14); here that constraint is imposed at acceleration level with the
contact force as its multiplier, lambda = F_c, instead of eliminating the head
(:mod:`pantodyn.contact.compatibility`, ``imposition = "elimination"``). In Q = [s; y] it reads

.. math:: k_a \cdot \ddot Q + k_v \cdot \dot Q + k_p \cdot Q = d, \qquad
          k_a = [-n; e_0],\ k_v = [-2 v n'; 0],\ k_p = [-v^2 n''; 0],\ d = v^2 z_s'',

and the force acts along Gc = [n; g_p] (g_p: the head's share -(1 - c), c the friction factor).
A step is one Schur complement (Q = x0 + lambda x1), the slack droppers by Woodbury, then the
position and velocity are projected back onto the constraint. :class:`LagrangeCompatibility`
is the part of :class:`~pantodyn.solvers.newmark.NewmarkSolver` that does it; the compiled
loop's kernel of the same step is :mod:`pantodyn.solvers.compiled.contact_step`.
"""

from __future__ import annotations

import bisect
from dataclasses import replace

import numpy as np

from .base import SimulationError, State


class LagrangeCompatibility:
    """The Newmark solver's contact step and accelerations when the contact law is imposed by
    a Lagrange multiplier (mixed into :class:`~pantodyn.solvers.newmark.NewmarkSolver`, whose
    factorisations, coefficients and HHT weights it uses)."""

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
