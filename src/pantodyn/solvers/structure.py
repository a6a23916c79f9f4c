"""The catenary as the solvers see it: matrices in some coordinates, and how to read them.

Two kinds share one interface:

- :func:`fe_structure` — the full FE model on its free DOFs (sparse matrices);
- :func:`modal_structure` — a Galerkin projection on a basis (dense matrices), the seed's
  method; the basis is mass-normalised so that its mass matrix is the identity.

Both give the contact wire's displacement, slope and curvature at x as vectors ``n, n1, n2``
with ``w(x) = n . s``, and the dropper elongation operator ``B`` with ``de = B s``.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..config.schema import Damping
from ..fem import beam
from ..fem.assembly import DOF_PER_NODE, WIRE_OFFSET
from ..fem.damping import damping_matrix
from ..fem.model import Catenary


@dataclass(frozen=True)
class WirePoint:
    """The contact wire at one point, as sparse linear forms of s.

    ``n . s = weights[0] @ s[rows]`` (displacement [m]), ``weights[1]`` the slope, ``weights[2]``
    the curvature [1/m]. For the FE structure ``rows`` are the (at most four) DOFs of the element
    under the point; for a modal one all coordinates.

    Attributes
    ----------
    rows : (k,) int
    weights : (3, k)
    zs, zs1, zs2 : float — static height [m], slope [-], curvature [1/m]
    """

    rows: np.ndarray
    weights: np.ndarray
    zs: float
    zs1: float
    zs2: float


@dataclass
class Structure:
    """Catenary matrices and readers in the solver's coordinates s.

    Attributes
    ----------
    kind : "fe" or "modal"
    M, C, K : (n_s, n_s) — sparse (fe) or dense (modal)
    B : (n_droppers, n_s) — dropper elongation operator
    support_rows : (n_supports, n_s) — contact-wire displacement at the masts
    basis : (n_free, n_s) or None — FE free-DOF displacement = basis @ s (modal only)
    rayleigh : (alpha [1/s], beta [s]) where C is alpha M + beta K (FE, Rayleigh damping),
        else None: a solver may then form C x as alpha M x + beta K x
    bordered : the compiled loop's form of bordered-diagonal M, C, K (the Craig-Bampton
        coordinates, :func:`craig_bampton_structure`): ``(diagonals (3, n) of K, M, C, borders
        of K, M, C)``, each border ``(Et (w, nq), spans (n_spans, 3), F (nb, nb))``
        (:mod:`pantodyn.solvers.compiled.bordered`); None otherwise
    """

    kind: str
    cat: Catenary
    M: object
    C: object
    K: object
    B: object
    support_rows: object
    basis: np.ndarray | None = None
    rayleigh: tuple[float, float] | None = None
    bordered: tuple | None = None
    _free_index: np.ndarray = field(default=None, repr=False)
    _reader_cache: dict = field(default_factory=dict, repr=False)

    @property
    def n(self) -> int:
        return self.M.shape[0]

    @property
    def dropper_static_elongation(self) -> np.ndarray:
        return self.cat.static.dropper_elongation

    @property
    def dropper_tension_stiffness(self) -> np.ndarray:
        return self.cat.static.dropper_stiffness

    @property
    def compression_ratio(self) -> float:
        return self.cat.compression_ratio

    def wire_point(self, x: float, element: int | None = None) -> WirePoint:
        """Contact-wire readers at x in local form (see :class:`WirePoint`).

        ``element`` says which element's shape functions to use (by default the one containing
        x, the right one at a node): curvatures jump at nodes, and a time step that ends on a
        node must end on its own element.
        """
        xs = self._node_x()
        e = bisect.bisect_right(xs, x) - 1 if element is None else int(element)
        e = min(max(e, 0), len(xs) - 2)
        last = self._reader_cache.get("last")
        if last is not None and last[0] == (x, e):
            return last[1]  # a step's end read again (the constraint check, the gap)
        h = xs[e + 1] - xs[e]
        S = beam.shape_functions_scalar((x - xs[e]) / h, h)  # (3, 4)
        static_dofs, ok, rows, basis_rows = self._element_readers(e)
        static = S @ static_dofs
        weights = S if ok is None else S[:, ok]
        if basis_rows is not None:
            weights = weights @ basis_rows
        wp = WirePoint(rows, weights, float(static[0]), float(static[1]), float(static[2]))
        self._reader_cache["last"] = ((x, e), wp)
        return wp

    def _node_x(self) -> list:
        """The mesh's node positions [m] as a list (bisect on it is the fast scalar lookup)."""
        if "x" not in self._reader_cache:
            self._reader_cache["x"] = self.cat.mesh.x.tolist()
        return self._reader_cache["x"]

    def _element_readers(self, e: int):
        """Per element (cached): the static state at its contact-wire DOFs, which of them are
        free (None: all), and the coordinates of s they touch (FE: the free DOFs; modal: all,
        through the basis rows)."""
        cache = self._reader_cache
        if e not in cache:
            base = DOF_PER_NODE * e + WIRE_OFFSET["contact_wire"]
            dofs = np.array([base, base + 1, base + DOF_PER_NODE, base + DOF_PER_NODE + 1])
            idx = self._free_index[dofs]
            ok = idx >= 0
            static = self.cat.static.u[dofs]
            if self.kind == "fe":
                cache[e] = (static, None if ok.all() else ok, idx[ok], None)
            else:
                cache[e] = (
                    static,
                    None if ok.all() else ok,
                    np.arange(self.n),
                    basis_rows(self.basis, idx[ok]),
                )
        return cache[e]

    def contact_data(self, x: float, element: int | None = None):
        """Contact-wire readers at x: (n, n1, n2, zs, zs1, zs2), dense.

        ``n, n1, n2`` give displacement, slope and curvature as linear forms of s; ``zs, zs1,
        zs2`` are the static height [m], slope and curvature [1/m], interpolated with the same
        Hermite shape functions as the dynamic field. ``element`` as in :meth:`wire_point`.
        """
        wp = self.wire_point(x, element)
        if self.kind == "fe":
            out = np.zeros((3, self.n))
            out[:, wp.rows] = wp.weights
        else:
            out = wp.weights  # already dense: every coordinate, in order
        return out[0], out[1], out[2], wp.zs, wp.zs1, wp.zs2

    def contact_vectors(self, x: float):
        """(n, n1, n2): contact-wire displacement, slope, curvature at x as linear forms."""
        return self.contact_data(x)[:3]

    def static_profile(self, x: float):
        """Static contact-wire height, slope and curvature at x [m, -, 1/m]."""
        return self.contact_data(x)[3:]

    def to_fe(self, s: np.ndarray) -> np.ndarray:
        """FE free-DOF displacements of a state vector s."""
        return s if self.basis is None else self.basis @ s


