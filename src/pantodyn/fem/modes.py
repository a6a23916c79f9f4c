r"""Natural modes of the catenary linearised about its static state (all droppers taut).

Solves ``K phi = omega^2 M phi`` on the free DOFs with a sparse shift-invert Lanczos
eigensolver (ARPACK via :func:`scipy.sparse.linalg.eigsh`), or dense LAPACK for small models,
or, for more modes than one ARPACK run can afford, by spectrum slicing with a completeness
proof from Sylvester's inertia (:func:`_sliced_eigenpairs`); mass-normalised so that
``Phi^T M Phi = I``. :func:`wire_field` evaluates any field (a mode, the static shape) with
the element's own Hermite shape functions, so slopes and curvatures are consistent with the FE
model, as the moving contact point needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as spla
from threadpoolctl import threadpool_limits

from . import beam
from .assembly import DOF_PER_NODE, WIRE_OFFSET, Mesh
from .model import Catenary


@dataclass(frozen=True)
class ModeSet:
    """Mass-normalised modes.

    Attributes
    ----------
    omega : (n_modes,) [rad/s] — circular natural frequencies, ascending
    vectors : (n_dof, n_modes) — full-length mode shapes (zero at constrained DOFs)
    mesh : Mesh — the mesh the vectors live on
    """

    omega: np.ndarray
    vectors: np.ndarray
    mesh: Mesh

    @property
    def frequencies_hz(self) -> np.ndarray:
        """[Hz] natural frequencies."""
        return self.omega / (2.0 * np.pi)

    @property
    def n_modes(self) -> int:
        return len(self.omega)

    def contact_wire_at(self, x):
        """Contact-wire modal displacement and its x-derivatives at position(s) x [m].

        Returns
        -------
        phi, dphi, ddphi : arrays (n_modes,) for scalar x, else (len(x), n_modes)
            [m/m_q], [1/m_q], [1/(m*m_q)] per unit modal coordinate.
        """
        return wire_field(self.mesh, self.vectors, "contact_wire", x)

    def messenger_at(self, x):
        """Messenger modal displacement and its x-derivatives at x (as contact_wire_at)."""
        return wire_field(self.mesh, self.vectors, "messenger", x)


def wire_field(mesh: Mesh, vectors: np.ndarray, wire: str, x):
    """Interpolate full-length DOF vector(s) of one wire at x with Hermite shape functions.

    Parameters
    ----------
    vectors : (n_dof,) or (n_dof, k) array
    wire : "messenger" or "contact_wire"
    x : float or array [m], within the mesh

    Returns
    -------
    w, dw, ddw : value, slope, curvature; shapes follow ``x`` then the trailing ``k``.
        At a node, the element to its right is used (the last element at the line's end).
    """
    scalar = np.ndim(x) == 0
    xa = np.atleast_1d(np.asarray(x, dtype=float))
    if np.any(xa < mesh.x[0] - 1e-9) or np.any(xa > mesh.x[-1] + 1e-9):
        raise ValueError(f"x outside the line [{mesh.x[0]}, {mesh.x[-1]}] m")
    e = np.clip(np.searchsorted(mesh.x, xa, side="right") - 1, 0, mesh.n_nodes - 2)
    h = mesh.x[e + 1] - mesh.x[e]
    xi = (xa - mesh.x[e]) / h
    N, dN, ddN = beam.shape_functions(xi, h)
    off = WIRE_OFFSET[wire]
    dofs = np.stack(
        [
            DOF_PER_NODE * e + off,
            DOF_PER_NODE * e + off + 1,
            DOF_PER_NODE * (e + 1) + off,
            DOF_PER_NODE * (e + 1) + off + 1,
        ],
        axis=-1,
    )
    v = np.asarray(vectors)
    vals = v[dofs]  # (nx, 4) or (nx, 4, k)
    if v.ndim == 1:
        out = [np.einsum("ij,ij->i", S, vals) for S in (N, dN, ddN)]
    else:
        out = [np.einsum("ij,ijk->ik", S, vals) for S in (N, dN, ddN)]
    if scalar:
        out = [o[0] for o in out]
    return tuple(out)


def _string_mode_estimate(cat: Catenary, max_freq: float) -> int:
    """Modes below max_freq of the two wires as free strings: 2 L f / c each."""
    length = cat.geometry.length
    wires = (cat.messenger, cat.contact_wire)
    return int(sum(2 * length * max_freq / np.sqrt(w.tension / w.linear_mass) for w in wires))


def compute_modes(
    cat: Catenary,
    n_modes: int | None = None,
    max_freq: float | None = None,
    _solver: str | None = None,
) -> ModeSet:
    """The lowest ``n_modes`` modes, or all modes below ``max_freq`` [Hz].

    Parameters
    ----------
    cat : Catenary
    n_modes : int, optional
    max_freq : float, optional
        [Hz]; the solve grows its request until the highest mode found lies above it.
    _solver : {"dense", "arpack", "sliced"}, optional
        Force one eigensolver (for tests); by default it is chosen by size: dense LAPACK for
        small models or many modes of up to DENSE_MAX DOFs, one ARPACK run for up to
        ARPACK_MAX modes, spectrum slicing (:func:`_sliced_eigenpairs`) beyond.
    """
    if (n_modes is None) == (max_freq is None):
        raise ValueError("compute_modes: give exactly one of n_modes or max_freq")
    M, K = cat.free_matrices()
    n_free = M.shape[0]
    wanted = n_modes if n_modes is not None else _string_mode_estimate(cat, max_freq or 0.0)
    if _solver is None:
        if n_free <= DENSE_LIMIT or (n_free <= DENSE_MAX and wanted >= DENSE_FRACTION * n_free):
            _solver = "dense"
        else:
            _solver = "arpack" if wanted <= ARPACK_MAX else "sliced"
    if _solver == "dense":
        return _dense_modes(cat, M, K, n_modes, max_freq)
    if wanted * n_free > MAX_BASIS_ENTRIES:
        what = f"n_modes = {n_modes}" if n_modes is not None else f"max_freq = {max_freq:g} Hz"
        raise ValueError(
            f"modal basis: {what} asks for about {wanted} modes of {n_free} free DOFs "
            f"({8e-9 * wanted * n_free:.1f} GB per copy of the basis, beyond the "
            f"{8e-9 * MAX_BASIS_ENTRIES:.1f} GB allowed); use a coarser mesh, fewer spans "
            "or a lower modal.max_freq"
        )
    if n_modes is not None and not 1 <= n_modes < n_free:
        raise ValueError(f"n_modes = {n_modes}: must be in [1, {n_free - 1}]")
    if max_freq is not None and max_freq <= 0:
        raise ValueError(f"max_freq = {max_freq}: must be > 0 Hz")
    if _solver == "sliced":
        target = np.inf if max_freq is None else (2 * np.pi * max_freq) ** 2
        w2, vec = _sliced_eigenpairs(K, M, target, n_modes)
        return _mode_set(cat, w2, vec)
    if _solver != "arpack":
        raise ValueError(f"_solver = {_solver!r}: one of 'dense', 'arpack', 'sliced'")
    # shift slightly below zero: K is positive definite, so the factorisation is safe and the
    # lowest modes are the best converged
    sigma = -1.0
    if n_modes is not None:
        w2, vec = _eigsh(K, M, n_modes, sigma)
    else:
        target = (2 * np.pi * max_freq) ** 2
        k = max(20, int(1.15 * _string_mode_estimate(cat, max_freq)) + 10)
        while True:
            k = min(k, n_free - 1)
            w2, vec = _eigsh(K, M, k, sigma)
            if w2[-1] > target or k == n_free - 1:
                break
            k = int(k * 1.6) + 10
        keep = w2 <= target
        w2, vec = w2[keep], vec[:, keep]
    return _mode_set(cat, w2, vec)


def _mode_set(cat, w2, vec) -> ModeSet:
    full = np.zeros((cat.n_dof, len(w2)))
    full[cat.free] = vec
    # a consistent sign: the largest contact-wire displacement of each mode is positive
    cw = full[DOF_PER_NODE * np.arange(cat.mesh.n_nodes) + WIRE_OFFSET["contact_wire"]]
    idx = np.argmax(np.abs(cw), axis=0)
    sign = np.sign(cw[idx, np.arange(len(w2))])
    sign[sign == 0] = 1.0
    full *= sign
    return ModeSet(omega=np.sqrt(np.maximum(w2, 0.0)), vectors=full, mesh=cat.mesh)


#: below this many free DOFs the dense symmetric solver (LAPACK) is faster than ARPACK
DENSE_LIMIT = 1500
#: up to this many free DOFs (0.8 GB per dense matrix) the dense solver is also used when many
#: modes are asked for: ARPACK's cost grows with the square of the modes wanted, LAPACK's not.
#: Measured on the EN 50318 preset (4560 free DOFs, one core): all 2249 modes below 150 Hz in
#: 46 s dense against 199 s of ARPACK for the 1692 below 100 Hz; on 4 spans (1824 DOFs) 898
#: modes in 2.1 s dense against ~30 s
DENSE_MAX = 10000
DENSE_FRACTION = 0.1
#: beyond DENSE_MAX, the most modes asked of one ARPACK run: its cost grows like n k^2 (1692
#: modes of 4560 DOFs took 199-1424 s); beyond it the spectrum is sliced
#: (:func:`_sliced_eigenpairs`), whose cost grows only linearly with the modes wanted
ARPACK_MAX = 1000
#: the largest basis computed, in entries (free DOFs x modes): 1.2 GB per copy of the basis in
#: float64; the EN 50318 line at h = 0.125 m needs 17 600 x ~2300 = 4e7 at 150 Hz; the default
#: modal basis (400 Hz, with its corrections 5541 vectors) is 9.8e7 and peaked at 6.5 GB
MAX_BASIS_ENTRIES = 150_000_000
#: eigenpairs asked of each shift-invert ARPACK run when slicing the spectrum
SLICE_MODES = 200


def _dense_modes(cat, M, K, n_modes, max_freq) -> ModeSet:
    import scipy.linalg as sla

    n_free = M.shape[0]
    if n_modes is not None and not 1 <= n_modes <= n_free:
        raise ValueError(f"n_modes = {n_modes}: must be in [1, {n_free}]")
    if max_freq is not None and max_freq <= 0:
        raise ValueError(f"max_freq = {max_freq}: must be > 0 Hz")
    w2, vec = sla.eigh(K.toarray(), M.toarray(), driver="gvd", check_finite=False)
    keep = (
        np.arange(n_modes)
        if n_modes is not None
        else np.flatnonzero(w2 <= (2 * np.pi * max_freq) ** 2)
    )
    return _mode_set(cat, w2[keep], vec[:, keep])


def _eigsh(K, M, k, sigma):
    # one BLAS thread: ARPACK's work is many small level-1/2 operations on vectors of n, where
    # threads only add synchronisation; on a busy machine they spin against each other.
    # Measured (4 spans at h = 0.125 m, 919 modes sliced, 2 cores with another job running):
    # 62.7 s with one thread against 150.2 s with two
    with threadpool_limits(limits=1, user_api="blas"):
        w2, vec = spla.eigsh(K, k=k, M=M, sigma=sigma, which="LM", mode="normal")
    order = np.argsort(w2)
    return w2[order], vec[:, order]


def _count_below(K, M, shift: float) -> int:
    """The number of eigenvalues of ``K phi = lam M phi`` below ``shift``, exactly.

    By Sylvester's law of inertia (M positive definite) it is the number of negative
    eigenvalues of ``A = K - shift M``, which equals the number of negative pivots ``D`` of
    ``A = L D L^T``. SuperLU with the natural ordering and no pivoting (threshold 0,
    symmetric mode) computes ``A = L U`` with a unit lower ``L``, that is ``U = D L^T``; for a
    banded matrix there is no fill outside the band. Without pivoting the factorisation could
    in principle lose accuracy through a small pivot, so its backward error is checked on a
    random vector: a small one means the count is exact for a matrix within round-off of ``A``,
    hence for ``A`` itself when ``shift`` lies in a gap of the spectrum (as the slicing's cuts
    do).

    Raises
    ------
    RuntimeError
        If SuperLU pivoted, a pivot is zero (``shift`` is an eigenvalue) or the backward error
        is not at round-off level: the count cannot be trusted.
    """
    A = (K - shift * M).tocsc()
    n = A.shape[0]
    lu = spla.splu(A, permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    identity = np.arange(n)
    if not (np.array_equal(lu.perm_r, identity) and np.array_equal(lu.perm_c, identity)):
        raise RuntimeError(f"inertia count at {shift:g}: the LDL^T factorisation pivoted")
    d = lu.U.diagonal()
    if np.any(d == 0.0) or not np.all(np.isfinite(d)):
        raise RuntimeError(f"inertia count at {shift:g}: a zero pivot (shift at an eigenvalue)")
    x = np.random.default_rng(0).standard_normal(n)
    residual = np.linalg.norm(A @ x - lu.L @ (lu.U @ x))
    scale = spla.norm(A, 1) * np.linalg.norm(x)
    if not residual <= INERTIA_BACKWARD_ERROR * scale:
        raise RuntimeError(
            f"inertia count at {shift:g}: LDL^T backward error {residual / scale:.1e} is not "
            "at round-off level"
        )
    return int(np.count_nonzero(d < 0.0))


#: the largest relative backward error |A x - L U x| / (|A|_1 |x|) accepted of the unpivoted
#: LDL^T: round-off is ~ band width x eps = 1e-15 here, growth through a small pivot shows as
#: orders of magnitude more
INERTIA_BACKWARD_ERROR = 1e-12


def _sliced_eigenpairs(K, M, target: float, n_modes: int | None = None, k: int = SLICE_MODES):
    """All eigenpairs with ``lam <= target`` (or the lowest ``n_modes``), by spectrum slicing.

    Each slice is one shift-invert ARPACK run, ``eigsh(K, M=M, sigma=s, k=k, which="LM")``,
    which returns the ``k`` eigenvalues nearest ``s``: a contiguous stretch of the spectrum.
    The slices are merged at cuts ``tau`` placed at the middle of a wide gap between found
    eigenvalues, each slice contributing exactly its eigenvalues in ``(previous tau, tau)``,
    so there are no duplicates. Completeness is proved, not assumed: at every cut the number of
    eigenvalues accepted so far must equal the exact count below the cut
    (:func:`_count_below`); a slice that fails is retried with more eigenpairs and a lower
    shift, and an error is raised if that fails too. The next shift is placed from the local
    spacing of the spectrum so that the slices overlap.

    Returns
    -------
    w2 : (m,) ascending eigenvalues; vec : (n, m) M-orthonormal eigenvectors
    """
    n = K.shape[0]
    lo = -1.0  # K is positive definite: no eigenvalue below the first cut
    if _count_below(K, M, lo) != 0:
        raise RuntimeError("modal basis: K - (-1) M is not positive definite")
    kept_w2: list[np.ndarray] = []
    kept_vec: list[np.ndarray] = []
    n_kept = 0
    sigma = lo
    while True:
        for attempt in range(SLICE_ATTEMPTS):
            k_run = min(int(k * 1.5**attempt), n - 1)
            w2, vec = _eigsh(K, M, k_run, sigma)
            above = w2 > lo
            final = w2[-1] > target or (n_modes is not None and n_kept + above.sum() >= n_modes)
            tau = _slice_cut(w2, lo, sigma, target if w2[-1] > target else None)
            take = above & (w2 < tau)
            if tau > lo and _count_below(K, M, tau) == n_kept + take.sum():
                break
            # a miss: reach further down and wider
            sigma = lo if sigma == lo else 0.5 * (lo + sigma)
        else:
            raise RuntimeError(
                f"modal basis: spectrum slicing could not verify the eigenvalues above "
                f"{lo:g} (rad/s)^2 against the exact inertia count after {SLICE_ATTEMPTS} tries"
            )
        kept_w2.append(w2[take])
        kept_vec.append(vec[:, take])
        n_kept += int(take.sum())
        if final and (tau > target or (n_modes is not None and n_kept >= n_modes)):
            break
        # the next shift: above the cut by SLICE_ADVANCE k local spacings (from the top quarter
        # of this slice), so that the next k nearest reach back below the cut (the spacing in
        # lam grows with lam for a string-like spectrum, which only widens the overlap)
        top = w2[-max(4, len(w2) // 4) :]
        spacing = (top[-1] - top[0]) / (len(top) - 1)
        lo = tau
        sigma = tau + SLICE_ADVANCE * k * spacing
    w2 = np.concatenate(kept_w2)
    vec = np.concatenate(kept_vec, axis=1)
    keep = w2 <= target if n_modes is None else np.arange(n_modes)
    return w2[keep], vec[:, keep]


#: tries per slice before slicing gives up (each with 1.5 times more eigenpairs)
SLICE_ATTEMPTS = 3
#: the next shift lies this many k-fractions of the local spacing above the cut. The catenary's
#: spectrum is banded (span-periodic droppers), so the spacing estimate is rough: 0.35 once left
#: the next slice short of the cut on the EN 50318 line (caught by the count, then retried)
SLICE_ADVANCE = 0.25


def _slice_cut(w2, lo, sigma, target):
    """Where to cut a slice: between ``target`` and the next eigenvalue found if the slice
    reaches past it, else in the middle of the widest relative gap among the found eigenvalues
    above both the shift and ``lo`` (the upper half of the slice, leaving the two outermost
    eigenvalues out)."""
    if target is not None:
        # above target, so that the count there covers every eigenvalue kept, and below the
        # next eigenvalue found
        above = w2[w2 > target]
        return 0.5 * (max(target, lo) + above[0])
    idx = np.flatnonzero((w2[:-3] >= max(sigma, lo)) & (w2[:-3] > lo))
    if len(idx) == 0:
        return lo  # nothing usable above the cut: the caller retries
    # the upper half: relative gaps are widest at the bottom of the spectrum, and a cut there
    # would waste most of the slice
    idx = idx[len(idx) // 2 :]
    gaps = (w2[idx + 1] - w2[idx]) / w2[idx + 1]
    i = idx[int(np.argmax(gaps))]
    return 0.5 * (w2[i] + w2[i + 1])
