r"""Natural modes of the catenary linearised about its static state (all droppers taut).

Solves ``K phi = omega^2 M phi`` on the free DOFs with a sparse shift-invert Lanczos
eigensolver (ARPACK via :func:`scipy.sparse.linalg.eigsh`), mass-normalised so that
``Phi^T M Phi = I``. :func:`wire_field` evaluates any field (a mode, the static shape) with
the element's own Hermite shape functions, so slopes and curvatures are consistent with the FE
model, as the moving contact point needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as spla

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
) -> ModeSet:
    """The lowest ``n_modes`` modes, or all modes below ``max_freq`` [Hz].

    Parameters
    ----------
    cat : Catenary
    n_modes : int, optional
    max_freq : float, optional
        [Hz]; the solve grows its request until the highest mode found lies above it.
    """
    if (n_modes is None) == (max_freq is None):
        raise ValueError("compute_modes: give exactly one of n_modes or max_freq")
    M, K = cat.free_matrices()
    n_free = M.shape[0]
    wanted = n_modes if n_modes is not None else _string_mode_estimate(cat, max_freq or 0.0)
    if n_free <= DENSE_LIMIT or (n_free <= DENSE_MAX and wanted >= DENSE_FRACTION * n_free):
        return _dense_modes(cat, M, K, n_modes, max_freq)
    if wanted > ARPACK_MAX:
        what = f"n_modes = {n_modes}" if n_modes is not None else f"max_freq = {max_freq:g} Hz"
        raise ValueError(
            f"modal basis: {what} asks for about {wanted} modes of {n_free} free DOFs, beyond "
            f"the dense eigensolver ({DENSE_MAX} DOFs) and ARPACK (~{ARPACK_MAX} modes, hours "
            "here); use a coarser mesh (mesh.element_length = 0.25 m: 8800 DOFs on the "
            "EN 50318 line), fewer spans or a lower modal.max_freq"
        )
    # shift slightly below zero: K is positive definite, so the factorisation is safe and the
    # lowest modes are the best converged
    sigma = -1.0
    if n_modes is not None:
        if not 1 <= n_modes < n_free:
            raise ValueError(f"n_modes = {n_modes}: must be in [1, {n_free - 1}]")
        w2, vec = _eigsh(K, M, n_modes, sigma)
    else:
        if max_freq <= 0:
            raise ValueError(f"max_freq = {max_freq}: must be > 0 Hz")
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
#: beyond DENSE_MAX, the most modes asked of ARPACK: its cost grows like n k^2 (1692 modes of
#: 4560 DOFs took 199-1424 s), so the EN 50318 line's ~2300 modes below 150 Hz at h = 0.125 m
#: (17 600 DOFs) would take hours; such a request is refused with advice instead
ARPACK_MAX = 1000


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
    w2, vec = spla.eigsh(K, k=k, M=M, sigma=sigma, which="LM", mode="normal")
    order = np.argsort(w2)
    return w2[order], vec[:, order]
