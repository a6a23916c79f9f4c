r"""A diagonal (lumped) mass matrix of the catenary, for the explicit solver.

The consistent mass of a Hermite beam element of length h and linear mass rho A (DOFs w_1,
theta_1, w_2, theta_2) is (rho A h / 420) [[156, 22h, 54, -13h], [22h, 4h^2, 13h, -3h^2],
[54, 13h, 156, -22h], [-13h, -3h^2, -22h, 4h^2]]. Lumped here:

- a **displacement** DOF takes its row's sum over the displacement columns of the whole
  matrix: rho A h / 2 from each element it belongs to ((156 + 54) / 420), plus every point
  mass on it (clamps, half droppers, steady arms, support masses: diagonal in ``Catenary.M``)
  exactly. The total translational mass of each wire and of the line is kept;
- a **slope** DOF takes its consistent diagonal scaled as the displacement diagonals are by
  that lumping, 420 / 312 (Hinton, Rock & Zienkiewicz 1976, "HRZ"): 4 h^2/420 -> h^2/78 of
  rho A h per element end, the element's rotary inertia kept in proportion to its mass.

Both are the standard lumping of the element (Cook et al., *Concepts and Applications of
Finite Element Analysis*, 4th ed., sec. 11.3). The lumped model is another discretisation of
the same line: it converges to the same solution as h -> 0, with other errors at a given h
(docs/explicit.md measures them against the converged solutions).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .assembly import DOF_PER_NODE

#: a Hermite element's slope diagonal scaled as HRZ lumping scales its displacement diagonal
HRZ_SLOPE_FACTOR = 420.0 / 312.0


def is_slope(dof: np.ndarray) -> np.ndarray:
    """Whether each global DOF index is a slope (``4 i + 1``, ``4 i + 3``) [bool]."""
    return (np.asarray(dof) % DOF_PER_NODE) % 2 == 1


def lumped_mass(M: sp.spmatrix) -> np.ndarray:
    """The lumped mass (n_dof,) [kg, kg m^2] of a consistent catenary mass matrix (n_dof,
    n_dof) in the node-by-node DOF order of :mod:`~pantodyn.fem.assembly`.

    Displacement DOFs: row sums over the displacement columns; slope DOFs: their diagonal
    times :data:`HRZ_SLOPE_FACTOR` (module docstring). A DOF with no mass at all (none in the
    line's model) gets 0.
    """
    C = sp.coo_matrix(M)
    n = C.shape[0]
    out = np.zeros(n)
    trans = ~is_slope(C.row) & ~is_slope(C.col)
    np.add.at(out, C.row[trans], C.data[trans])
    slope = is_slope(np.arange(n))
    out[slope] = HRZ_SLOPE_FACTOR * sp.csr_matrix(M).diagonal()[slope]
    return out