def matvec(A):
    """x -> A @ x for a fixed matrix, with the least overhead per call.

    For a CSR matrix the product is scipy's own compiled kernel called directly (the operator
    ``@`` costs as much again in argument checks at the size of one time step's vectors);
    the result is the same to the last bit. Dense matrices use ``@``, diagonal ones an
    elementwise product.
    """
    if not sp.issparse(A):
        A = np.asarray(A)
        d = np.diag(A).copy() if A.ndim == 2 and A.shape[0] == A.shape[1] else None
        if d is not None and np.count_nonzero(A) == np.count_nonzero(d):
            # diagonal (a modal basis' M, C, K): the product is elementwise, and the same to
            # the last bit as A @ x (the off-diagonal terms add exact zeros)
            return lambda x: d * x
        return lambda x: A @ x
    A = sp.csr_matrix(A)
    try:
        from scipy.sparse._sparsetools import csr_matvec
    except ImportError:  # pragma: no cover - a scipy without the private kernel
        return lambda x: A @ x
    n_row, n_col = A.shape
    indptr, indices, data = A.indptr, A.indices, A.data

    def product(x):
        y = np.zeros(n_row)
        csr_matvec(n_row, n_col, indptr, indices, data, np.ascontiguousarray(x, float), y)
        return y

    return product


def _free_index(cat: Catenary) -> np.ndarray:
    idx = -np.ones(cat.n_dof, dtype=int)
    idx[cat.free] = np.arange(len(cat.free))
    return idx


def _free_rows(cat: Catenary, dofs) -> sp.csr_matrix:
    idx = _free_index(cat)[np.asarray(dofs)]
    rows = np.flatnonzero(idx >= 0)
    return sp.csr_matrix((np.ones(len(rows)), (rows, idx[rows])), shape=(len(dofs), len(cat.free)))


def _clean_diagonal(A: np.ndarray, tol: float = 1e-10) -> np.ndarray:
    """A projected matrix, made exactly diagonal when its off-diagonal part is round-off
    (mass-normalised eigenvectors and Ritz vectors diagonalise M and K; Rayleigh C too)."""
    A = 0.5 * (A + A.T)
    d = np.diag(A).copy()
    off = A - np.diag(d)
    scale = max(np.abs(d).max(), 1e-300)
    return np.diag(d) if np.abs(off).max() <= tol * scale else A


