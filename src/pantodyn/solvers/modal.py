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
every stage. RK4 is conditionally stable, and damping matters: with Rayleigh damping the modes
at the top of a corrected basis are overdamped (beta = 1e-4 s gives zeta ~ 2 at 6 kHz), their
fast eigenvalue is real and large, and RK4's interval on the negative real axis (2.785) is what
limits the step, not the undamped ``omega_max * dt < 2 sqrt(2)``. :func:`rk4_stable_step`
finds the largest stable step exactly from the eigenvalues of every mode (damping included), and
the solver integrates each time step as ``simulation.rk4_substeps`` equal classical RK4
sub-steps, by default ("auto") as few as keep each sub-step within ``RK4_SAFETY`` of that limit.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .. import cache
from ..cache import content_key
from ..fem.components import CraigBampton, Partition, component_basis, craig_bampton
from ..fem.model import Catenary
from ..fem.modes import compute_modes
from ..linalg.banded import structure_solver
from ..linalg.lowrank import LowRank, woodbury_solve
from ..version import __version__
from .base import SimulationError, Solver, State

#: stability limit of classical RK4 on the imaginary axis, |lambda dt| < 2*sqrt(2)
RK4_STABILITY = 2.0 * np.sqrt(2.0)
#: stability limit of classical RK4 on the negative real axis: R(-x) = 1 at x = 2.78529...
#: (the real root of 1 - x/2 + x^2/6 - x^3/24 = 0, i.e. of (R(-x) - 1) / (-x))
RK4_REAL_LIMIT = 2.785293563405282

#: "auto" sub-steps stay within this fraction of the exact stable step. At the limit the binding
#: mode is neither damped nor amplified (|R| = 1: an overdamped mode's fast root turns into a
#: spurious undamped sign-flipping oscillation, R = -1); at 0.9 of it |R| = 0.66 on the real axis
#: and 0.53 on the imaginary one, so the binding modes decay by a third or more per sub-step.
#: The margin also covers what the check leaves out: the coupling of structure and pantograph
#: through the contact, and the slack droppers' stiffness change, both of which move the
#: eigenvalues a little (slack droppers and the eliminated head lower the frequencies)
RK4_SAFETY = 0.9


def rk4_amplification(z):
    """Classical RK4's amplification factor R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24."""
    return 1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))


def rk4_ray_limit(cos_theta) -> np.ndarray:
    """|z| where the ray z = t e^{i theta} (t > 0) leaves RK4's stability region |R(z)| <= 1.

    ``cos_theta`` (array) is the cosine of the ray's angle, i.e. Re(lambda)/|lambda| of the
    eigenvalue it belongs to; by the symmetry of R the limit depends on nothing else.
    |R(t e^{i theta})|^2 - 1 is the polynomial t * Q(t) with, for c = cos(theta),

        Q(t) = 2c + 2c^2 t + 4/3 c^3 t^2 + 2/3 c^4 t^3 + (c^3/3 - c/12) t^4
               + (c^2/12 - 1/72) t^5 + c/72 t^6 + t^7/576

    (from |R|^2 = sum_jl t^(j+l) cos((j-l) theta) / (j! l!)); its coefficients are formed from
    c directly, so the sign of Q is exact near t = 0 where |R|^2 - 1 would cancel. For
    -1 <= c <= 0, Q(0) = 2c <= 0 and Q has exactly one positive root, at 2.616 ... 2.960
    (checked on a fine grid of c in tests/verification/test_rk4_stability.py): the region is
    star-shaped about 0 in the left half-plane, the stable part of each ray is one interval
    starting at 0, and bisection on (0, 3] finds its end. c = -1: 2.785 (the real axis);
    c = 0: 2 sqrt(2) (the imaginary axis; there Q = t^5 (t^2/576 - 1/72)). A ray into the
    right half-plane (c > 0) is unstable from the start: 0.
    """
    c = np.atleast_1d(np.asarray(cos_theta, dtype=float))
    coef = [
        2.0 * c,
        2.0 * c**2,
        4.0 / 3.0 * c**3,
        2.0 / 3.0 * c**4,
        c**3 / 3.0 - c / 12.0,
        c**2 / 12.0 - 1.0 / 72.0,
        c / 72.0,
        np.full_like(c, 1.0 / 576.0),
    ]

    def q(t):
        out = coef[-1]
        for a in coef[-2::-1]:
            out = out * t + a
        return out

    lo, hi = np.zeros_like(c), np.full_like(c, 3.0)
    for _ in range(60):  # 3 / 2^60: to the last bit
        mid = 0.5 * (lo + hi)
        stable = q(mid) <= 0.0
        lo = np.where(stable, mid, lo)
        hi = np.where(stable, hi, mid)
    return np.where(c > 0.0, 0.0, lo)


