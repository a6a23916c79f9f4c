"""Structural damping of the catenary.

Three forms, chosen by ``damping.kind``:

- ``rayleigh``: ``C = alpha*M + beta*K`` with K the tangent stiffness about the static state;
  the damping ratio of a mode at omega is ``alpha/(2 omega) + beta*omega/2``.
- ``viscous``: distributed dashpots ``c*w_dot`` per unit length on each wire (the seed's
  Eqs. 1 and 3), assembled with the consistent (mass-like) matrix.
- ``modal``: one ratio ``zeta`` for every mode, ``2*zeta*omega_i`` on the diagonal of the modal
  damping matrix; it is defined on a modal basis only.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..config.schema import Damping
from .model import Catenary


def damping_matrix(cat: Catenary, damping: Damping) -> sp.csr_matrix:
    """Physical damping matrix [N*s/m] (n_dof, n_dof) for 'rayleigh' and 'viscous' damping."""
    if damping.kind == "rayleigh":
        return (damping.alpha * cat.M + damping.beta * cat.K).tocsr()
    if damping.kind == "viscous":
        return cat.C_viscous
    raise ValueError(
        "damping.kind = 'modal' has no physical damping matrix: use modal_damping() on a basis"
    )


def modal_damping(omega: np.ndarray, damping: Damping) -> np.ndarray:
    """Diagonal of the modal damping matrix, ``2 zeta_i omega_i`` [1/s], for 'rayleigh' and
    'modal' damping (for 'viscous', project :func:`damping_matrix` on the modes instead)."""
    omega = np.asarray(omega, dtype=float)
    if damping.kind == "modal":
        return 2.0 * damping.ratio * omega
    if damping.kind == "rayleigh":
        return damping.alpha + damping.beta * omega**2
    raise ValueError("damping.kind = 'viscous' is not modal: project damping_matrix() instead")


def rayleigh_ratio(omega, alpha: float, beta: float) -> np.ndarray:
    """Damping ratio of Rayleigh damping at circular frequency omega [rad/s]."""
    omega = np.asarray(omega, dtype=float)
    return alpha / (2.0 * omega) + beta * omega / 2.0
