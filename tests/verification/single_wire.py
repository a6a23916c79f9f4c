"""One pinned wire built with pantodyn's own assembly, for comparisons with closed forms.

The wire is the contact wire of a two-wire :class:`~pantodyn.fem.assembly.Mesh` with no
supports and no droppers; only its DOFs are kept, less the end displacements (pinned ends,
free end rotations).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from pantodyn.config.schema import Wire
from pantodyn.fem import beam
from pantodyn.fem.assembly import Mesh, assemble_wires

WIRE = "contact_wire"


@dataclass(frozen=True)
class PinnedWire:
    """A pinned wire's FE matrices restricted to its free DOFs.

    Attributes
    ----------
    mesh : Mesh
    free : (n_free,) int array — global DOFs kept (contact-wire DOFs less the end w DOFs)
    K, M : (n_free, n_free) sparse CSC — stiffness [N/m, ...] and consistent mass [kg, ...]
    wire : Wire — the wire's data
    """

    mesh: Mesh
    free: np.ndarray
    K: sp.csc_matrix
    M: sp.csc_matrix
    wire: Wire

    @property
    def element_length(self) -> float:
        return float(self.mesh.element_lengths.max())

    def nodal_deflection(self, u_free: np.ndarray) -> np.ndarray:
        """(n_nodes,) w at the nodes from a vector on the free DOFs."""
        return self.full(u_free)[self.mesh.dof(WIRE, np.arange(self.mesh.n_nodes))]

    def full(self, u_free: np.ndarray) -> np.ndarray:
        """(n_dof,) full-length vector, zero at the pinned DOFs."""
        u = np.zeros(self.mesh.n_dof)
        u[self.free] = u_free
        return u

    def point_load(self, node: int, force: float) -> np.ndarray:
        """Load vector on the free DOFs of a point force [N] (positive up) at a node."""
        f = np.zeros(self.mesh.n_dof)
        f[self.mesh.dof(WIRE, node)] = force
        return f[self.free]


def pinned_wire(length, n_elements, tension, linear_mass, bending_stiffness) -> PinnedWire:
    """Uniform mesh of n_elements on [0, length], assembled by pantodyn.fem.assembly."""
    mesh = Mesh(
        x=np.linspace(0.0, length, n_elements + 1),
        support_nodes=np.array([], dtype=int),
        dropper_nodes=np.array([], dtype=int),
    )
    wire = Wire(tension=tension, linear_mass=linear_mass, bending_stiffness=bending_stiffness)
    K, M, _ = assemble_wires(mesh, wire, wire)
    nodes = np.arange(mesh.n_nodes)
    dofs = np.union1d(mesh.dof(WIRE, nodes), mesh.dof(WIRE, nodes, slope=True))
    free = np.setdiff1d(dofs, mesh.dof(WIRE, [0, mesh.n_nodes - 1]))
    return PinnedWire(
        mesh=mesh, free=free, K=K[free][:, free].tocsc(), M=M[free][:, free].tocsc(), wire=wire
    )


def dense_frequencies(wire: PinnedWire, n_modes: int):
    """Lowest natural frequencies [Hz] by the dense LAPACK solver (scipy.linalg.eigh).

    Returns
    -------
    f : (n_modes,) [Hz]
    roundoff : (n_modes,) [-] — bound on the relative round-off of each f, before the factor
        in tests/tolerances.py: the solver is backward stable, so an eigenvalue carries an
        absolute error of order eps * lambda_max, i.e. eps * lambda_max / (2 lambda_n) in f.
        lambda_max is bounded from above by the largest element eigenvalue (Irons' bound:
        assembly and constraints cannot raise the highest eigenvalue above the elements').
    """
    lam = sla.eigh(
        wire.K.toarray(), wire.M.toarray(), eigvals_only=True, subset_by_index=[0, n_modes - 1]
    )
    lam_max = max(_element_max_eigenvalue(wire, h) for h in np.unique(wire.mesh.element_lengths))
    roundoff = 0.5 * np.finfo(float).eps * lam_max / lam
    return np.sqrt(lam) / (2 * np.pi), roundoff


def _element_max_eigenvalue(wire: PinnedWire, h: float) -> float:
    data = wire.wire
    Ke = beam.bending_stiffness(h, data.bending_stiffness) + beam.geometric_stiffness(
        h, data.tension
    )
    Me = beam.consistent_mass(h, data.linear_mass)
    return float(sla.eigh(Ke, Me, eigvals_only=True)[-1])


def shift_invert_frequencies(wire: PinnedWire, n_modes: int) -> np.ndarray:
    """Lowest natural frequencies [Hz] by sparse shift-invert Lanczos about 0 (as compute_modes).

    Used where the dense solver's eps * lambda_max round-off would hide errors below ~1e-9
    (fine meshes): shift-invert resolves the low modes relative to themselves. Two things keep
    its round-off small and repeatable: the slope DOFs are scaled by the element length (a
    congruence D K D, D M D, which leaves the eigenvalues unchanged but balances the rows of a
    beam stiffness, whose slope entries are h^2 times its displacement entries), and ARPACK
    starts from a fixed pseudo-random vector (a random start moved the finest-mesh errors of a
    bending case by up to 1 %; with the scaling and a fixed start, by nothing).
    """
    scale = np.where(_is_slope(wire), 1.0 / wire.element_length, 1.0)
    D = sp.diags(scale)
    K = (D @ wire.K @ D).tocsc()
    M = (D @ wire.M @ D).tocsc()
    v0 = np.random.default_rng(20170801).standard_normal(K.shape[0])
    lam = spla.eigsh(K, k=n_modes, M=M, sigma=0.0, which="LM", v0=v0, return_eigenvectors=False)
    return np.sqrt(np.sort(lam)) / (2 * np.pi)


def _is_slope(wire: PinnedWire) -> np.ndarray:
    """(n_free,) bool: which free DOFs are slopes."""
    slopes = wire.mesh.dof(WIRE, np.arange(wire.mesh.n_nodes), slope=True)
    return np.isin(wire.free, slopes)


def solve_static(wire: PinnedWire, f_free: np.ndarray) -> np.ndarray:
    """Static displacement on the free DOFs under the load f_free (sparse direct solve)."""
    return spla.spsolve(wire.K, f_free)


def loglog_slope(h, err) -> float:
    """Least-squares slope of ln(err) against ln(h)."""
    return float(np.polyfit(np.log(h), np.log(err), 1)[0])
