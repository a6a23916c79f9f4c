"""The IMEX prototype's solver: FastNewmarkSolver's packing on the contact wire's DOFs, the
messenger's operators beside (see steps.py)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from threadpoolctl import threadpool_limits

from ...fem.assembly import DOF_PER_NODE, WIRE_OFFSET
from ...fem.lumping import lumped_mass
from ...linalg.banded import banded_upper, common_band
from ..base import SimulationError, State
from ..explicit import stable_step
from ..compiled.band import banded_cholesky
from ..compiled.fpenv import flushed_subnormals
from ..compiled.solver import FastNewmarkSolver, _csr, _dense_or_csr
from .loop import run_chunk


def rayleigh_of(st, ic, im):
    """(alpha, beta) of the structure's Rayleigh damping C = alpha M + beta K, read from its
    matrices (beta from the droppers' coupling entries, where M is zero), checked."""
    K, M, C = (sp.csr_matrix(A) for A in (st.K, st.M, st.C))
    Kcm = K[ic][:, im].tocoo()
    Ccm = C[ic][:, im].tocsr()
    j = int(np.argmax(np.abs(Kcm.data)))
    beta = Ccm[Kcm.row[j], Kcm.col[j]] / Kcm.data[j]
    d = M.diagonal()
    i = int(np.argmax(d))
    alpha = (C[i, i] - beta * K[i, i]) / d[i]
    R = C - alpha * M - beta * K
    if R.nnz and abs(R).max() > 1e-9 * abs(C).max():
        raise ValueError("IMEX prototype: the damping is not Rayleigh")
    return float(alpha), float(beta)


def _coo(A):
    A = sp.coo_matrix(A)
    return (
        np.ascontiguousarray(A.row, dtype=np.int64),
        np.ascontiguousarray(A.col, dtype=np.int64),
        np.ascontiguousarray(A.data, dtype=float),
    )


#: sub-cycle the messenger where a piece exceeds SAFETY x its stable step (else refuse)
SUBCYCLE = True
SAFETY = 0.9


class ImexSolver(FastNewmarkSolver):
    """The IMEX prototype (the compiled direct-newmark solver's interface)."""

    name = "imex-compiled"

    def _split(self):
        st = self.structure
        cat = st.cat
        free = np.asarray(cat.free)
        wire = free % DOF_PER_NODE
        c0 = WIRE_OFFSET["contact_wire"]
        ic = np.flatnonzero((wire >= c0) & (wire < c0 + 2))
        im = np.flatnonzero(~((wire >= c0) & (wire < c0 + 2)))
        return ic, im

    def _model(self):
        st, pan = self.structure, self.pan
        f = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
        ic, im = self._split()
        self._ic, self._im = ic, im
        mc, mm = len(ic), len(im)
        K, Mm, C = (sp.csr_matrix(A) for A in (st.K, st.M, st.C))
        assert abs(Mm[ic][:, im]).sum() == 0.0, "M couples the wires"
        band = common_band(K[ic][:, ic], Mm[ic][:, ic], C[ic][:, ic])
        abK, abM, abC = (f(a) for a in band)
        a0, a1, *_ = self._coefficients(self.dt)
        if self.hht:
            a0 = a0 * self._kappa
        mesh = st.cat.mesh
        n_nodes = len(mesh.x)
        base = DOF_PER_NODE * np.arange(n_nodes) + WIRE_OFFSET["contact_wire"]
        dofs = np.stack([base, base + 1], axis=1)
        idx = st._free_index[dofs]
        local = -np.ones(st.n, dtype=np.int64)
        local[ic] = np.arange(mc)
        wire_idx = np.where(idx >= 0, local[np.maximum(idx, 0)], -1).astype(np.int64)
        wire_rows = np.zeros((0, 2, 0))
        wire_static = f(st.cat.static.u[dofs])
        g_p = self._head_share()
        A_p = pan.stiffness + a0 * np.diag(pan.mass) + a1 * pan.damping
        B = sp.csr_matrix(self._B)
        B_c, B_m = B[:, ic].tocsr(), B[:, im].tocsr()
        sr = sp.csr_matrix(st.support_rows)
        assert abs(sr[:, im]).sum() == 0.0
        ml = lumped_mass(st.cat.M)[st.cat.free][im]
        self._ml = ml
        alpha, beta = rayleigh_of(st, ic, im)
        self._rayleigh = (alpha, beta)
        # the explicit messenger's stable step (lumped, contact wire held, Rayleigh damping):
        # refused beyond it (no sub-cycling in this prototype)
        self.stable_step, self.omega_max = stable_step(ml, K[im][:, im], alpha * ml, beta)
        #: the messenger's largest sub-step: 0.9 of its stable step; a longer piece is
        #: sub-cycled (steps.py, _mess_subcycle); SUBCYCLE = False refuses it instead
        self.h_sub = SAFETY * self.stable_step
        if self.dt > self.h_sub and not SUBCYCLE:
            raise SimulationError(
                f"IMEX: simulation.time_step = {self.dt * 1e3:.4g} ms exceeds the explicit "
                f"messenger's stable step {self.stable_step * 1e3:.4g} ms x {SAFETY} (omega_max "
                f"{self.omega_max:.0f} rad/s); reduce the time step"
            )
        Kcm, Kmc = K[ic][:, im], K[im][:, ic]
        self._Kmm, self._Kcm, self._Kmc, self._B_c, self._B_m = K[im][:, im], Kcm, Kmc, B_c, B_m
        abKmm = f(banded_upper(K[im][:, im]))
        return (
            abM,
            abC,
            abK,
            banded_cholesky(abM),
            f(pan.mass),
            f(pan.damping),
            f(pan.stiffness),
            f(pan.force),
            f(np.linalg.inv(np.diag(pan.mass))),
            f(g_p),
            f(mesh.x),
            wire_rows,
            wire_idx,
            wire_static,
            *_dense_or_csr(B_c, mc, dense_rows=True),
            f(self._static_elongation),
            f(self._slack_stiffness),
            *_dense_or_csr(sr[:, ic], mc),
            banded_cholesky(abK + a0 * abM + a1 * abC),
            f(np.linalg.inv(A_p)),
            *_coo(Kcm),
            *_coo(Kmc),
            abKmm,
            f(1.0 / ml),  # the inverse lumped mass
            *_csr(B_m),
        )

    def _mess_acc_py(self, dm, vm, s, sd, slack):
        alpha, beta = self._rayleigh
        f = self._Kmm @ (dm + beta * vm) + self._Kmc @ (s + beta * sd) + alpha * self._ml * vm
        el = self._static_elongation + self._B_c @ s + self._B_m @ dm
        for i in np.flatnonzero(slack):
            f += self._slack_stiffness[i] * el[i] * self._B_m[i].toarray().ravel()
        return -f / self._ml

    def run_recorded(self, n_rec: int, progress=None):
        state = self.initial_state()
        n_steps = int(np.ceil(self.t_end / self.dt - 1e-9))
        M = self._model()
        ic, im = self._ic, self._im
        W = self._work(len(ic), self._B.shape[0])
        alpha, beta = self._rayleigh
        par = np.array(
            [
                self.v,
                self.dt,
                self.x_start,
                self.t_end,
                self.beta,
                self.gamma,
                self.law.head_share,
                self._kappa,
                self._w,
                alpha,
                beta,
                self.h_sub,
            ]
        )
        ipar = np.array(
            [self.max_dropper_iterations, self.max_events_per_step, int(self.hht)], dtype=np.int64
        )
        rec_t, rec_f = np.zeros(n_rec), np.zeros(n_rec)
        rec_y = np.zeros((n_rec, self.pan.n))
        rec_c = np.zeros(n_rec, dtype=bool)
        rec_u = np.zeros((n_rec, self.structure.support_rows.shape[0]))
        rec_j, rec_i = np.zeros(n_rec), np.zeros(n_rec)
        rec_t[0], rec_f[0], rec_y[0], rec_c[0] = state.t, state.force, state.y, state.in_contact
        rec_u[0] = self.structure.support_rows @ state.s
        c = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
        s, sd, sdd = (c(a[ic]) for a in (state.s, state.sd, state.sdd))
        dm, vm = c(state.s[im]), c(state.sd[im])
        am = c(self._mess_acc_py(dm, vm, s, sd, state.slack))
        st = (
            float(state.t),
            float(state.force),
            bool(state.in_contact),
            s,
            sd,
            sdd,
            *(c(a) for a in (state.y, state.yd, state.ydd)),
            np.ascontiguousarray(state.slack, dtype=np.bool_),
            dm,
            vm,
            am,
        )
        k = 1
        self.chunk_times = []
        import time

        with threadpool_limits(limits=1, user_api="blas"), flushed_subnormals():
            while k <= n_steps:
                k1 = min(k + self.chunk, n_steps + 1)
                st, last = run_chunk(
                    st, k, k1, n_steps, M, W, par, ipar,
                    rec_t, rec_f, rec_y, rec_c, rec_u, rec_j, rec_i,
                )
                self._collect(W)
                self._raise(W)
                if last > n_steps:
                    break
                k = k1
                if progress is not None:
                    progress(last, n_steps)
        self.final_state = self._state_full(st)
        count = min(self.counters["steps"] + 1, n_rec)
        return rec_t, rec_f, rec_y, rec_c, rec_u, rec_j, rec_i, count

    def _state_full(self, st) -> State:
        t, force, contact, s, sd, sdd, y, yd, ydd, slack, dm, vm, am = st
        ic, im = self._ic, self._im
        n = self.structure.n
        full = []
        for a, b in ((s, dm), (sd, vm), (sdd, am)):
            x = np.zeros(n)
            x[ic], x[im] = a, b
            full.append(x)
        self.final_messenger = (dm, vm, am)
        return State(
            t=t, s=full[0], sd=full[1], sdd=full[2], y=y, yd=yd, ydd=ydd,
            force=force, in_contact=contact, slack=slack,
        )
