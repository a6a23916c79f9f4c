r"""The seed's method: Galerkin on FE modes (plus optional static corrections), fixed-step RK4.

Basis. The modes of the taut line below ``modal.max_freq`` (mass-normalised, from
:func:`pantodyn.fem.modes.compute_modes`), optionally enriched with static correction vectors:

- ``droppers``: one attachment vector per dropper, ``K^{-1} B_i^T``, the line's static response
  to a pair of unit forces stretching dropper i; it represents a released dropper's stretch,
  which the lowest modes of the taut line do poorly;
- ``droppers+contact``: also the static responses to a unit force and a unit moment at every
  contact-wire node of the analysis section, which represent the moving contact load.

The enriched span is orthonormalised by a Rayleigh-Ritz step (the reduced eigenproblem), so the
basis stays mass-normalised with diagonal stiffness. The nonlinear dropper law enters as a
correction of the taut-line stiffness for the slack droppers only, projected on the basis.

Time integration: the classical fourth-order Runge-Kutta method on the first-order form,
with the contact mode (in contact or not) fixed within a step and the dropper law evaluated at
every stage. RK4 is conditionally stable: ``omega_max * dt < 2 sqrt(2) = 2.83`` for an undamped
mode (the check ignores damping; a strongly stiffness-damped mode can need less).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from .. import __version__, cache
from ..cache import content_key
from ..fem.model import Catenary
from ..fem.modes import compute_modes
from .base import SimulationError, Solver, State
from .lowrank import LowRank, woodbury_solve
from .newmark import structure_solver

#: stability limit of classical RK4 on the imaginary axis, |lambda dt| < 2*sqrt(2)
RK4_STABILITY = 2.0 * np.sqrt(2.0)


#: the version of the basis computation in the cache key: change it with the algorithm
BASIS_VERSION = "modal-basis/2"


def modal_basis(cat: Catenary, max_freq: float, correction: str = "none", window=None):
    """Basis (n_free, m) and its circular frequencies (m,) [rad/s].

    Parameters
    ----------
    max_freq : float [Hz] — modes of the taut line below this frequency
    correction : 'none', 'droppers' or 'droppers+contact'
    window : (x_lo, x_hi) [m] — where the contact corrections go (droppers+contact)

    The result is cached on disk (:mod:`pantodyn.cache`), keyed by everything it is computed
    from: the free-DOF mass and tangent stiffness matrices, the dropper operator, the free
    DOFs, the mesh, the settings and the code's version.
    """
    M, K = cat.free_matrices()
    win = None if window is None else tuple(float(w) for w in window)
    key = content_key(
        BASIS_VERSION,
        __version__,
        M,
        K,
        cat.B_droppers,
        np.asarray(cat.free),
        cat.mesh.x,
        int(cat.n_dof),
        float(max_freq),
        str(correction),
        win,
    )
    hit = cache.load("modal-basis", key)
    if hit is not None and hit["basis"].shape[0] == len(cat.free):
        return hit["basis"], hit["omega"]
    basis, omega = _compute_modal_basis(cat, max_freq, correction, window)
    cache.store("modal-basis", key, basis=basis, omega=omega)
    return basis, omega


def _compute_modal_basis(cat: Catenary, max_freq: float, correction: str, window):
    modes = compute_modes(cat, max_freq=max_freq)
    phi = modes.vectors[cat.free]
    if correction == "none":
        return phi, modes.omega
    M, K = cat.free_matrices()
    free_index = -np.ones(cat.n_dof, dtype=int)
    free_index[cat.free] = np.arange(len(cat.free))
    loads = [cat.B_droppers[:, cat.free].toarray().T]
    if correction == "droppers+contact":
        mesh = cat.mesh
        lo, hi = window if window is not None else (mesh.x[0], mesh.x[-1])
        nodes = np.flatnonzero((mesh.x >= lo) & (mesh.x <= hi))
        for slope in (False, True):
            idx = free_index[mesh.dof("contact_wire", nodes, slope=slope)]
            idx = idx[idx >= 0]
            unit = np.zeros((len(cat.free), len(idx)))
            unit[idx, np.arange(len(idx))] = 1.0
            loads.append(unit)
    F = np.hstack(loads)
    lu = spla.splu(K.tocsc())
    psi = lu.solve(F)
    # unit mass norm: the static responses are tiny (1/stiffness) next to mass-normalised modes,
    # and would otherwise be dropped as dependent below
    psi /= np.sqrt(np.einsum("ij,ij->j", psi, M @ psi))
    V = np.hstack([phi, psi])
    # Rayleigh-Ritz: M-orthonormalise (dropping near-dependent directions), then diagonalise K
    Mr = V.T @ (M @ V)
    d, U = np.linalg.eigh(Mr)
    keep = d > 1e-10 * d.max()
    T = U[:, keep] / np.sqrt(d[keep])
    W = V @ T
    # one pass leaves W^T M W = I only to ~eps / (the smallest kept d), 1e-7 here; a second
    # pass (Cholesky of that Gram matrix) brings it to round-off, so that the projected mass
    # is exactly diagonal (the solvers then treat M, C, K as diagonal)
    G = W.T @ (M @ W)
    L = np.linalg.cholesky(0.5 * (G + G.T))
    W = sla.solve_triangular(L, W.T, lower=True).T
    Kr = W.T @ (K @ W)
    Kr = 0.5 * (Kr + Kr.T)
    w2, X = np.linalg.eigh(Kr)
    return W @ X, np.sqrt(np.maximum(w2, 0.0))


def _diagonal_or_dense(C, K):
    """(qd, q) -> C qd + K q, with vectors where C and K are diagonal (a modal basis)."""
    C, K = np.asarray(C), np.asarray(K)
    if np.array_equal(C, np.diag(np.diag(C))) and np.array_equal(K, np.diag(np.diag(K))):
        c, k = np.diag(C).copy(), np.diag(K).copy()
        return lambda qd, q: c * qd + k * q
    return lambda qd, q: C @ qd + K @ q


class RK4Solver(Solver):
    """Fixed-step classical RK4 on a modal structure."""

    name = "rk4"

    def __init__(self, *args, omega_max: float | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        st = self.structure
        self._M_solve = structure_solver(st.M)
        if omega_max is not None and omega_max * self.dt > RK4_STABILITY:
            raise SimulationError(
                f"simulation.time_step = {self.dt:g} s is too coarse for RK4 on this basis: its "
                f"highest frequency {omega_max / (2 * np.pi):.1f} Hz needs dt < "
                f"{RK4_STABILITY / omega_max:.3g} s (or lower modal.max_freq)"
            )
        self._mass_cache: dict = {}
        self._pan_blocks: dict = {}
        self._apply_CK = _diagonal_or_dense(st.C, st.K)

    def _structure_mass_solve(self, b: np.ndarray) -> np.ndarray:
        return self._M_solve(b)

    def _pan_block(self, dofs):
        key = tuple(dofs)
        if key not in self._pan_blocks:
            ix = np.ix_(dofs, dofs)
            self._pan_blocks[key] = self.pan.damping[ix], self.pan.stiffness[ix]
        return self._pan_blocks[key]

    def _mass_solve(self, dofs):
        key = tuple(dofs)
        if key not in self._mass_cache:
            inv_p = np.diag(1.0 / self.pan.mass[dofs]) if len(dofs) else None
            ns = self.structure.n

            def solve(b, inv_p=inv_p):
                out = np.empty_like(b, dtype=float)
                out[:ns] = self._M_solve(b[:ns])
                if inv_p is not None:
                    out[ns:] = inv_p @ b[ns:]
                return out

            self._mass_cache[key] = solve
        return self._mass_cache[key]

    def _deriv(self, t, Q, Qd, dofs, in_contact, element=None):
        st, p = self.structure, self.pan
        ns = st.n
        cp = self.contact_point(t, element)
        slack = self.dropper_slack(Q[:ns])
        lr = LowRank(len(Q))
        self.law.add_terms(lr, cp, p, ns, in_contact)
        self.slack_terms(lr, slack)
        c_p, k_p = self._pan_block(dofs)
        rhs = lr.R - lr.apply("C", Qd) - lr.apply("K", Q)
        rhs[:ns] -= self._apply_CK(Qd[:ns], Q[:ns])
        rhs[ns:] -= c_p @ Qd[ns:] + k_p @ Q[ns:]
        L, W = lr.matrices(1.0, 0.0, 0.0)
        Qdd = woodbury_solve(self._mass_solve(dofs), L, W, rhs)
        return Qdd, cp, slack

    def _pack(self, state: State, dofs):
        return (
            np.concatenate([state.s, state.y[dofs]]),
            np.concatenate([state.sd, state.yd[dofs]]),
        )

    def _make_state(self, t, Q, Qd, dofs, in_contact, element=None) -> State:
        ns = self.structure.n
        Qdd, cp, slack = self._deriv(t, Q, Qd, dofs, in_contact, element)
        touching = in_contact
        force_check = getattr(self.law, "force", None)
        if force_check is not None and self.law.name == "penalty":
            touching = force_check(cp, Q[:ns], Qd[:ns], Q[ns], Qd[ns]) > 0.0
            if touching != in_contact:
                Qdd, cp, slack = self._deriv(t, Q, Qd, dofs, touching, element)
        y, yd, ydd, force = self.law.pantograph_state(
            cp, self.pan, Q[:ns], Qd[:ns], Qdd[:ns], Q[ns:], Qd[ns:], Qdd[ns:], touching
        )
        return State(
            t=t,
            s=Q[:ns].copy(),
            sd=Qd[:ns].copy(),
            sdd=Qdd[:ns].copy(),
            y=y,
            yd=yd,
            ydd=ydd,
            force=force,
            in_contact=touching,
            slack=slack,
        )

    def _accelerations(self, state: State, in_contact: bool, element=None) -> State:
        dofs = self.law.pan_dofs(self.pan, in_contact)
        Q, Qd = self._pack(state, dofs)
        return self._make_state(state.t, Q, Qd, dofs, in_contact, element)

    def _step(self, state: State, h: float, in_contact: bool, element=None) -> State:
        dofs = self.law.pan_dofs(self.pan, in_contact)
        Q, Qd = self._pack(state, dofs)
        t = state.t
        # the state's accelerations are consistent (every state is made by _make_state), so
        # they are the first stage
        a1 = np.concatenate([state.sdd, state.ydd[dofs]])
        v1 = Qd
        a2, _, _ = self._deriv(
            t + h / 2, Q + h / 2 * v1, Qd + h / 2 * a1, dofs, in_contact, element
        )
        v2 = Qd + h / 2 * a1
        a3, _, _ = self._deriv(
            t + h / 2, Q + h / 2 * v2, Qd + h / 2 * a2, dofs, in_contact, element
        )
        v3 = Qd + h / 2 * a2
        a4, _, _ = self._deriv(t + h, Q + h * v3, Qd + h * a3, dofs, in_contact, element)
        v4 = Qd + h * a3
        Q1 = Q + h / 6 * (v1 + 2 * v2 + 2 * v3 + v4)
        Qd1 = Qd + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        if not (np.all(np.isfinite(Q1)) and np.all(np.isfinite(Qd1))):
            raise SimulationError(f"numerical blow-up at t = {t + h:.4f} s: non-finite state")
        return self._make_state(t + h, Q1, Qd1, dofs, in_contact, element)