def rk4_stable_step_eigenvalues(lam) -> float:
    """The largest h with |R(lambda h)| <= 1 for every eigenvalue lambda [1/s] of a linear
    system x' = A x (inf if all are 0). A real part that is positive only by round-off (below
    1e-9 |lambda|) counts as zero: the damping matrices here are positive semidefinite."""
    lam = np.asarray(lam, dtype=complex).ravel()
    mag = np.abs(lam)
    lam, mag = lam[mag > 0.0], mag[mag > 0.0]
    if lam.size == 0:
        return float("inf")
    cos = lam.real / mag
    cos = np.where((cos > 0.0) & (cos < 1e-9), 0.0, np.minimum(cos, 1.0))
    return float(np.min(rk4_ray_limit(cos) / mag))


def rk4_stable_step(omega, c) -> float:
    """The largest stable RK4 step [s] for uncoupled modes ``q'' + c q' + omega^2 q = 0``.

    Parameters
    ----------
    omega : (m,) [rad/s] — undamped circular frequencies
    c : (m,) [1/s] — modal damping (the diagonal of the modal C: alpha + beta omega^2 for
        Rayleigh damping, 2 zeta omega for modal damping)

    Per mode the eigenvalues are the roots of s^2 + c s + omega^2: a complex pair of modulus
    omega at cos(theta) = -c / (2 omega) when c < 2 omega, two real roots otherwise, of which
    the fast one, -(c + sqrt(c^2 - 4 omega^2)) / 2, limits the step to 2.785 / |lambda_fast|.
    The step is exact (the stability boundary along each eigenvalue's ray, see
    :func:`rk4_ray_limit`), the minimum over the modes.
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    c = np.broadcast_to(np.asarray(c, dtype=float), omega.shape)
    disc = c * c - 4.0 * omega * omega
    under = disc < 0.0
    # the binding eigenvalue of each mode: its modulus and the cosine of its angle
    mag = np.where(under, omega, 0.5 * (c + np.sqrt(np.where(under, 0.0, disc))))
    cos = np.where(under, -c / (2.0 * np.where(under, omega, 1.0)), -1.0)
    keep = mag > 0.0
    if not keep.any():
        return float("inf")
    return float(np.min(rk4_ray_limit(cos[keep]) / mag[keep]))


def _dense(A) -> np.ndarray:
    return A.toarray() if hasattr(A, "toarray") else np.asarray(A, dtype=float)


def _diagonal(A: np.ndarray) -> np.ndarray | None:
    """The diagonal of a square array if every entry off it is zero, else None (counting the
    nonzeros: no m x m temporary, which for the default basis of the full line is 245 MB)."""
    d = np.diag(A)
    return d.copy() if np.count_nonzero(A) == np.count_nonzero(d) else None


#: the smallest of :func:`rk4_ray_limit` over the left half-plane (at cos(theta) = -0.35,
#: 2.61559; rounded down): RK4 is stable for every |lambda h| below it with Re(lambda) <= 0
RK4_RAY_MIN = 2.6155

#: above this many coordinates a dense damping matrix gets the bound of
#: :func:`rk4_stable_step_matrices` instead of the eigensolve of size 2m (O(m^3): 3 s at
#: m = 1000, 29 s at m = 1500 measured on one core of the development machine)
DENSE_EIG_MAX = 800


def rk4_stable_step_matrices(M, C, K) -> float:
    """The largest stable RK4 step [s] of ``M q'' + C q' + K q = 0`` (symmetric M > 0,
    C >= 0, K >= 0), exact or (for large dense C) a safe lower bound.

    - Diagonal matrices (a modal basis with Rayleigh or modal damping): the modes are
      uncoupled and :func:`rk4_stable_step` gives the step exactly, in O(m).
    - Otherwise (viscous damping projected on a basis, a pantograph chain) the congruence X of
      the generalised eigenproblem (K, M) makes M = I and K = Omega^2 diagonal, with
      ``Ct = X^T C X`` dense. Up to ``DENSE_EIG_MAX`` coordinates: exactly, from the
      eigenvalues of the first-order matrix in the well-scaled form [[0, Omega], [-Omega, -Ct]]
      (similar to [[0, I], [-M^-1 K, -M^-1 C]], with a norm of omega_max instead of
      omega_max^2, so that real parts are right to ~1e-16 omega_max).
    - Beyond that, a bound: every eigenvalue is a root of s^2 + gamma s + kappa = 0 with
      gamma = x* Ct x and kappa = x* Omega^2 x for its unit eigenvector x, so
      |lambda| <= max(omega_max, lambda_max(Ct)) and Re(lambda) <= 0; RK4 is stable for
      |lambda h| <= RK4_RAY_MIN on every ray of the left half-plane, so
      h = RK4_RAY_MIN / max(omega_max, lambda_max(Ct)) is stable. It is conservative (for an
      overdamped top mode by c / |lambda_fast| times 2.785 / 2.616: 15 % at zeta = 2), never
      too large.
    """
    M, C, K = _dense(M), _dense(C), _dense(K)
    m, c, k = _diagonal(M), _diagonal(C), _diagonal(K)
    if m is not None and c is not None and k is not None:
        return rk4_stable_step(np.sqrt(np.maximum(k / m, 0.0)), c / m)
    w2, X = sla.eigh(0.5 * (K + K.T), 0.5 * (M + M.T))
    w = np.sqrt(np.maximum(w2, 0.0))
    Ct = X.T @ C @ X
    Ct = 0.5 * (Ct + Ct.T)
    n = len(w)
    if n > DENSE_EIG_MAX:
        c_max = float(sla.eigvalsh(Ct, subset_by_index=[n - 1, n - 1])[0])
        top = max(float(w.max()), c_max)
        return float("inf") if top <= 0.0 else RK4_RAY_MIN / top
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.diag(w)
    A[n:, :n] = -np.diag(w)
    A[n:, n:] = -Ct
    return rk4_stable_step_eigenvalues(sla.eigvals(A, check_finite=False))


#: the version of the basis computation in the cache key: change it with the algorithm
BASIS_VERSION = "modal-basis/2"
#: added to the key of a component basis (modal.basis = 'components'): change it with that
#: algorithm (pantodyn.fem.components)
COMPONENT_BASIS_VERSION = "component-basis/1"


def _line_key(cat: Catenary, *settings) -> str:
    """The cache key of a basis of this line: its free-DOF mass and tangent stiffness, dropper
    operator, free DOFs and mesh, the code's version, then the basis' own settings."""
    M, K = cat.free_matrices()
    return content_key(
        BASIS_VERSION,
        __version__,
        M,
        K,
        cat.B_droppers,
        np.asarray(cat.free),
        cat.mesh.x,
        int(cat.n_dof),
        *settings,
    )


def modal_basis(
    cat: Catenary,
    max_freq: float,
    correction: str = "none",
    window=None,
    info=None,
    *,
    kind: str = "global",
    component_max_freq: float | None = None,
):
    """Basis (n_free, m) and its circular frequencies (m,) [rad/s].

    Parameters
    ----------
    max_freq : float [Hz] — modes of the taut line below this frequency (kind 'global')
    correction : 'none', 'droppers' or 'droppers+contact'
    window : (x_lo, x_hi) [m] — where the contact corrections go (droppers+contact)
    info : dict, optional — gets ``"from_cache"``: whether the basis was loaded, not computed
    kind : 'global' (the line's modes, one eigen-solve of the whole line) or 'components'
        (Craig-Bampton per span, :func:`pantodyn.fem.components.component_basis`)
    component_max_freq : float [Hz] — kind 'components': each span's fixed-interface modes
        below this frequency (default: max_freq)

    The result is cached on disk (:mod:`pantodyn.cache`), keyed by everything it is computed
    from: the free-DOF mass and tangent stiffness matrices, the dropper operator, the free
    DOFs, the mesh, the settings and the code's version (the global basis's key is that of
    before the component basis existed, so its cached bases stay valid).
    """
    if kind not in ("global", "components"):
        raise ValueError(f"modal.basis = {kind!r}: 'global' or 'components'")
    if component_max_freq is None:
        component_max_freq = max_freq
    win = None if window is None else tuple(float(w) for w in window)
    extra = () if kind == "global" else (COMPONENT_BASIS_VERSION, float(component_max_freq))
    key = _line_key(
        cat, float(max_freq) if kind == "global" else None, str(correction), win, *extra
    )
    hit = cache.load("modal-basis", key)
    from_cache = hit is not None and hit["basis"].shape[0] == len(cat.free)
    if info is not None:
        info["from_cache"] = from_cache
    if from_cache:
        return hit["basis"], hit["omega"]
    if kind == "global":
        basis, omega = _compute_modal_basis(cat, max_freq, correction, window)
    else:
        cb = component_basis(cat, component_max_freq, correction, window)
        basis, omega = cb.vectors, cb.omega
    cache.store("modal-basis", key, basis=basis, omega=omega)
    return basis, omega


#: added to the key of a Craig-Bampton system (modal.coordinates = 'craig-bampton'): change
#: it with pantodyn.fem.components.craig_bampton
CRAIG_BAMPTON_VERSION = "craig-bampton/1"


def craig_bampton_system(
    cat: Catenary, component_max_freq: float, correction: str = "none", window=None, info=None
) -> CraigBampton:
    """The component basis' Craig-Bampton system (:func:`pantodyn.fem.components.craig_bampton`),
    cached on disk like :func:`modal_basis` (its own key: the same inputs and settings plus
    :data:`CRAIG_BAMPTON_VERSION`), so that a sweep's cases on one line build it once. ``info``
    gets ``"from_cache"``."""
    win = None if window is None else tuple(float(w) for w in window)
    key = _line_key(cat, str(correction), win, CRAIG_BAMPTON_VERSION, float(component_max_freq))
    hit = cache.load("craig-bampton", key)
    if hit is not None and hit["T_shape"][0] == len(cat.free):
        if info is not None:
            info["from_cache"] = True
        T = sp.csc_matrix((hit["T_data"], hit["T_indices"], hit["T_indptr"]), tuple(hit["T_shape"]))
        cuts = np.cumsum(hit["component_sizes"])[:-1]
        part = Partition(interface=hit["interface"], components=np.split(hit["components"], cuts))
        return CraigBampton(
            T=T,
            lam=hit["lam"],
            M_qb=hit["M_qb"],
            K_qb=hit["K_qb"],
            M_bb=hit["M_bb"],
            K_bb=hit["K_bb"],
            offsets=hit["offsets"],
            border=hit["border"],
            partition=part,
            groups=hit["groups"],
            n_modes=hit["n_modes"],
            n_corrections=hit["n_corrections"],
            n_eigensolves=0,
            info={"from_cache": True},
        )
    if info is not None:
        info["from_cache"] = False
    cb = craig_bampton(cat, component_max_freq, correction, window)
    T = cb.T.tocsc()
    cache.store(
        "craig-bampton",
        key,
        T_data=T.data,
        T_indices=T.indices,
        T_indptr=T.indptr,
        T_shape=np.array(T.shape),
        interface=cb.partition.interface,
        components=np.concatenate(cb.partition.components),
        component_sizes=np.array([len(c) for c in cb.partition.components]),
        lam=cb.lam,
        M_qb=cb.M_qb,
        K_qb=cb.K_qb,
        M_bb=cb.M_bb,
        K_bb=cb.K_bb,
        offsets=cb.offsets,
        border=cb.border,
        groups=cb.groups,
        n_modes=cb.n_modes,
        n_corrections=cb.n_corrections,
    )
    return cb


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
    c, k = _diagonal(C), _diagonal(K)
    if c is not None and k is not None:
        return lambda qd, q: c * qd + k * q
    return lambda qd, q: C @ qd + K @ q


class RK4Solver(Solver):
    """Fixed-step classical RK4 on a modal structure, each step in ``substeps`` sub-steps.

    ``substeps``: "auto" (the fewest that keep each sub-step within ``RK4_SAFETY`` of the
    stable step) or a count; a count too small for stability is refused with a
    :class:`SimulationError` naming ``simulation.rk4_substeps``. The stable step
    (``stable_step`` [s]) is that of the structure's and the pantograph's own modes, damping
    included (:func:`rk4_stable_step_matrices`); for the penalty law the head's pantograph
    modes include the contact spring on a fixed wire. A step shorter than ``time_step`` (event
    location in the base class) is cut into as many sub-steps as keep each within the
    sub-step ``time_step / substeps``.
    """

    #: the config's name for its sub-steps: ``simulation.rk4_substeps`` (results' settings
    #: ``rk4_substeps``, ``rk4_stable_step_s``)
    substep_kind = "rk4"

    name = "rk4"

    def __init__(self, *args, substeps: int | str = "auto", **kwargs):
        super().__init__(*args, **kwargs)
        st = self.structure
        self._M_solve = structure_solver(st.M)
        self.stable_step = min(rk4_stable_step_matrices(st.M, st.C, st.K), self._pan_stable_step())
        if substeps == "auto":
            if not self.stable_step > 0.0:
                raise SimulationError("RK4 has no stable step on this structure (negative damping)")
            n = max(1, int(np.ceil(self.dt / (RK4_SAFETY * self.stable_step) - 1e-9)))
        else:
            n = int(substeps)
            if n < 1 or self.dt / n > self.stable_step:
                need = int(np.ceil(self.dt / self.stable_step))
                raise SimulationError(
                    f"simulation.rk4_substeps = {substeps} is too few for RK4 at "
                    f"simulation.time_step = {self.dt:g} s on this basis: its stable step is "
                    f"{self.stable_step:.3g} s (damping included), so it needs rk4_substeps >= "
                    f"{need} (or 'auto')"
                )
        #: RK4 sub-steps per time step, and the longest sub-step [s]
        self.substeps = n
        self._h_sub = self.dt / n
        self._mass_cache: dict = {}
        self._pan_blocks: dict = {}
        self._apply_CK = _diagonal_or_dense(st.C, st.K)

    def _pan_stable_step(self) -> float:
        p = self.pan
        C, K = np.array(p.damping, dtype=float), np.array(p.stiffness, dtype=float)
        if self.law.name == "penalty":
            K[0, 0] += self.law.stiffness
            C[0, 0] += self.law.damping
        return rk4_stable_step_matrices(np.diag(p.mass), C, K)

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

    def _substeps(self, h: float) -> int:
        """Sub-steps for a step of h: as many as keep each within the longest sub-step."""
        return max(1, int(np.ceil(h / self._h_sub - 1e-9)))

    def _rk4(self, t, Q, Qd, a1, h, dofs, in_contact, element):
        """One classical RK4 step of h from (Q, Qd) with accelerations a1 at t."""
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
        return Q1, Qd1

    def _step(self, state: State, h: float, in_contact: bool, element=None) -> State:
        dofs = self.law.pan_dofs(self.pan, in_contact)
        Q, Qd = self._pack(state, dofs)
        t = state.t
        n = self._substeps(h)
        hs = h / n
        # the state's accelerations are consistent (every state is made by _make_state), so
        # they are the first stage of the first sub-step; each later sub-step starts from the
        # accelerations of its start (contact mode fixed, the dropper law as at every stage)
        a1 = np.concatenate([state.sdd, state.ydd[dofs]])
        for j in range(n):
            if j:
                a1, _, _ = self._deriv(t + j * hs, Q, Qd, dofs, in_contact, element)
            Q, Qd = self._rk4(t + j * hs, Q, Qd, a1, hs, dofs, in_contact, element)
        if not (np.all(np.isfinite(Q)) and np.all(np.isfinite(Qd))):
            raise SimulationError(f"numerical blow-up at t = {t + h:.4f} s: non-finite state")
        return self._make_state(t + h, Q, Qd, dofs, in_contact, element)
