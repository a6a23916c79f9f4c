"""``direct-imex``: :class:`~pantodyn.solvers.compiled.solver.FastNewmarkSolver` on the
contact wire's DOFs, the messenger explicit beside it (:mod:`.messenger`; the loop and the
steps are the compiled ones, on the thirteen-entry state of
:mod:`pantodyn.solvers.compiled.state`)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ...fem.assembly import DOF_PER_NODE, WIRE_OFFSET
from ...fem.lumping import lumped_mass
from ...linalg.banded import banded_upper, common_band
from ..base import State
from ..compiled.solver import FastNewmarkSolver, _csr, _dense_or_csr
from ..explicit import stable_step, substep_count

#: each messenger sub-step at most this share of its stable step ("auto")
SAFETY = 0.9


def partition(structure) -> tuple[np.ndarray, np.ndarray]:
    """The free DOFs of the contact wire (implicit) and of the messenger (explicit), as
    indices into the structure's free DOFs (a node partition: the droppers are the only
    coupling, through the stiffness and the stiffness-proportional damping)."""
    wire = np.asarray(structure.cat.free) % DOF_PER_NODE
    c0 = WIRE_OFFSET["contact_wire"]
    contact = (wire >= c0) & (wire < c0 + 2)
    return np.flatnonzero(contact), np.flatnonzero(~contact)


def rayleigh_of(structure, ic, im) -> tuple[float, float]:
    """(alpha [1/s], beta [s]) of the structure's damping C = alpha M + beta K, read from its
    matrices (beta from a coupling entry of the droppers, where M is zero); ValueError if C is
    not of that form (the messenger's explicit step damps with it)."""
    K, M, C = (sp.csr_matrix(A) for A in (structure.K, structure.M, structure.C))
    Kcm = K[ic][:, im].tocoo()
    if Kcm.nnz == 0:
        raise ValueError("direct-imex: the line has no dropper coupling the two wires")
    j = int(np.argmax(np.abs(Kcm.data)))
    beta = C[ic][:, im][Kcm.row[j], Kcm.col[j]] / Kcm.data[j]
    d = M.diagonal()
    i = int(np.argmax(d))
    alpha = (C[i, i] - beta * K[i, i]) / d[i]
    R = C - alpha * M - beta * K
    if R.nnz and abs(R).max() > 1e-9 * abs(C).max():
        raise ValueError(
            "damping: direct-imex needs Rayleigh damping (damping.kind = 'rayleigh' without "
            "the wires' distributed damping)"
        )
    return float(alpha), float(beta)


def _coo(A):
    A = sp.coo_matrix(A)
    return (
        np.ascontiguousarray(A.row, dtype=np.int64),
        np.ascontiguousarray(A.col, dtype=np.int64),
        np.ascontiguousarray(A.data, dtype=float),
    )


class ImexSolver(FastNewmarkSolver):
    """The partitioned step on the FE structure, one pantograph, compatibility contact by a
    Lagrange multiplier: the contact wire as ``direct-newmark`` (Newmark or HHT-alpha,
    consistent mass), the messenger by explicit Newmark on its lumped mass, sub-cycled.

    Parameters (beyond :class:`FastNewmarkSolver`'s)
    ----------
    substeps : int or "auto" — the messenger's sub-steps per ``time_step``; "auto" takes the
        fewest that keep each within :data:`SAFETY` of its stable step; a count whose sub-step
        exceeds the stable step is refused (ValueError naming ``simulation.imex_substeps``)
    """

    name = "direct-imex"
    #: the config's name for its sub-steps (``simulation.imex_substeps``; results' settings
    #: ``imex_substeps``, ``imex_stable_step_s``)
    substep_kind = "imex"

    def __init__(self, *args, substeps="auto", **kwargs):
        super().__init__(*args, **kwargs)
        st = self.structure
        if st.kind != "fe":
            raise ValueError("direct-imex needs the FE structure")
        self._ic, self._im = ic, im = partition(st)
        K = sp.csr_matrix(st.K)
        self._ml = lumped_mass(st.cat.M)[st.cat.free][im]
        self._rayleigh = alpha, beta = rayleigh_of(st, ic, im)
        # the messenger alone, the contact wire held (the explicit partition's stability:
        # Belytschko & Mullen 1978), droppers taut, damped by alpha M_l + beta K_mm
        self.stable_step, self.omega_max = stable_step(
            self._ml, K[im][:, im], alpha * self._ml, beta
        )
        self.substeps = substep_count(
            self.dt,
            self.stable_step,
            substeps,
            SAFETY,
            "simulation.imex_substeps",
            "a messenger sub-step",
        )
        #: the messenger's longest sub-step [s]: a piece of a step is cut into as many
        #: sub-steps of at most this
        self.h_sub = self.dt / self.substeps

    def _model(self):
        """FastNewmarkSolver's arrays on the contact wire's DOFs, then the messenger's
        (:mod:`.layout`)."""
        st = self.structure
        f = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
        ic, im = self._ic, self._im
        mc = len(ic)
        K, Mm, C = (sp.csr_matrix(A) for A in (st.K, st.M, st.C))
        if abs(Mm[ic][:, im]).sum() != 0.0:
            raise ValueError("direct-imex: the mass matrix couples the two wires")
        band = common_band(K[ic][:, ic], Mm[ic][:, ic], C[ic][:, ic])
        idx = st._free_index[self._wire_dofs()]
        local = -np.ones(st.n, dtype=np.int64)
        local[ic] = np.arange(mc)
        wire_idx = np.where(idx >= 0, local[np.maximum(idx, 0)], -1).astype(np.int64)
        B = sp.csr_matrix(self._B)
        support_rows = sp.csr_matrix(st.support_rows)
        if abs(support_rows[:, im]).sum() != 0.0:
            raise ValueError("direct-imex: a support or steady arm holds the messenger")
        return (
            *self._pack(
                tuple(f(a) for a in band),
                np.zeros((0, 2, 0)),
                wire_idx,
                _dense_or_csr(B[:, ic].tocsr(), mc, dense_rows=True),
                _dense_or_csr(support_rows[:, ic], mc),
            ),
            *_coo(K[ic][:, im]),
            *_coo(K[im][:, ic]),
            f(banded_upper(K[im][:, im])),
            f(1.0 / self._ml),
            *_csr(B[:, im]),
        )

    def _m_implicit(self) -> int:
        return len(self._ic)

    @property
    def _rayleigh_c(self) -> tuple[float, float]:
        """The messenger's Rayleigh coefficients, read from the matrices (:func:`rayleigh_of`),
        for the contact wire's C_cc = alpha M_cc + beta K_cc too."""
        return self._rayleigh

    def _params(self) -> np.ndarray:
        return np.concatenate([super()._params(), [self.h_sub]])

    def _messenger_acceleration(self, state: State) -> np.ndarray:
        """The messenger's acceleration at a state (the explicit step's equation, numpy)."""
        st, ic, im = self.structure, self._ic, self._im
        alpha, beta = self._rayleigh
        K, B = sp.csr_matrix(st.K), sp.csr_matrix(self._B)
        s, sd, dm, vm = state.s[ic], state.sd[ic], state.s[im], state.sd[im]
        f = K[im][:, im] @ (dm + beta * vm) + K[im][:, ic] @ (s + beta * sd)
        f += alpha * self._ml * vm
        el = self._static_elongation + B[:, ic] @ s + B[:, im] @ dm
        slack = np.flatnonzero(state.slack)
        f += B[slack][:, im].T @ (self._slack_stiffness[slack] * el[slack])
        return -f / self._ml

    def _state_tuple(self, state: State) -> tuple:
        ic, im = self._ic, self._im
        c = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
        am = self._messenger_acceleration(state)
        return (
            float(state.t),
            float(state.force),
            bool(state.in_contact),
            *(c(a[ic]) for a in (state.s, state.sd, state.sdd)),
            *(c(a) for a in (state.y, state.yd, state.ydd)),
            np.ascontiguousarray(state.slack, dtype=np.bool_),
            c(state.s[im]),
            c(state.sd[im]),
            c(am),
        )

    def _state(self, st) -> State:
        t, force, contact, s, sd, sdd, y, yd, ydd, slack, dm, vm, am = st
        full = []
        for a, b in ((s, dm), (sd, vm), (sdd, am)):
            x = np.zeros(self.structure.n)
            x[self._ic], x[self._im] = a, b
            full.append(x)
        return super()._state((t, force, contact, *full, y, yd, ydd, slack))
