r"""Lumped-mass pantograph: a chain of masses, the head first, the last tied to the car body.

Equations of motion (seed Eq. 7 for three masses), z up, y measured from the working height
(y_0 = z of the head, the same coordinate as the contact wire's height):

.. math:: M \ddot y + C \dot y + K (y - y_{ref}) = F_{up}\, e_j - F_c\, e_0

with F_up the static uplift (plus the aerodynamic force) on mass j and F_c the contact force
(pushing the head down). The spring references y_ref are chosen so that y = 0 with F_c = F_0
is an equilibrium: against a static wire at z = 0 the static contact force equals the static
uplift force, whichever mass the uplift acts on. The constant right-hand side is kept as
``force = F_up e_j + K y_ref``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..config.schema import Pantograph


@dataclass(frozen=True)
class LumpedPantograph:
    """Matrices of the chain, head first.

    Attributes
    ----------
    mass : (n,) [kg]
    stiffness : (n, n) [N/m]
    damping : (n, n) [N*s/m]
    force : (n,) [N] — constant forces: uplift (+ aerodynamic) plus the spring preloads
    static_uplift_force : float [N] — F_0
    """

    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    force: np.ndarray
    static_uplift_force: float

    @property
    def n(self) -> int:
        return len(self.mass)

    def static_position(self, head_z: float, contact_force: float | None = None):
        """Static displacements y (n,) with the head held at head_z, and the contact force.

        The head is prescribed; the other masses are in equilibrium; the contact force is the
        head's equilibrium residual.
        """
        K, F = self.stiffness, self.force
        y = np.zeros(self.n)
        y[0] = head_z
        if self.n > 1:
            r = slice(1, None)
            y[r] = np.linalg.solve(K[r, r], F[r] - K[r, 0] * head_z)
        fc = F[0] - K[0] @ y
        return y, float(fc)


def _chain(values) -> np.ndarray:
    """(n, n) matrix of springs/dashpots between i and i+1, the last one to ground."""
    v = np.asarray(values, dtype=float)
    n = len(v)
    A = np.zeros((n, n))
    for i in range(n):
        A[i, i] += v[i]
        if i + 1 < n:
            A[i + 1, i + 1] += v[i]
            A[i, i + 1] -= v[i]
            A[i + 1, i] -= v[i]
    return A


def lumped_pantograph(p: Pantograph, speed_kmh: float = 0.0) -> LumpedPantograph:
    """Build the chain from the config; the aerodynamic force is evaluated at ``speed_kmh``."""
    n = len(p.masses)
    K = _chain(p.stiffness)
    C = _chain(p.damping)
    j = p.uplift_mass % n
    a, b, c = p.aerodynamic
    f_up = np.zeros(n)
    f_up[j] = p.static_uplift_force + a * speed_kmh**2 + b * speed_kmh + c
    # references: at y = 0 the springs carry F_0 from mass j up to the head
    f0 = np.zeros(n)
    f0[j] += p.static_uplift_force
    f0[0] -= p.static_uplift_force
    y_ref = -np.linalg.lstsq(K, f0, rcond=None)[0]
    return LumpedPantograph(
        mass=np.asarray(p.masses, dtype=float),
        stiffness=K,
        damping=C,
        force=f_up + K @ y_ref,
        static_uplift_force=float(p.static_uplift_force),
    )
