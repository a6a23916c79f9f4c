"""Mesh and sparse assembly of the two-wire catenary FE model.

Both wires share the node positions ``x``. The DOFs are ordered node by node, so that the
matrices are banded (droppers join DOFs of the same node)::

    4*i + 0 : messenger vertical displacement w_m [m]
    4*i + 1 : messenger slope w_m' [-]
    4*i + 2 : contact wire vertical displacement w_c [m]
    4*i + 3 : contact wire slope w_c' [-]

Displacements are measured from straight horizontal reference lines: z = system height for
the messenger and z = 0 for the contact wire.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..catenary.geometry import LineGeometry
from ..config.schema import Wire
from . import beam

DOF_PER_NODE = 4
WIRE_OFFSET = {"messenger": 0, "contact_wire": 2}


@dataclass(frozen=True)
class Mesh:
    """Nodes of the FE model and where the line's components sit on them.

    Attributes
    ----------
    x : (n_nodes,) array [m] — node positions, increasing
    support_nodes : (n_spans + 1,) int array — node of each mast
    dropper_nodes : (n_droppers,) int array — node of each dropper
    """

    x: np.ndarray
    support_nodes: np.ndarray
    dropper_nodes: np.ndarray

    @property
    def n_nodes(self) -> int:
        return len(self.x)

    @property
    def n_dof(self) -> int:
        return DOF_PER_NODE * len(self.x)

    @property
    def element_lengths(self) -> np.ndarray:
        return np.diff(self.x)

    def dof(self, wire: str, nodes, slope: bool = False) -> np.ndarray:
        """Global DOF index of a wire's displacement (or slope) at the given node(s)."""
        return DOF_PER_NODE * np.asarray(nodes) + WIRE_OFFSET[wire] + int(slope)


def build_mesh(geom: LineGeometry, element_length: float) -> Mesh:
    """Nodes at the anchors, masts and droppers, with no element longer than element_length."""
    key = np.concatenate([[geom.x_start, geom.x_end], geom.support_x, geom.dropper_x])
    key = np.unique(np.round(key, 9))
    pieces = [key[:1]]
    for a, b in zip(key[:-1], key[1:], strict=True):
        n = max(1, int(np.ceil((b - a) / element_length - 1e-9)))
        pieces.append(np.linspace(a, b, n + 1)[1:])
    x = np.concatenate(pieces)

    def nodes_at(positions):
        idx = np.searchsorted(x, np.round(positions, 9) - 1e-7)
        assert np.allclose(x[idx], positions, atol=1e-6)
        return idx

    return Mesh(x=x, support_nodes=nodes_at(geom.support_x), dropper_nodes=nodes_at(geom.dropper_x))


def _wire_matrices(mesh: Mesh, wire: Wire, offset: int, viscous: float):
    h = mesh.element_lengths
    n_el = len(h)
    rows, cols, kv, mv = [], [], [], []
    for e in range(n_el):
        dofs = DOF_PER_NODE * np.array([e, e, e + 1, e + 1]) + offset + np.array([0, 1, 0, 1])
        ke = beam.bending_stiffness(h[e], wire.bending_stiffness) + beam.geometric_stiffness(
            h[e], wire.tension
        )
        me = beam.consistent_mass(h[e], wire.linear_mass)
        rows.append(np.repeat(dofs, 4))
        cols.append(np.tile(dofs, 4))
        kv.append(ke.ravel())
        mv.append(me.ravel())
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    shape = (mesh.n_dof, mesh.n_dof)
    K = sp.csr_matrix((np.concatenate(kv), (rows, cols)), shape=shape)
    M = sp.csr_matrix((np.concatenate(mv), (rows, cols)), shape=shape)
    # distributed dashpots c*w_dot have the same consistent matrix as the mass, scaled by c/rhoA
    C = M * (viscous / wire.linear_mass)
    return K, M, C


def assemble_wires(mesh: Mesh, messenger: Wire, contact_wire: Wire, viscous=(0.0, 0.0)):
    """Stiffness, consistent mass and distributed viscous damping of both wires.

    Returns
    -------
    K, M, C : scipy.sparse.csr_matrix, each (n_dof, n_dof)
    """
    Km, Mm, Cm = _wire_matrices(mesh, messenger, WIRE_OFFSET["messenger"], viscous[0])
    Kc, Mc, Cc = _wire_matrices(mesh, contact_wire, WIRE_OFFSET["contact_wire"], viscous[1])
    return (Km + Kc).tocsr(), (Mm + Mc).tocsr(), (Cm + Cc).tocsr()


def wire_gravity_load(mesh: Mesh, wire: str, linear_mass: float, gravity: float) -> np.ndarray:
    """Consistent nodal loads [N, N*m] of a wire's self-weight (acting in -z)."""
    f = np.zeros(mesh.n_dof)
    h = mesh.element_lengths
    q = -linear_mass * gravity
    off = WIRE_OFFSET[wire]
    n = np.arange(len(h))
    np.add.at(f, DOF_PER_NODE * n + off, q * h / 2)
    np.add.at(f, DOF_PER_NODE * n + off + 1, q * h * h / 12)
    np.add.at(f, DOF_PER_NODE * (n + 1) + off, q * h / 2)
    np.add.at(f, DOF_PER_NODE * (n + 1) + off + 1, -q * h * h / 12)
    return f


def diagonal_matrix(n_dof: int, dofs, values) -> sp.csr_matrix:
    """Sparse diagonal matrix, values summed at the given DOFs (point masses, ground springs)."""
    d = np.zeros(n_dof)
    np.add.at(d, np.asarray(dofs, dtype=int), np.asarray(values, dtype=float))
    return sp.diags(d, format="csr")


def dropper_matrix(mesh: Mesh, stiffness) -> sp.csr_matrix:
    """Stiffness of two-node springs joining messenger and contact wire at the dropper nodes.

    ``stiffness`` has one value per dropper (0 for a dropper taken out, e.g. slack).
    """
    a = mesh.dof("messenger", mesh.dropper_nodes)
    b = mesh.dof("contact_wire", mesh.dropper_nodes)
    k = np.asarray(stiffness, dtype=float)
    rows = np.concatenate([a, b, a, b])
    cols = np.concatenate([a, b, b, a])
    vals = np.concatenate([k, k, -k, -k])
    return sp.csr_matrix((vals, (rows, cols)), shape=(mesh.n_dof, mesh.n_dof))


def dropper_elongation_operator(mesh: Mesh) -> sp.csr_matrix:
    """(n_droppers, n_dof) matrix B with B @ u = change of each dropper's elongation [m].

    A dropper lengthens when the messenger rises or the contact wire falls.
    """
    nd = len(mesh.dropper_nodes)
    a = mesh.dof("messenger", mesh.dropper_nodes)
    b = mesh.dof("contact_wire", mesh.dropper_nodes)
    rows = np.concatenate([np.arange(nd), np.arange(nd)])
    cols = np.concatenate([a, b])
    vals = np.concatenate([np.ones(nd), -np.ones(nd)])
    return sp.csr_matrix((vals, (rows, cols)), shape=(nd, mesh.n_dof))