def _project(basis: np.ndarray, A) -> np.ndarray:
    """basis^T A basis for a sparse A, made exactly diagonal when its off-diagonal part is
    round-off (see :func:`_clean_diagonal`).

    The basis of a modal run diagonalises M and K (and Rayleigh C) by construction, so the
    diagonal is computed first, in O(n m), and the rest is checked by two random probes
    (``basis^T A basis r - d r``, also O(n m)) instead of forming the m x m product (O(n m^2):
    4 s for 2578 vectors on 4560 DOFs). A probe cannot miss an off-diagonal part far above
    round-off; if it finds one, the full product is formed and cleaned as before.
    """
    AB = np.asarray(A @ basis)
    d = np.einsum("ij,ij->j", basis, AB)
    m = len(d)
    r = np.random.default_rng(0).standard_normal((m, 2))
    off = basis.T @ (AB @ r) - d[:, None] * r
    scale = max(np.abs(d).max(), 1e-300)
    if np.abs(off).max() <= 1e-10 * scale * np.sqrt(m):
        return np.diag(d)
    return _clean_diagonal(basis.T @ AB)


def fe_structure(cat: Catenary, damping: Damping) -> Structure:
    """The full FE model on its free DOFs."""
    if damping.kind == "modal":
        raise ValueError(
            "damping.kind = 'modal' is defined on modes only: the direct solver needs "
            "'rayleigh' or 'viscous' damping"
        )
    f = cat.free
    C = damping_matrix(cat, damping)
    return Structure(
        kind="fe",
        cat=cat,
        M=cat.M[f][:, f].tocsr(),
        C=C[f][:, f].tocsr(),
        K=cat.K[f][:, f].tocsr(),
        B=cat.B_droppers[:, f].tocsr(),
        support_rows=_free_rows(cat, cat.mesh.dof("contact_wire", cat.mesh.support_nodes)),
        rayleigh=(damping.alpha, damping.beta) if damping.kind == "rayleigh" else None,
        _free_index=_free_index(cat),
    )


def modal_structure(cat: Catenary, basis: np.ndarray, damping: Damping, omega=None) -> Structure:
    """Galerkin projection of the FE model on a basis (n_free, m).

    With modal damping, ``omega`` gives the basis' circular frequencies.
    """
    f = cat.free
    Mf, Kf = cat.M[f][:, f], cat.K[f][:, f]
    M = _project(basis, Mf)
    K = _project(basis, Kf)
    if damping.kind == "modal":
        if omega is None:
            raise ValueError("modal damping needs the basis' frequencies")
        C = np.diag(2.0 * damping.ratio * np.asarray(omega))
    else:
        Cf = damping_matrix(cat, damping)[f][:, f]
        C = _project(basis, Cf)
    rows = _free_rows(cat, cat.mesh.dof("contact_wire", cat.mesh.support_nodes))
    return Structure(
        kind="modal",
        cat=cat,
        M=M,
        C=C,
        K=K,
        B=np.asarray(cat.B_droppers[:, f] @ basis),
        support_rows=np.asarray(rows @ basis),
        basis=basis,
        _free_index=_free_index(cat),
    )


def basis_rows(basis, idx: np.ndarray) -> np.ndarray:
    """Rows ``idx`` (any shape) of a basis (n_free, m), dense or sparse, as a dense array
    (idx.shape + (m,))."""
    idx = np.asarray(idx)
    if sp.issparse(basis):
        rows = sp.csr_matrix(basis)[idx.ravel()].toarray()
    else:
        rows = np.asarray(basis)[idx.ravel()]
    return rows.reshape(idx.shape + (basis.shape[1],))


#: [-] K_qb (the coupling of the components' coordinates to the interface in K, zero but for
#: round-off) is dropped where every entry is below this fraction of sqrt(lam_i K_bb,jj)
K_QB_RTOL = 1e-10


