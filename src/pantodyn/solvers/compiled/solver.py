"""The compiled Newmark solver: :class:`FastNewmarkSolver` packs the structure, pantograph and
contact into the kernels' arrays, runs :func:`~.loop.run_chunk` in chunks (progress, Ctrl-C
between them) and raises the Python path's errors; :func:`supported` says when it applies."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from threadpoolctl import threadpool_limits

from ...fem.assembly import DOF_PER_NODE, WIRE_OFFSET
from ...linalg.banded import common_band
from ..base import SimulationError, State
from ..newmark import NewmarkSolver
from ..structure import basis_rows
from .bordered import bordered_factor
from .cholesky import banded_cholesky
from .fpenv import flushed_subnormals
from .layout import (
    _DRIFT,
    _ERR,
    _FINT,
    _IMPULSE,
    _UNIT_SLOTS,
    BLOWUP_SOLVE,
    BLOWUP_STATE,
    COUNTER_NAMES,
    RUNAWAY,
)
from .loop import run_chunk


def diagonal(A) -> np.ndarray | None:
    """The diagonal of a dense square matrix that is exactly diagonal, else None."""
    if not isinstance(A, np.ndarray) or A.ndim != 2 or A.shape[0] != A.shape[1]:
        return None
    d = np.diag(A).copy()
    return d if np.count_nonzero(A) == np.count_nonzero(d) else None


def cache_present() -> bool:
    """Whether numba's on-disk cache of these kernels exists (beside this module), i.e. whether
    the first compiled run of this install has happened; without it the first run compiles the
    loop, about half a minute. A heuristic: numba may also keep its cache elsewhere
    (``NUMBA_CACHE_DIR``, or a user cache when this folder is read-only)."""
    import os
    from pathlib import Path

    folders = [Path(__file__).resolve().parent / "__pycache__"]
    if os.environ.get("NUMBA_CACHE_DIR"):
        folders.append(Path(os.environ["NUMBA_CACHE_DIR"]))
    return any(any(f.rglob("loop.run_chunk*.nbi")) for f in folders if f.is_dir())


def supported(structure, contact) -> bool:
    """Whether the compiled loop applies: a contact law imposed by a Lagrange multiplier (the
    compatibility law's ``imposition = "lagrange"``) on a modal structure with exactly
    diagonal M, C, K or on the FE structure (sparse, symmetric, narrow-banded M, C, K:
    :func:`~pantodyn.linalg.banded.common_band`)."""
    if getattr(contact, "imposition", None) != "lagrange":
        return False
    if structure.kind == "modal" and getattr(structure, "bordered", None) is not None:
        return True  # the Craig-Bampton coordinates (bordered-diagonal: compiled.bordered)
    if structure.kind == "modal":
        return all(diagonal(A) is not None for A in (structure.M, structure.C, structure.K))
    if structure.kind == "fe":
        return common_band(structure.K, structure.M, structure.C) is not None
    return False


def _csr(A):
    """(indptr, indices, data) of a sparse matrix."""
    A = sp.csr_matrix(A)
    A.sort_indices()
    return (
        np.ascontiguousarray(A.indptr, dtype=np.int64),
        np.ascontiguousarray(A.indices, dtype=np.int64),
        np.ascontiguousarray(A.data, dtype=float),
    )


def _dense_or_csr(A, m: int, dense_rows: bool = False):
    """A row operator (k, m) for :func:`_rows_times`: (dense, indptr, indices, data), dense
    for a modal structure (an empty ``indptr``), CSR for the FE one (the dense array then
    holds its rows, which the kernels read one by one, or nothing)."""
    if sp.issparse(A):
        dense = np.ascontiguousarray(A.toarray()) if dense_rows else np.zeros((A.shape[0], 0))
        return (dense, *_csr(A))
    empty = np.zeros(0, dtype=np.int64)
    return (np.ascontiguousarray(A, dtype=float), empty, empty.copy(), np.zeros(0))


def span_rows(B, spans: np.ndarray) -> tuple:
    """A row operator (k, nq + nb) whose rows each read one span's coordinates and the
    interface (the dropper rows in the Craig-Bampton coordinates) in the form of
    :func:`~.bordered._span_rows_times`; ``spans`` (n_spans, 3) the coordinates' spans
    (lo, hi, s0)."""
    B = sp.csr_matrix(B)
    k = B.shape[0]
    nq = int(spans[-1, 1]) if len(spans) else 0
    L = int((spans[:, 1] - spans[:, 0]).max(initial=1))
    w = B.shape[1] - nq
    Rq, Rb = np.zeros((k, L)), np.zeros((k, w))
    where = np.zeros((k, 3), dtype=np.int64)
    dense_b = B[:, nq:].toarray()
    for i in range(k):
        cols = B.indices[B.indptr[i] : B.indptr[i + 1]]
        qcols = cols[cols < nq]
        c = int(np.searchsorted(spans[:, 1], qcols.min(), side="right")) if len(qcols) else 0
        lo, hi = int(spans[c, 0]), int(spans[c, 1])
        if len(qcols) and (qcols.min() < lo or qcols.max() >= hi):
            raise ValueError("a dropper row reads coordinates of more than one span")
        Rq[i, : hi - lo] = B[i, lo:hi].toarray().ravel()
        where[i] = lo, hi, nq
    Rb[:] = dense_b
    return (Rq, where, Rb)


class FastNewmarkSolver(NewmarkSolver):
    """:class:`NewmarkSolver` with its time loop compiled, on a diagonal modal structure
    (``modal-newmark``) or on the FE structure (``direct-newmark``).

    ``run`` (with an observer) is the Python loop, unchanged; :meth:`run_recorded` runs the
    compiled loop and returns what :func:`pantodyn.simulation.simulate` records.
    """

    name = "newmark-compiled"
    #: steps per call of the compiled kernel: between calls progress is reported and Ctrl-C
    #: is seen
    chunk = 500

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        if not supported(self.structure, self.law):
            raise ValueError(
                "the compiled loop needs diagonal modal or banded FE M, C, K and Lagrange contact"
            )
        self.impulse_total = 0.0
        self.force_integral = 0.0

    def _model(self):
        """The constant arrays the kernels read (see the tuple's unpacking in them)."""
        st = self.structure
        f = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
        m = st.n
        fe = st.kind == "fe"
        if fe:
            band = tuple(f(a) for a in self._band)
        elif st.bordered is not None:
            band = tuple(f(d[None, :]) for d in st.bordered[0])
        else:
            band = tuple(f(diagonal(A)[None, :]) for A in (st.K, st.M, st.C))
        dofs = self._wire_dofs()
        idx = st._free_index[dofs]
        if fe:
            wire_rows = np.zeros((0, 2, 0))
            wire_idx = np.ascontiguousarray(idx, dtype=np.int64)
        else:
            # their basis rows (zero where not free)
            wire_rows = np.zeros((len(dofs), 2, m))
            ok = idx >= 0
            if sp.issparse(st.basis):  # (written in place: the array is 2 x nodes x m)
                flat = np.where(ok, idx, 0).ravel()
                rows = sp.diags(ok.ravel().astype(float)) @ sp.csr_matrix(st.basis)[flat]
                rows.toarray(out=wire_rows.reshape(-1, m))
            else:
                wire_rows[ok] = basis_rows(st.basis, idx[ok])
            wire_idx = np.zeros((0, 2), dtype=np.int64)
        self._arrow, factors = None, None
        if st.bordered is not None:
            # the factors of M and of the regular step's matrix, bordered (compiled.bordered)
            abK, abM, abC = band
            bdK, bdM, bdC = st.bordered[1]
            a0, a1 = self._step_weights()
            fac_M, fbd_M = bordered_factor(abM, abM, abM, bdM, bdM, bdM, 0.0, 0.0)
            fac, fbd = bordered_factor(abK, abM, abC, bdK, bdM, bdC, a0, a1)
            factors = (fac_M, fac)
            self._arrow = (bdK, bdM, bdC, fbd_M, fbd, span_rows(self._B, bdK[1]))
        model = self._pack(
            band,
            wire_rows,
            wire_idx,
            _dense_or_csr(self._B, m, dense_rows=True),
            _dense_or_csr(st.support_rows, m),
            factors,
        )
        return model

    def _wire_dofs(self) -> np.ndarray:
        """The contact wire's displacement and slope DOFs per node (n_nodes, 2), global."""
        base = DOF_PER_NODE * np.arange(len(self.structure.cat.mesh.x))
        base += WIRE_OFFSET["contact_wire"]
        return np.stack([base, base + 1], axis=1)

    def _step_weights(self) -> tuple[float, float]:
        """(a0, a1) of the regular step's matrix K + a0 M + a1 C (HHT-alpha: a0 / (1 + alpha))."""
        a0, a1, *_ = self._coefficients(self.dt)
        return (a0 * self._kappa if self.hht else a0), a1

    def _pack(self, band, wire_rows, wire_idx, B_ops, support_ops, factors=None) -> tuple:
        """The model tuple (:mod:`.layout`) from the structure's band (K, M, C), the wire's
        basis rows or free-DOF indices, and the droppers' and supports' row operators;
        ``factors`` (M's, the regular step's) where they are not the band's Cholesky factors
        (the Craig-Bampton coordinates' bordered ones)."""
        st, pan = self.structure, self.pan
        f = lambda a: np.ascontiguousarray(a, dtype=float)  # noqa: E731
        abK, abM, abC = band
        # the step's matrix K + a1 C + a0/(1+alpha) M (NewmarkSolver._base)
        a0, a1 = self._step_weights()
        A_p = pan.stiffness + a0 * np.diag(pan.mass) + a1 * pan.damping
        if factors is None:
            factors = (banded_cholesky(abM), banded_cholesky(abK + a0 * abM + a1 * abC))
        return (
            abM,
            abC,
            abK,
            factors[0],
            f(pan.mass),
            f(pan.damping),
            f(pan.stiffness),
            f(pan.force),
            f(np.linalg.inv(np.diag(pan.mass))),
            f(self._head_share()),
            f(st.cat.mesh.x),
            wire_rows,
            wire_idx,
            f(st.cat.static.u[self._wire_dofs()]),
            *B_ops,
            f(self._static_elongation),
            f(self._slack_stiffness),
            *support_ops,
            factors[1],
            f(np.linalg.inv(A_p)),
        )

    def _work(self, m: int, n_d: int):
        return (
            np.zeros(len(COUNTER_NAMES), dtype=np.int64),  # counters
            np.zeros(4),  # max error, max drift, impulse, force integral
            np.zeros(3),  # wire cache key (x, element, valid)
            np.zeros(7),  # zs, zs1, zs2; modal: n's four weights (wire._wire_at)
            np.zeros((3, m)),  # n, n1, n2
            np.zeros(3),  # error code, t, y0
            np.zeros(n_d, dtype=np.bool_),  # slack system cache: its set
            np.full(1, -1, dtype=np.int64),  # its size (-1: empty)
            np.zeros((n_d, m)),
            np.zeros((n_d, m)),
            np.zeros(n_d * n_d),
            np.zeros(n_d * n_d),
            np.full(4, -1, dtype=np.int64),  # FE: the wire's last free DOFs (-1: none)
            np.full((2, _UNIT_SLOTS), -1, dtype=np.int64),  # FE: unit solutions' DOFs
            # and them (the Craig-Bampton coordinates: solutions of the wire's basis rows)
            np.zeros((2, _UNIT_SLOTS, m if self._slots_kept() else 0)),
            np.zeros((2, 1), dtype=np.int64),  # the next slot to replace
        )

    def _slots_kept(self) -> bool:
        """Whether the wire's reader solves are combined from kept solutions (wire._local_solve):
        the FE structure and the Craig-Bampton coordinates."""
        st = self.structure
        return st.kind == "fe" or getattr(st, "bordered", None) is not None

    def run_recorded(self, n_rec: int, progress=None):
        """Integrate from start_x to end_x in the compiled loop.

        Parameters
        ----------
        n_rec : int — length of the record (steps + 1: the initial state first)
        progress : callable(done, total), optional — called after every chunk of steps

        Returns
        -------
        t (n_rec,) [s], force (n_rec,) [N], y (n_rec, n_p) [m], in_contact (n_rec,) bool,
        support uplift (n_rec, n_supports) [m], impulse total and force integral so far
        (n_rec,) [N s] each, and the number of recorded states.
        """
        state = self.initial_state()
        n_steps = int(np.ceil(self.t_end / self.dt - 1e-9))
        M = self._model()
        W = self._work(self._m_implicit(), self._B.shape[0])
        par = self._params()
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
        st = self._state_tuple(state)
        # the records, then the markers that prune branches before typing (loop.run_chunk)
        rest = (rec_t, rec_f, rec_y, rec_c, rec_u, rec_j, rec_i)
        rest += (
            None if self.hht else np.int64(1),
            None if self._rayleigh_c is not None else np.int64(1),
            getattr(self, "_arrow", None),
        )
        last = 0
        k = 1
        # one BLAS thread: the loop's BLAS calls are small (dense dropper rows, the Woodbury
        # pieces), and a second OpenBLAS thread spins between them, competing for the cores:
        # the preset's main job took 55.9 s of dynamics with two threads against 32.0 s with
        # one, the same statistics (docs/performance.md); subnormals flushed to zero (fpenv)
        with threadpool_limits(limits=1, user_api="blas"), flushed_subnormals():
            while k <= n_steps:
                k1 = min(k + self.chunk, n_steps + 1)
                st, last = run_chunk(st, k, k1, n_steps, M, W, par, ipar, *rest)
                self._collect(W)
                self._raise(W)
                if last > n_steps:  # the run ended early (h <= 1e-12)
                    break
                k = k1
                if progress is not None:
                    progress(last, n_steps)
        self.final_state = self._state(st)
        count = min(self.counters["steps"] + 1, n_rec)
        return rec_t, rec_f, rec_y, rec_c, rec_u, rec_j, rec_i, count

    def _m_implicit(self) -> int:
        """The number of DOFs the implicit step solves for (the work arrays' length)."""
        return self.structure.n

    def _params(self) -> np.ndarray:
        """The kernels' float parameters (:mod:`.layout`'s ``_V`` ...)."""
        return np.array(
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
                *(self._rayleigh_c or (0.0, 0.0)),
            ]
        )

    @property
    def _rayleigh_c(self) -> tuple[float, float] | None:
        """(alpha, beta) where the structure's C is alpha M + beta K (the FE structure with
        Rayleigh damping): the HHT-alpha steps then form C x from the M and K products they
        take anyway, two band products instead of three; None: C's own product."""
        st = self.structure
        return st.rayleigh if st.kind == "fe" or st.bordered is not None else None

    @staticmethod
    def _state_tuple(state: State) -> tuple:
        """The loop's state tuple (:mod:`.state`) of a :class:`State`."""
        return (
            float(state.t),
            float(state.force),
            bool(state.in_contact),
            *(np.ascontiguousarray(a, dtype=float) for a in (state.s, state.sd, state.sdd)),
            *(np.ascontiguousarray(a, dtype=float) for a in (state.y, state.yd, state.ydd)),
            np.ascontiguousarray(state.slack, dtype=np.bool_),
        )

    def _state(self, st) -> State:
        """The :class:`State` of the loop's state tuple."""
        t, force, contact, s, sd, sdd, y, yd, ydd, slack = st
        return State(
            t=t,
            s=s,
            sd=sd,
            sdd=sdd,
            y=y,
            yd=yd,
            ydd=ydd,
            force=force,
            in_contact=contact,
            slack=slack,
        )

    def _collect(self, W) -> None:
        cnt, fst = W[0], W[1]
        for i, name in enumerate(COUNTER_NAMES):
            self.counters[name] = int(cnt[i])
        self.max_constraint_error = float(fst[_ERR])
        self.max_constraint_drift = float(fst[_DRIFT])
        self.impulse_total = float(fst[_IMPULSE])
        self.force_integral = float(fst[_FINT])

    def _raise(self, W) -> None:
        code, t, y0 = W[5]
        if code == BLOWUP_SOLVE:
            raise SimulationError(f"numerical blow-up at t = {t:.4f} s: non-finite solution")
        if code == BLOWUP_STATE:
            raise SimulationError(
                f"numerical blow-up at t = {t:.4f} s (x = "
                f"{self.x_start + self.v * t:.2f} m): non-finite state; "
                "reduce simulation.time_step"
            )
        if code == RUNAWAY:
            raise SimulationError(
                f"runaway at t = {t:.4f} s: pantograph head {y0:.2f} m from its "
                "working height; the run is unstable (reduce simulation.time_step)"
            )
