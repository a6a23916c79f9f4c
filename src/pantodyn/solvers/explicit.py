r"""``direct-explicit``: the FE line with a lumped mass, stepped by explicit central differences.

No factorisation, no basis: a sub-step is one pass of the wires' three-node stencil, the
droppers' tension-only law and the pantographs' chains (:mod:`.compiled.central`, which also
states the equations and the contact by a forward-increment multiplier). The price is a step
limit: central differences are stable for

.. math:: h \le \frac{2}{\omega_{max}}\left(\sqrt{1 + \xi^2} - \xi\right)

(Belytschko, Liu & Moran 2000, sec. 6.2.3), omega_max the lumped model's highest circular
frequency and xi its damping ratio (stiffness-proportional Rayleigh damping makes xi ~ beta
omega / 2 large there). ``simulation.explicit_substeps = "auto"`` takes the fewest sub-steps
per ``simulation.time_step`` that keep each within :data:`SAFETY` of it; the record is at every
``time_step``, as for the other solvers. One pantograph or several (a train): each head is
held on the wire by its own multiplier (the heads never share an element).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla
from threadpoolctl import threadpool_limits

from ..fem.assembly import DOF_PER_NODE, WIRE_OFFSET
from ..fem.lumping import lumped_mass
from .base import SimulationError
from .compiled.central import run_chunk
from .compiled.fpenv import flushed_subnormals
from .compiled.layout import BLOWUP_STATE, COUNTER_NAMES, RUNAWAY
from .structure import Structure
from .train import head_indices, stack_pantographs

#: each sub-step at most this share of the stable step
SAFETY = 0.9


def kind_major(n_nodes: int) -> np.ndarray:
    """Index in the kernels' DOF-kind-major order (``q N + i``) of each global DOF (``4 i +
    q``) (n_dof,) int."""
    dof = np.arange(DOF_PER_NODE * n_nodes)
    return (dof % DOF_PER_NODE) * n_nodes + dof // DOF_PER_NODE


def wire_stencil(K_wires: sp.spmatrix, n_nodes: int) -> np.ndarray:
    """The wires' stiffness as a three-node stencil (4, 2, 3, N) (:mod:`.compiled.central`).

    Raises ValueError if K_wires couples the two wires or nodes further apart than
    neighbours (not a line of beam elements on one mesh)."""
    perm = kind_major(n_nodes)
    C = sp.coo_matrix(K_wires)
    r, c = perm[C.row], perm[C.col]
    qr, ir, qc, ic = r // n_nodes, r % n_nodes, c // n_nodes, c % n_nodes
    if np.any(qr // 2 != qc // 2) or np.any(np.abs(ic - ir) > 1):
        raise ValueError("the wires' stiffness is not a stencil of neighbouring nodes per wire")
    coef = np.zeros((4, 2, 3, n_nodes))
    np.add.at(coef, (qr, qc % 2, ic - ir + 1, ir), C.data)
    return coef


def stable_step(
    M_l: np.ndarray,
    K: sp.spmatrix,
    c_diag: np.ndarray,
    beta: float,
    extra_omega2: float = 0.0,
    extra_damping: float = 0.0,
):
    """The central-difference stable step [s] of the lumped model on its free DOFs, and its
    highest circular frequency [rad/s].

    omega_max^2 is the largest eigenvalue of M^-1/2 K M^-1/2, by Lanczos (ARPACK) to a
    relative 1e-4: a Ritz value is a lower bound, which the sub-steps' 0.9 of the stable step
    covers many times over (on the presets' lines 1e-3 is within 1.1e-4 of the converged
    value; 1e-8 took 15-80 s on the 15-span chen2017 line, whose identical spans cluster the
    top of the spectrum). If Lanczos does not converge, Gershgorin's bound (an upper bound,
    1.16x the largest eigenvalue on the presets) is used. The damping ratio of that mode: its
    share of the diagonal damping plus beta omega / 2 (with the Gershgorin bound, the largest
    c/m: every estimate errs on the side of a shorter step).

    Parameters
    ----------
    M_l : (n,) [kg] — lumped mass; K : (n, n) [N/m] — stiffness (droppers taut);
    c_diag : (n,) [N s/m] — diagonal damping; beta : float [s] — stiffness-proportional damping
    extra_omega2 : float [1/s^2] — a stiffness added at one point (the penalty springs), as
        an upper bound of its largest eigenvalue in these coordinates (k_p times the largest
        point mobility): omega_max^2 <= the line's + this (Weyl's inequality)
    extra_damping : float [1/s] — the same for a dashpot there (c_p times the mobility),
        added to the damping rate 2 xi omega
    """
    d = 1.0 / np.sqrt(M_l)
    A = (sp.diags(d) @ sp.csr_matrix(K) @ sp.diags(d)).tocsr()
    c_m = c_diag / M_l
    try:
        if A.shape[0] <= 64:  # ARPACK needs k < n: a small model's top mode, densely
            lam, vec = np.linalg.eigh(A.toarray())
            lam, vec = lam[-1:], vec[:, -1:]
        else:
            lam, vec = sla.eigsh(A, k=1, which="LA", tol=1e-4, maxiter=20 * A.shape[0])
        w = float(np.sqrt(max(lam[0], 0.0)))
        phi = vec[:, 0]  # the mode, mass-normalised in these coordinates
        c_share = float(phi @ (c_m * phi)) / float(phi @ phi)
    except sla.ArpackNoConvergence:
        w = float(np.sqrt(abs(A).sum(axis=1).max()))
        c_share = float(c_m.max())
    w = float(np.sqrt(w * w + extra_omega2))
    if w == 0.0:
        return np.inf, 0.0
    xi = (c_share + extra_damping + beta * w * w) / (2.0 * w)
    return 2.0 / w * (np.sqrt(1.0 + xi * xi) - xi), w


def substep_count(dt, stable, substeps, safety, field: str, what: str) -> int:
    """Sub-steps per time step ``dt`` [s] for a stable step ``stable`` [s]: "auto" the fewest
    that keep each within ``safety`` of it; a count as given, refused (ValueError naming
    ``field``) where its sub-step (``what``) exceeds the stable step."""
    if substeps == "auto":
        return max(1, int(np.ceil(dt / (safety * stable) - 1e-9)))
    n = int(substeps)
    if dt / n > stable:
        raise ValueError(
            f"{field} = {n}: {what} of {dt / n:.3g} s exceeds the stable step {stable:.3g} s; "
            f"allowed: at least {int(np.ceil(dt / stable))} or 'auto'"
        )
    return n


def pantograph_stable_step(mass, stiffness, damping) -> float:
    """The stable step [s] of a free pantograph chain (its own modes, damping included)."""
    dm = 1.0 / np.sqrt(mass)
    A = dm[:, None] * stiffness * dm[None, :]
    lam, vec = np.linalg.eigh(A)
    w = float(np.sqrt(max(lam[-1], 0.0)))
    if w == 0.0:
        return np.inf
    phi = vec[:, -1]
    xi = float(phi @ (dm[:, None] * damping * dm[None, :]) @ phi) / (2.0 * w)
    return 2.0 / w * (np.sqrt(1.0 + xi * xi) - xi)


class CentralDifferenceSolver:
    """Explicit central differences on the lumped FE line, one pantograph or several.

    Parameters
    ----------
    structure : Structure — the FE structure (``fe_structure``: support rows, free DOFs)
    pantographs : list of LumpedPantograph — one per pantograph, the leading one first
        (stacked into one chain, :func:`~.train.stack_pantographs`, heads at ``self.heads``)
    laws : list of CompatibilityContact or PenaltyContact — one per pantograph (its friction:
        the head's share)
    offsets : (k,) [m] — each pantograph's distance behind the leading one
    damping : Damping — the config's (``rayleigh`` or ``viscous``)
    speed [m/s], time_step [s] (the record step), x_start, x_end [m] (the leading head)
    substeps : int or "auto"
    """

    name = "central-difference"
    integrator = "central-difference"
    #: the config's name for its sub-steps (``simulation.explicit_substeps``; results'
    #: settings ``explicit_substeps``, ``explicit_stable_step_s``)
    substep_kind = "explicit"
    chunk = 500

    def __init__(
        self,
        structure: Structure,
        pantographs,
        laws,
        offsets,
        damping,
        *,
        speed: float,
        time_step: float,
        x_start: float,
        x_end: float,
        substeps="auto",
    ):
        if x_end <= x_start:
            raise SimulationError(f"end_x = {x_end} m must lie beyond start_x = {x_start} m")
        self.penalty = not getattr(laws[0], "constrained", True)
        for law in laws:
            if law.imposition not in ("lagrange", "penalty"):
                raise ValueError(
                    f"contact.formulation = {law.imposition!r}: direct-explicit imposes "
                    "compatibility by its multiplier (contact.formulation = 'lagrange') or "
                    "takes the penalty law"
                )
        if damping.kind not in ("rayleigh", "viscous"):
            raise ValueError(
                f"damping.kind = {damping.kind!r}: direct-explicit needs 'rayleigh' or "
                "'viscous' damping (modal damping is defined on modes only)"
            )
        self.structure = structure
        self.pans = list(pantographs)
        self.pan = pantograph = stack_pantographs(self.pans) if len(self.pans) > 1 else self.pans[0]
        self.laws = list(laws)
        self.offsets = np.asarray(offsets, dtype=float)
        self.heads = np.asarray(head_indices(self.pans), dtype=np.int64)
        self.k = len(self.laws)
        self.v = float(speed)
        self.dt = float(time_step)
        self.x_start = float(x_start)
        self.t_end = (x_end - x_start) / self.v
        self.counters = dict.fromkeys(COUNTER_NAMES, 0)
        self.max_constraint_error = 0.0
        self.impulse_total = np.zeros(self.k) if self.k > 1 else 0.0
        self.force_integral = np.zeros(self.k) if self.k > 1 else 0.0
        cat = structure.cat
        mesh = cat.mesh
        n = mesh.n_nodes
        perm = kind_major(n)
        self._perm = perm
        self._n_nodes = n
        if len(self.offsets) > 1:
            gaps = np.diff(np.sort(self.offsets))
            if np.any(gaps <= 2.0 * float(np.max(mesh.element_lengths))):
                raise ValueError(
                    f"train.pantograph_offsets = {list(self.offsets)}: direct-explicit needs "
                    "the heads more than two elements apart"
                )
        # the model in kind-major order (fixed DOFs: no inverse mass, so they never move)
        ml_full = lumped_mass(cat.M)
        free = np.zeros(cat.n_dof, dtype=bool)
        free[cat.free] = True
        if np.any(ml_full[free] <= 0.0):
            raise ValueError("a free DOF of the line has no mass: direct-explicit needs one")
        self._rayleigh_beta = float(damping.beta) if damping.kind == "rayleigh" else 0.0
        if damping.kind == "rayleigh":
            c_full = float(damping.alpha) * ml_full
        else:
            c_full = lumped_mass(cat.C_viscous) if cat.C_viscous.nnz else np.zeros(cat.n_dof)
        kg_full = sp.csr_matrix(cat.K_ground)
        if abs(kg_full - sp.diags(kg_full.diagonal())).max() if kg_full.nnz else 0.0:
            raise ValueError("the supports' springs are not diagonal: direct-explicit needs so")

        def ordered(a):
            out = np.zeros(4 * n)
            out[perm] = a
            return out

        inv_m = np.where(free, 1.0 / np.where(ml_full > 0.0, ml_full, 1.0), 0.0)
        B = sp.csr_matrix(cat.B_droppers)
        Bk = sp.csr_matrix((B.data, perm[B.indices], B.indptr), shape=B.shape)
        Bk.sort_indices()
        base = DOF_PER_NODE * np.arange(n) + WIRE_OFFSET["contact_wire"]
        st = cat.static
        self._model = (
            wire_stencil(cat.K_wires, n),
            ordered(kg_full.diagonal()),
            ordered(c_full),
            ordered(inv_m),
            np.ascontiguousarray(Bk.indptr, dtype=np.int64),
            np.ascontiguousarray(Bk.indices, dtype=np.int64),
            np.ascontiguousarray(Bk.data, dtype=float),
            np.ascontiguousarray(st.dropper_stiffness, dtype=float),
            np.ascontiguousarray(st.dropper_elongation, dtype=float),
            np.ascontiguousarray(mesh.x, dtype=float),
            np.ascontiguousarray(np.stack([st.u[base], st.u[base + 1]], axis=1)),
            np.ascontiguousarray(pantograph.mass, dtype=float),
            np.ascontiguousarray(pantograph.stiffness, dtype=float),
            np.ascontiguousarray(pantograph.damping, dtype=float),
            np.ascontiguousarray(pantograph.force, dtype=float),
            self.heads,
            np.array([law.head_share for law in self.laws], dtype=float),
            self.offsets,
            np.ascontiguousarray(mesh.support_nodes, dtype=np.int64),
            np.array([getattr(law, "stiffness", 0.0) for law in self.laws], dtype=float),
            np.array([getattr(law, "damping", 0.0) for law in self.laws], dtype=float),
        )
        self._rho = float(cat.compression_ratio)
        # the stable step: the line's (free DOFs, droppers taut) and the pantographs'
        f = cat.free
        extra = (0.0, 0.0)
        if self.penalty:  # the penalty springs and dashpots at the heads
            mobility = self._largest_mobility(ml_full, free)
            kp, cp = self._model[-2], self._model[-1]
            extra = (float(kp.max()) * mobility, float(cp.max()) * mobility)
        line_step, self.omega_max = stable_step(
            ml_full[f], cat.K[f][:, f], c_full[f], self._rayleigh_beta, *extra
        )
        pan_step = min(pantograph_stable_step(p.mass, p.stiffness, p.damping) for p in self.pans)
        self.stable_step = float(min(line_step, pan_step))
        self.substeps = substep_count(
            self.dt,
            self.stable_step,
            substeps,
            SAFETY,
            "simulation.explicit_substeps",
            "a sub-step",
        )

    def _largest_mobility(self, ml_full: np.ndarray, free: np.ndarray) -> float:
        """An upper bound [1/kg] of the point mobility N M^-1 N^T of the contact wire plus
        (1 - c)/m_0 of a head, over every element and point: |N_w| <= 1 and |N_slope| <=
        (4/27) h (the Hermite functions' largest values)."""
        mesh = self.structure.cat.mesh
        base = DOF_PER_NODE * np.arange(mesh.n_nodes) + WIRE_OFFSET["contact_wire"]
        inv = np.where(free, 1.0 / np.where(ml_full > 0.0, ml_full, 1.0), 0.0)
        h = mesh.element_lengths
        node_w, node_s = inv[base], inv[base + 1]
        per_element = node_w[:-1] + node_w[1:] + (4.0 * h / 27.0) ** 2 * (node_s[:-1] + node_s[1:])
        heads = max(
            law.head_share / self.pan.mass[j] for law, j in zip(self.laws, self.heads, strict=True)
        )
        return float(per_element.max() + heads)

    # -- the run ---------------------------------------------------------------------------
    def initial_state(self):
        """(X, V, y, yd, lam, elem, t, fint, contact): the line at rest in its static shape,
        each pantograph static with its head at the wire's height; held on it (compatibility)
        it moves with the static profile and carries its static force, under the penalty law
        it starts at rest with no force, as in the other solvers."""
        st, n = self.structure, self._n_nodes
        X, V = np.zeros(4 * n), np.zeros(4 * n)
        y, yd = np.zeros(self.pan.n), np.zeros(self.pan.n)
        lam = np.zeros(self.k)
        xs = st.cat.mesh.x
        elem = np.zeros(self.k, dtype=np.int64)
        for j, (pan, law) in enumerate(zip(self.pans, self.laws, strict=True)):
            x = self.x_start - self.offsets[j]
            wp = st.wire_point(x)
            b = slice(self.heads[j], self.heads[j] + pan.n)
            y[b], f0 = pan.static_position(wp.zs)
            if not self.penalty:
                yd[self.heads[j]] = self.v * wp.zs1
                lam[j] = f0 / law.head_share
            elem[j] = min(max(int(np.searchsorted(xs, x, side="right")) - 1, 0), len(xs) - 2)
        contact = np.full(self.k, not self.penalty)
        return (X, V, y, yd, lam, elem, np.zeros(1), np.zeros(self.k), contact)

    def run_recorded(self, n_rec: int, progress=None):
        """Integrate from start_x to end_x, recording every ``time_step``.

        Returns t (n_rec,) [s], force (n_rec,) or (n_rec, k) [N], y (n_rec, n_p) [m],
        in_contact like force, support uplift (n_rec, n_supports) [m], impulse total and
        force integral so far like force [N s], and the number of recorded states.
        """
        n_steps = int(np.ceil(self.t_end / self.dt - 1e-9))
        state = self.initial_state()
        k = self.k
        rec_t = np.zeros(n_rec)
        rec_f, rec_i = np.zeros((n_rec, k)), np.zeros((n_rec, k))
        rec_c = np.zeros((n_rec, k), dtype=bool)
        rec_y = np.zeros((n_rec, self.pan.n))
        sup = self._model[18]
        rec_u = np.zeros((n_rec, len(sup)))
        rec_f[0], rec_c[0], rec_y[0] = state[4], state[8], state[2]
        par = np.array(
            [
                self._rayleigh_beta,
                self._rho,
                self.v,
                self.dt,
                self.dt / self.substeps,
                self.x_start,
                float(self.substeps),
                float(self.penalty),
            ]
        )
        counters = np.zeros(len(COUNTER_NAMES), dtype=np.int64)
        err = np.zeros(4)
        step = 1
        with threadpool_limits(limits=1, user_api="blas"), flushed_subnormals():
            while step <= n_steps:
                stop = min(step + self.chunk, n_steps + 1)
                last = run_chunk(
                    state,
                    step,
                    stop,
                    self._model,
                    par,
                    counters,
                    err,
                    rec_t,
                    rec_f,
                    rec_c,
                    rec_y,
                    rec_u,
                    rec_i,
                )
                self._collect(counters, state)
                self.max_constraint_error = float(err[3])
                self._raise(err)
                step = last + 1
                if progress is not None:
                    progress(last, n_steps)
        self.final_state = state
        count = min(self.counters["steps"] + 1, n_rec)
        rec_j = np.zeros_like(rec_i)
        if k == 1:
            return rec_t, rec_f[:, 0], rec_y, rec_c[:, 0], rec_u, rec_j[:, 0], rec_i[:, 0], count
        return rec_t, rec_f, rec_y, rec_c, rec_u, rec_j, rec_i, count

    def _collect(self, counters, state) -> None:
        for i, name in enumerate(COUNTER_NAMES):
            self.counters[name] = int(counters[i])
        fint = state[7]
        self.force_integral = fint.copy() if self.k > 1 else float(fint[0])

    def _raise(self, err) -> None:
        code, t, y0 = err[:3]
        if code == BLOWUP_STATE:
            raise SimulationError(
                f"numerical blow-up at t = {t:.4f} s (x = {self.x_start + self.v * t:.2f} m): "
                "non-finite state; raise simulation.explicit_substeps or reduce "
                "simulation.time_step"
            )
        if code == RUNAWAY:
            raise SimulationError(
                f"runaway at t = {t:.4f} s: pantograph head {y0:.2f} m from its working "
                "height; the run is unstable (raise simulation.explicit_substeps)"
            )