def craig_bampton_structure(cat: Catenary, cb, damping: Damping) -> Structure:
    """The line in the Craig-Bampton coordinates ``r = [q; u_b]`` of ``cb``
    (:class:`pantodyn.fem.components.CraigBampton`): u = T r, no reduced eigen-solve.

    M, C, K are bordered-diagonal, (n, n) sparse with n = nq + nb: each span's coordinates
    M- and K-orthonormal among themselves (``M_qq = I``, ``K_qq = diag(lam)``: the Rayleigh-Ritz
    step of each span, to round-off, which is dropped here as the modal path drops the
    projection's off-diagonal round-off), coupled to their own span's interface DOFs only
    (``M_qb``, ``K_qb``), and the interface block ``M_bb``, ``K_bb``. Rayleigh damping only:
    ``C = alpha M + beta K`` keeps the form (a viscous C projected would couple each span's
    coordinates among themselves).

    Newmark's and HHT-alpha's steps, the contact constraint and the dropper rows do not depend
    on the coordinates chosen in a subspace, so a run here gives what ``modal-newmark`` gives
    on the component basis (which orthonormalises the same subspace) to round-off
    (tests/verification/test_craig_bampton.py).
    """
    if damping.kind != "rayleigh":
        raise ValueError(
            f"damping.kind = {damping.kind!r}: modal.coordinates = 'craig-bampton' needs "
            "'rayleigh' damping (C = alpha M + beta K keeps the coordinates' bordered form)"
        )
    nq, nb = cb.nq, cb.nb
    n = nq + nb
    # each span's border block: its rows lo..hi-1, w columns from s0 (its masts' DOFs)
    widths = cb.border[:, 1] - cb.border[:, 0]
    w = min(max(int(widths.max(initial=0)), 1), nb)
    spans = np.array(
        [
            (lo, hi, min(int(cb.border[c, 0]), nb - w))
            for c, (lo, hi) in enumerate(zip(cb.offsets[:-1], cb.offsets[1:], strict=True))
        ],
        dtype=np.int64,
    ).reshape(-1, 3)
    start = np.repeat(spans[:, 2], spans[:, 1] - spans[:, 0])
    cols = start[:, None] + np.arange(w)[None, :]  # (nq, w)
    rows_q = np.arange(nq)[:, None]

    def strip(A_qb):
        E = A_qb[rows_q, cols]
        # nothing outside the blocks (the partition's: a span touches its masts only)
        outside = np.abs(A_qb).sum() - np.abs(E).sum()
        if outside > 1e-12 * max(np.abs(A_qb).sum(), 1e-300):
            raise ValueError("the Craig-Bampton coupling reaches beyond a span's own masts")
        return E

    a, b = float(damping.alpha), float(damping.beta)
    E_M, E_K = strip(cb.M_qb), strip(cb.K_qb)
    # K_qb = Q^T (K_ii Psi + K_ib) is zero but for the round-off of the constraint modes'
    # solve (1.5e-13 of sqrt(lam_i K_bb,jj) on the EN 50318 line): dropped, as the modal path
    # drops its projection's off-diagonal round-off, so that K's border is empty and C's
    # (alpha M's) and the step matrix' are multiples of M's
    scale = np.sqrt(np.outer(np.abs(cb.lam), np.abs(np.diag(cb.K_bb))))[rows_q, cols]
    k_qb_dropped = bool(np.all(np.abs(E_K) <= K_QB_RTOL * scale))
    if k_qb_dropped:
        E_K = np.zeros_like(E_K)
    F_M = np.ascontiguousarray(0.5 * (cb.M_bb + cb.M_bb.T))
    F_K = np.ascontiguousarray(0.5 * (cb.K_bb + cb.K_bb.T))
    d_M = np.concatenate([np.ones(nq), np.zeros(nb)])
    d_K = np.concatenate([cb.lam, np.zeros(nb)])
    forms = {
        "K": (d_K, E_K, F_K),
        "M": (d_M, E_M, F_M),
        "C": (a * d_M + b * d_K, a * E_M + b * E_K, a * F_M + b * F_K),
    }

    def assemble(d, E, F):
        r = np.repeat(np.arange(nq), w)
        c = nq + cols.ravel()
        top = sp.coo_matrix((E.ravel(), (r, c)), (n, n))
        Fb = sp.coo_matrix(F)
        inter = sp.coo_matrix((Fb.data, (Fb.row + nq, Fb.col + nq)), (n, n))
        return (sp.diags(d) + top + top.T + inter).tocsr()

    mats = {k: assemble(*v) for k, v in forms.items()}
    T = cb.T.tocsr()
    f = cat.free
    rows = _free_rows(cat, cat.mesh.dof("contact_wire", cat.mesh.support_nodes))

    def border(key):
        E = forms[key][1]
        if key == "K" and k_qb_dropped or key == "C" and k_qb_dropped and a == 0.0:
            E = np.zeros((nq, 0))  # (no border: the kernels skip it)
        return (np.ascontiguousarray(E.T), spans, np.ascontiguousarray(forms[key][2]))

    bordered = (
        np.stack([forms[k][0] for k in ("K", "M", "C")]),
        tuple(border(k) for k in ("K", "M", "C")),
    )
    return Structure(
        kind="modal",
        cat=cat,
        M=mats["M"],
        C=mats["C"],
        K=mats["K"],
        B=sp.csr_matrix(cat.B_droppers[:, f] @ T),
        support_rows=sp.csr_matrix(rows @ T),
        basis=T,
        rayleigh=(a, b),
        bordered=bordered,
        _free_index=_free_index(cat),
    )
