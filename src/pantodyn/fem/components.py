r"""Component mode synthesis (Craig-Bampton) of the catenary: a reduced basis, span by span.

A reduced basis for the modal solvers that needs no eigen-solve of the whole line: each span's
interior is reduced on its own, and one small Rayleigh-Ritz step couples them.

**Partition.** The free DOFs split into the interface ``b`` (every free DOF of both wires at the
masts, ``mesh.support_nodes``) and the components: the connected pieces of what remains (the
graph of the nonzeros of ``|K| + |M|``), one per span interior (and one per end extension, if
any). Elements and droppers couple only DOFs of neighbouring nodes, so after removing the mast
nodes nothing couples two spans: the matrices are block-bordered,
``K = [[K_11, 0, ..., K_1b], [0, K_22, ..., K_2b], ..., [K_b1, K_b2, ..., K_bb]]``.

**Fixed-interface modes** of component c (the interface clamped), below ``max_freq``:

.. math:: K_{ii}\,\phi_k = \lambda_k M_{ii}\,\phi_k,\qquad \lambda_k \le (2\pi f_{max})^2,
          \qquad \Phi^T M_{ii} \Phi = I.

Components whose ``K_ii`` and ``M_ii`` agree to a tight relative tolerance (the interior spans
of a uniform line) share one eigen-solve.

**Constraint (static) modes**: the interior's static response to a unit displacement of each
interface DOF, the others held,

.. math:: \Psi = -K_{ii}^{-1} K_{ib},\qquad
          T_b = \begin{bmatrix}\Psi\\ I\end{bmatrix}\ \text{(one column per interface DOF)}.

Any interior vector ``r`` (zero on the interface) is K-orthogonal to them:
:math:`r^T K T_b = r^T (K_{ii}\Psi + K_{ib}) = 0`.

**Static corrections** (the corrections of :func:`pantodyn.solvers.modal.modal_basis`: one per
dropper, :math:`K^{-1}B_j^T`, and unit force and moment at the contact-wire nodes of the
analysis section). For a load f, :math:`K^{-1} f = T_b u_b + \sum_c [K_{ii,c}^{-1} f_c; 0]`
(with :math:`u_b` the interface part of the response, ``f_c`` the load on component c): the
global static response lies in the span of the constraint modes and the components' interior
responses :math:`K_{ii,c}^{-1} f_c`. Those are appended to the component's modes, and a
Rayleigh-Ritz step on the component (:func:`rayleigh_ritz`: M-orthonormalise, dropping
near-dependent directions, then diagonalise K) gives its interior basis ``Q_c``:
:math:`Q_c^T M_{ii} Q_c = I`, :math:`Q_c^T K_{ii} Q_c = \Lambda_c` — its modes, and the
corrections made M- and K-orthogonal to them (the residual flexibility of the truncated modes).
A load on interface DOFs only needs no correction: its response is in the span of ``T_b``.

**Craig-Bampton transformation** (sparse, ``(n_free, n_q + n_b)``):
``T = [Q_1 ... Q_C | T_b]``, ``u = T [q; u_b]``. The reduced matrices are bordered-diagonal:

.. math:: \hat M = \begin{bmatrix} I & M_{qb}\\ M_{bq} & M_{bb}\end{bmatrix},\qquad
          \hat K = \begin{bmatrix} \Lambda & K_{qb}\\ K_{bq} & K_{bb}\end{bmatrix}

(``K_qb`` is zero to round-off and kept only for exactness). With the Cholesky factor
``L = [[I, 0], [M_bq, L_s]]``, :math:`L_s L_s^T = M_{bb} - M_{bq}M_{qb}`, of the mass and
``P = -L_s^{-1} M_bq``, the standard form :math:`A = L^{-1}\hat K L^{-T}` is

.. math:: A_{qq} = \Lambda,\quad A_{qb} = \Lambda P^T + K_{qb} L_s^{-T},\quad
          A_{bb} = (P\Lambda + L_s^{-1}K_{bq})P^T + (P K_{qb} + L_s^{-1} K_{bb}) L_s^{-T},

one dense symmetric eigen-solve :math:`A V = V\,\mathrm{diag}(\omega^2)` of the reduced size,
and the basis is :math:`W = T L^{-T} V`, with :math:`W^T M W = I`,
:math:`W^T K W = \mathrm{diag}(\omega^2)` to round-off. No matrix of size n_free x n_free is
ever dense; the largest dense arrays are ``A`` and ``V`` (m x m) and ``W`` (n_free x m).

The Ritz values are upper bounds of the line's eigenvalues (the basis is a subspace of the
FE space); the line's modes below a frequency well under ``max_freq`` converge to the global
ones (``compute_modes``) as ``max_freq`` rises (tests/verification/test_components.py).
Measured on the EN 50318 line in docs/components.md.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla
from threadpoolctl import threadpool_limits

from .model import Catenary
from .modes import _sliced_eigenpairs

#: [-] two components share their fixed-interface modes if every entry of their interior K and
#: M agrees to this relative tolerance. On the EN 50318 line the spans next to the end spans
#: differ from the central ones by up to 3.7e-6 in the dropper stiffness (the statics' end effect:
#: dropper lengths), the central ones among themselves by 1e-11 to 3.5e-9, the end spans by
#: 4e-3 (their own dropper lengths). Each component's own Rayleigh-Ritz step (with its own
#: matrices) keeps the basis exact for it; sharing only makes the subspace that of a span
#: within 1e-5, which moves the low Ritz values by far less than the truncation does
#: (measured in tests/verification/test_components.py)
IDENTICAL_RTOL = 1e-5

#: [-] a Rayleigh-Ritz direction is dropped as dependent if its mass-Gram eigenvalue is below
#: this fraction of the largest (as :func:`pantodyn.solvers.modal._compute_modal_basis` does)
DEPENDENT_RTOL = 1e-10

#: up to this many interior DOFs a component's eigen-solve is dense LAPACK (one span at
#: h = 0.125 m has 1756); beyond, shift-invert ARPACK by spectrum slicing
DENSE_COMPONENT = 4000


@dataclass(frozen=True)
class Partition:
    """The free DOFs split into interface and components (positions in ``cat.free``).

    Attributes
    ----------
    interface : (n_b,) int — free-DOF indices of the interface (both wires' DOFs at the masts)
    components : list of (n_i,) int arrays — free-DOF indices of each component, ascending,
        ordered along the line
    """

    interface: np.ndarray
    components: list


@dataclass(frozen=True)
class ComponentBasis:
    """A Craig-Bampton basis, orthonormalised.

    Attributes
    ----------
    vectors : (n_free, m) [1/sqrt(kg)] — mass-normalised, K-diagonal basis on the free DOFs:
        the displacements (and slopes) are ``vectors @ q`` for modal coordinates q [sqrt(kg) m]
    omega : (m,) [rad/s] — its circular frequencies (Ritz values), ascending
    partition : Partition
    groups : (n_components,) int — for each component, the component whose fixed-interface
        modes it uses (itself if it was solved)
    n_modes : (n_components,) int — fixed-interface modes kept per component
    n_corrections : (n_components,) int — correction directions kept per component (after
        dropping dependent ones)
    n_eigensolves : int — fixed-interface eigen-solves done (one per group)
    info : dict — sizes (n_interface, n_reduced), the largest |K_qb| (round-off), and the wall
        time [s] of each stage (``seconds``)
    """

    vectors: np.ndarray
    omega: np.ndarray
    partition: Partition
    groups: np.ndarray
    n_modes: np.ndarray
    n_corrections: np.ndarray
    n_eigensolves: int
    info: dict = field(default_factory=dict)


def partition(cat: Catenary) -> Partition:
    """Interface (every free DOF at a mast node) and components (what remains, connected)."""
    M, K = cat.free_matrices()
    n = M.shape[0]
    free_index = -np.ones(cat.n_dof, dtype=int)
    free_index[cat.free] = np.arange(n)
    nodes = cat.mesh.support_nodes
    dofs = np.concatenate(
        [cat.mesh.dof(w, nodes, slope=s) for w in ("messenger", "contact_wire") for s in (0, 1)]
    )
    interface = np.unique(free_index[dofs][free_index[dofs] >= 0])
    rest = np.setdiff1d(np.arange(n), interface)
    graph = (abs(K) + abs(M)).tocsr()[rest][:, rest]
    n_comp, labels = csgraph.connected_components(graph, directed=False)
    comps = [rest[labels == c] for c in range(n_comp)]
    comps.sort(key=lambda c: int(c[0]))
    return Partition(interface=interface, components=comps)


def _same(A: sp.csr_matrix, B: sp.csr_matrix, rtol: float) -> bool:
    """Whether two sparse matrices agree entry by entry to rtol of the larger of the two
    entries (plus round-off, 1e-14 of the largest entry, for entries that are zero in one)."""
    if A.shape != B.shape:
        return False
    absA, absB = abs(A), abs(B)
    floor = 1e-14 * max(absA.max(), absB.max())
    excess = abs(A - B) - rtol * absA.maximum(absB)
    return bool(excess.max() <= floor)


def group_identical(blocks, rtol: float = IDENTICAL_RTOL) -> np.ndarray:
    """For each (K_ii, M_ii) pair, the index of the first earlier pair equal to it within rtol
    (its own index if none is): the components that can share one eigen-solve."""
    rep = np.arange(len(blocks))
    for c, (Kc, Mc) in enumerate(blocks):
        for r in np.unique(rep[:c]):
            Kr, Mr = blocks[r]
            if _same(Kc, Kr, rtol) and _same(Mc, Mr, rtol):
                rep[c] = r
                break
    return rep


def fixed_interface_modes(K_ii, M_ii, max_freq: float):
    """Fixed-interface modes of one component below max_freq.

    Parameters
    ----------
    K_ii, M_ii : (n_i, n_i) sparse — the component's interior stiffness [N/m] and mass [kg]
    max_freq : float [Hz]

    Returns
    -------
    lam : (k,) [(rad/s)^2] ascending eigenvalues; phi : (n_i, k), ``phi^T M_ii phi = I``
    """
    n = K_ii.shape[0]
    target = (2.0 * np.pi * max_freq) ** 2
    if n <= DENSE_COMPONENT:
        lam, phi = sla.eigh(
            K_ii.toarray(),
            M_ii.toarray(),
            subset_by_value=(-np.inf, target),
            driver="gvx",
            check_finite=False,
        )
        return lam, phi
    return _sliced_eigenpairs(K_ii.tocsc(), M_ii.tocsc(), target)


def rayleigh_ritz(V: np.ndarray, M, K, drop: float = DEPENDENT_RTOL):
    """Orthonormalise the columns of V in M (dropping near-dependent directions) and
    diagonalise K on them.

    Parameters
    ----------
    V : (n, k) — trial vectors (any scaling: each is first brought to unit mass norm)
    M, K : (n, n) sparse — mass [kg] and stiffness [N/m]

    Returns
    -------
    W : (n, k') with ``W^T M W = I`` and ``W^T K W = diag(lam)`` to round-off;
    lam : (k',) [(rad/s)^2] ascending
    """
    if V.shape[1] == 0:
        return V, np.zeros(0)
    V = V / np.sqrt(np.einsum("ij,ij->j", V, M @ V))
    d, U = np.linalg.eigh(V.T @ (M @ V))
    keep = d > drop * d.max()
    W = V @ (U[:, keep] / np.sqrt(d[keep]))
    # a second pass (Cholesky of the Gram matrix) takes W^T M W = I from ~eps / min(d) to
    # round-off, as in _compute_modal_basis
    G = W.T @ (M @ W)
    L = np.linalg.cholesky(0.5 * (G + G.T))
    W = sla.solve_triangular(L, W.T, lower=True).T
    Kr = W.T @ (K @ W)
    lam, X = np.linalg.eigh(0.5 * (Kr + Kr.T))
    return W @ X, lam


def correction_loads(cat: Catenary, correction: str, window=None, contact_stride: int = 1):
    """The loads whose static responses enrich the basis, as a sparse (n_free, n_loads).

    ``correction``: 'none', 'droppers' (the columns of ``B^T``: a unit pair stretching each
    dropper) or 'droppers+contact' (also a unit force and a unit moment [N, N m] at every
    ``contact_stride``-th contact-wire node in ``window`` = (x_lo, x_hi) [m], the whole line
    if None), as :func:`pantodyn.solvers.modal.modal_basis`.
    """
    n = len(cat.free)
    if correction == "none":
        return sp.csc_matrix((n, 0))
    loads = [cat.B_droppers[:, cat.free].T.tocsc()]
    if correction == "droppers+contact":
        free_index = -np.ones(cat.n_dof, dtype=int)
        free_index[cat.free] = np.arange(n)
        mesh = cat.mesh
        lo, hi = window if window is not None else (mesh.x[0], mesh.x[-1])
        nodes = np.flatnonzero((mesh.x >= lo) & (mesh.x <= hi))[:: int(contact_stride)]
        for slope in (False, True):
            idx = free_index[mesh.dof("contact_wire", nodes, slope=slope)]
            idx = idx[idx >= 0]
            loads.append(
                sp.csc_matrix((np.ones(len(idx)), (idx, np.arange(len(idx)))), (n, len(idx)))
            )
    elif correction != "droppers":
        raise ValueError(f"correction = {correction!r}: 'none', 'droppers' or 'droppers+contact'")
    return sp.hstack(loads).tocsc()


def component_basis(
    cat: Catenary,
    max_freq: float,
    correction: str = "droppers+contact",
    window=None,
    contact_stride: int = 1,
    rtol: float = IDENTICAL_RTOL,
) -> ComponentBasis:
    """The Craig-Bampton basis of the line, with the static corrections, orthonormalised.

    Parameters
    ----------
    cat : Catenary
    max_freq : float [Hz] — fixed-interface modes of each component below this frequency
    correction : 'none', 'droppers' or 'droppers+contact' (:func:`correction_loads`)
    window : (x_lo, x_hi) [m] — where the contact corrections go
    contact_stride : int — a contact correction at every this many contact-wire nodes
    rtol : float — components whose interior matrices agree to this share one eigen-solve

    Returns
    -------
    ComponentBasis — ``vectors`` (n_free, m), ``omega`` (m,) [rad/s]

    Runs with one BLAS thread: on the shared two-core machine a dense eigen-solve of 3000 took
    5-6 s on one thread against 20 s on two (and 0.07 s against 0.9 s at 500).
    """
    with threadpool_limits(limits=1, user_api="blas"):
        return _component_basis(cat, max_freq, correction, window, contact_stride, rtol)


@dataclass(frozen=True)
class CraigBampton:
    """The Craig-Bampton reduced system in its own coordinates ``r = [q; u_b]``: each
    component's interior basis (its fixed-interface modes and corrections, M- and
    K-orthonormal) and the interface DOFs themselves, ``u = T r``; no reduced eigen-solve.

    The reduced matrices are bordered-diagonal (module docstring):
    ``M^ = [[I, M_qb], [M_bq, M_bb]]``, ``K^ = [[diag(lam), K_qb], [K_bq, K_bb]]``, and a row of
    ``M_qb`` (``K_qb``) is nonzero only at the interface DOFs its component touches (those of
    its two masts).

    Attributes
    ----------
    T : (n_free, nq + nb) sparse CSC [1/sqrt(kg) for the q columns, - for the b columns]
    lam : (nq,) [(rad/s)^2] — the components' Ritz values, component by component
    M_qb, K_qb : (nq, nb) [sqrt(kg), N/(m sqrt(kg))]; M_bb, K_bb : (nb, nb) [kg, N/m]
    offsets : (n_components + 1,) int — component c's q coordinates are offsets[c]:offsets[c+1]
    border : (n_components, 2) int — the interface columns component c touches are
        border[c, 0] <= j < border[c, 1] (contiguous: the masts' DOFs in order)
    partition, groups, n_modes, n_corrections, n_eigensolves, info : as in ComponentBasis
    """

    T: sp.csc_matrix
    lam: np.ndarray
    M_qb: np.ndarray
    K_qb: np.ndarray
    M_bb: np.ndarray
    K_bb: np.ndarray
    offsets: np.ndarray
    border: np.ndarray
    partition: Partition
    groups: np.ndarray
    n_modes: np.ndarray
    n_corrections: np.ndarray
    n_eigensolves: int
    info: dict = field(default_factory=dict)

    @property
    def nq(self) -> int:
        return int(self.offsets[-1])

    @property
    def nb(self) -> int:
        return self.M_bb.shape[0]


def craig_bampton(
    cat: Catenary,
    max_freq: float,
    correction: str = "droppers+contact",
    window=None,
    contact_stride: int = 1,
    rtol: float = IDENTICAL_RTOL,
) -> CraigBampton:
    """The Craig-Bampton reduced system (:class:`CraigBampton`) of the line, with the static
    corrections; the arguments as :func:`component_basis`, which orthonormalises it. One BLAS
    thread (as there)."""
    with threadpool_limits(limits=1, user_api="blas"):
        return _craig_bampton(cat, max_freq, correction, window, contact_stride, rtol)


def _craig_bampton(cat, max_freq, correction, window, contact_stride, rtol) -> CraigBampton:
    clock = [time.perf_counter()]
    seconds = {}

    def lap(name):
        clock.append(time.perf_counter())
        seconds[name] = clock[-1] - clock[-2]

    M, K = cat.free_matrices()
    M, K = M.tocsr(), K.tocsr()
    n = M.shape[0]
    part = partition(cat)
    b = part.interface
    nb = len(b)
    b_local = -np.ones(n, dtype=int)
    b_local[b] = np.arange(nb)
    F = correction_loads(cat, correction, window, contact_stride).tocsr()

    blocks = [(K[c][:, c].tocsr(), M[c][:, c].tocsr()) for c in part.components]
    groups = group_identical(blocks, rtol)
    modes = {}
    for g in np.unique(groups):
        Kg, Mg = blocks[g]
        modes[int(g)] = fixed_interface_modes(Kg, Mg, max_freq)
    lap("fixed_interface_modes")

    # constraint modes (columns of T_b) and each component's interior basis Q_c
    tb_rows, tb_cols, tb_vals = [b], [np.arange(nb)], [np.ones(nb)]
    Q, lam, n_modes, n_corr, border_cols = [], [], [], [], []
    for c, comp in enumerate(part.components):
        Kc, Mc = blocks[c]
        lu = spla.splu(Kc.tocsc())
        K_ib = K[comp][:, b]
        cols = np.unique(K_ib.nonzero()[1])
        border_cols.append(cols)
        psi = -lu.solve(K_ib[:, cols].toarray())
        tb_rows.append(np.repeat(comp, len(cols)))
        tb_cols.append(np.tile(cols, len(comp)))
        tb_vals.append(psi.ravel())
        Fc = F[comp]
        used = np.unique(Fc.nonzero()[1])
        R = lu.solve(Fc[:, used].toarray()) if len(used) else np.zeros((len(comp), 0))
        phi = modes[int(groups[c])][1]
        Qc, lam_c = rayleigh_ritz(np.hstack([phi, R]), Mc, Kc)
        n_modes.append(phi.shape[1])
        n_corr.append(Qc.shape[1] - phi.shape[1])
        Q.append(Qc)
        lam.append(lam_c)
    Tb = sp.csc_matrix(
        (np.concatenate(tb_vals), (np.concatenate(tb_rows), np.concatenate(tb_cols))), (n, nb)
    )
    offsets = np.concatenate([[0], np.cumsum([q.shape[1] for q in Q])])
    nq = int(offsets[-1])
    lam = np.concatenate(lam)
    lap("components")

    # the bordered reduced matrices, block by block: Q_c lives on component c's rows
    MTb, KTb = (M @ Tb).toarray(), (K @ Tb).toarray()
    M_qb = np.vstack([q.T @ MTb[comp] for q, comp in zip(Q, part.components, strict=True)])
    K_qb = np.vstack([q.T @ KTb[comp] for q, comp in zip(Q, part.components, strict=True)])
    M_bb, K_bb = Tb.T @ MTb, Tb.T @ KTb
    border = np.zeros((len(part.components), 2), dtype=int)
    for c, (lo, hi) in enumerate(zip(offsets[:-1], offsets[1:], strict=True)):
        touched = np.flatnonzero(np.abs(M_qb[lo:hi]).max(axis=0, initial=0.0) > 0.0)
        touched = np.union1d(touched, border_cols[c])
        if len(touched):
            border[c] = touched[0], touched[-1] + 1
    # T = [Q_1 ... Q_C | T_b]
    rows = [np.repeat(comp, q.shape[1]) for q, comp in zip(Q, part.components, strict=True)]
    cols = [
        np.tile(np.arange(lo, hi), len(comp))
        for comp, lo, hi in zip(part.components, offsets[:-1], offsets[1:], strict=True)
    ]
    vals = [q.ravel() for q in Q]
    Tb = Tb.tocoo()
    T = sp.csc_matrix(
        (
            np.concatenate(vals + [Tb.data]),
            (np.concatenate(rows + [Tb.row]), np.concatenate(cols + [Tb.col + nq])),
        ),
        (n, nq + nb),
    )
    lap("reduced_matrices")
    return CraigBampton(
        T=T,
        lam=lam,
        M_qb=M_qb,
        K_qb=K_qb,
        M_bb=M_bb,
        K_bb=K_bb,
        offsets=offsets,
        border=border,
        partition=part,
        groups=groups,
        n_modes=np.array(n_modes),
        n_corrections=np.array(n_corr),
        n_eigensolves=len(modes),
        info={
            "n_interface": nb,
            "n_reduced": nq + nb,
            "max_abs_K_qb": float(np.abs(K_qb).max(initial=0.0)),
            "seconds": seconds,
        },
    )


def _component_basis(cat, max_freq, correction, window, contact_stride, rtol) -> ComponentBasis:
    cb = _craig_bampton(cat, max_freq, correction, window, contact_stride, rtol)
    seconds = cb.info["seconds"]
    clock = [time.perf_counter()]

    def lap(name):
        clock.append(time.perf_counter())
        seconds[name] = clock[-1] - clock[-2]

    nq, nb, lam = cb.nq, cb.nb, cb.lam
    M_qb, K_qb, M_bb, K_bb = cb.M_qb, cb.K_qb, cb.M_bb, cb.K_bb
    part = cb.partition
    S = M_bb - M_qb.T @ M_qb
    Ls = np.linalg.cholesky(0.5 * (S + S.T))
    P = -sla.solve_triangular(Ls, M_qb.T, lower=True)  # (nb, nq)
    Ls_inv_T = sla.solve_triangular(Ls, np.eye(nb), lower=True).T  # L_s^-T
    A = np.zeros((nq + nb, nq + nb))
    A[np.arange(nq), np.arange(nq)] = lam
    A_qb = lam[:, None] * P.T + K_qb @ Ls_inv_T
    A[:nq, nq:] = A_qb
    A[nq:, :nq] = A_qb.T
    A_bb = (P * lam + Ls_inv_T.T @ K_qb.T) @ P.T + (P @ K_qb + Ls_inv_T.T @ K_bb) @ Ls_inv_T
    A[nq:, nq:] = 0.5 * (A_bb + A_bb.T)
    lap("reduced_matrices")
    w2, V = sla.eigh(A, overwrite_a=True, driver="evd", check_finite=False)
    del A
    lap("reduced_eigensolve")
    # W = T L^-T V: X_q = V_q + P^T V_b on the components' rows, X_b = L_s^-T V_b on T_b
    Vb = V[nq:].copy()
    Xq = V[:nq]
    Xq += P.T @ Vb
    T = cb.T
    vectors = np.asarray(T[:, nq:] @ (Ls_inv_T @ Vb))
    for comp, lo, hi in zip(part.components, cb.offsets[:-1], cb.offsets[1:], strict=True):
        vectors[comp] += T[comp][:, lo:hi].toarray() @ Xq[lo:hi]
    del V, Xq
    lap("basis")
    return ComponentBasis(
        vectors=vectors,
        omega=np.sqrt(np.maximum(w2, 0.0)),
        partition=part,
        groups=cb.groups,
        n_modes=cb.n_modes,
        n_corrections=cb.n_corrections,
        n_eigensolves=cb.n_eigensolves,
        info=cb.info,
    )
