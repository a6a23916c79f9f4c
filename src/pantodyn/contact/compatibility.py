r"""Contact by displacement compatibility (seed Eqs. 8-14).

While in contact the head is not an unknown: its height, velocity and acceleration are those of
the contact wire under it (x = vt),

.. math::
    y_0 = z_s + w, \quad
    \dot y_0 = v z_s' + v w' + \dot w, \quad
    \ddot y_0 = v^2 z_s'' + v^2 w'' + 2 v \dot w' + \ddot w ,

with ``w = n . s`` and so on. Substituting ``y = T Q + s(t)`` into the equations of catenary
and pantograph and premultiplying by ``T^T`` eliminates the contact force (the null-space
method); the head's inertia, damping and stiffness then act on the wire through ``n`` and its
derivatives, which is the seed's Eq. 12. The contact force is recovered from the head's own
equation, ``F_c = F_0 - m_0 y_0'' - (C y')_0 - (K y)_0``. The constraint holds exactly (to
round-off) while in contact, since y_0 is computed from the wire: there is no drift to
control. Contact is lost when F_c would become negative; it is regained when the head meets
the wire (an inelastic impact, see :func:`impact_impulse`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..pantograph.lumped import LumpedPantograph
from .base import ContactPoint

if TYPE_CHECKING:
    from ..linalg.lowrank import LowRank


class CompatibilityContact:
    """The seed's contact law.

    Parameters
    ----------
    friction : float — vertical friction factor c [-]: strip friction acts on the head like
        an upward force ``c F_c`` (seed Eqs. 15-20, c = +-mu A/M; 0: no friction), so the head
        feels ``-(1 - c) F_c`` while the wire feels ``+F_c``.
    imposition : 'lagrange' or 'elimination' — how the Newmark solvers impose the constraint:
        the contact force as a Lagrange multiplier at acceleration level
        (:mod:`pantodyn.solvers.lagrange`), or the head eliminated from the unknowns (the
        null-space method of the module docstring: :meth:`add_terms`). ``modal-rk4`` always
        eliminates (the seed's method).
    """

    name = "compatibility"
    constrained = True

    def __init__(self, friction: float = 0.0, imposition: str = "lagrange"):
        if imposition not in ("lagrange", "elimination"):
            raise ValueError(
                f"contact.formulation = {imposition!r}: allowed 'lagrange', 'elimination'"
            )
        self.imposition = imposition
        self.friction = float(friction)
        if not self.friction < 1.0:
            raise ValueError(f"friction factor c = {self.friction:g}: must be < 1")
        #: share of the contact force the head feels downward, 1 - c
        self.head_share = 1.0 - self.friction

    def pan_dofs(self, pan: LumpedPantograph, in_contact: bool) -> np.ndarray:
        return np.arange(1, pan.n) if in_contact else np.arange(pan.n)

    def add_terms(
        self,
        lr: LowRank,
        cp: ContactPoint,
        pan: LumpedPantograph,
        n_s: int,
        in_contact: bool,
        inertia_scale: float = 1.0,
    ) -> None:
        """Add the coupling terms and loads; ``inertia_scale`` multiplies the head's inertia
        terms (its mass on the wire and the convective parts ``2 m0 v n'``, ``m0 v^2 n''``,
        ``m0 v^2 z_s''`` of its acceleration), the HHT-alpha solver's 1 / (1 + alpha)."""
        rest = self.pan_dofs(pan, in_contact)
        R = np.zeros(lr.n)
        R[n_s:] = pan.force[rest]
        if not in_contact:
            lr.R += R
            return
        v = cp.v
        m0 = pan.mass[0] * inertia_scale if inertia_scale != 1.0 else pan.mass[0]
        c00, k00 = pan.damping[0, 0], pan.stiffness[0, 0]
        N = np.zeros(lr.n)
        N1 = np.zeros(lr.n)
        N2 = np.zeros(lr.n)
        N[:n_s], N1[:n_s], N2[:n_s] = cp.n, cp.n1, cp.n2
        c0r = np.zeros(lr.n)
        k0r = np.zeros(lr.n)
        c0r[n_s:] = pan.damping[0, rest]
        k0r[n_s:] = pan.stiffness[0, rest]
        # the head's equation gives (1 - c) F_c, the wire feels F_c: the head's terms reach the
        # wire through n / (1 - c) (exact, not lagged: F_c is solved with the state)
        Nw = N / self.head_share
        lr.add(
            "n",
            Nw,
            rM=m0 * N,
            rC=c00 * N + c0r + 2 * m0 * v * N1,
            rK=k00 * N + k0r + m0 * v * v * N2 + v * c00 * N1,
        )
        if rest.size:
            lr.add("c0r", c0r, rC=N, rK=v * N1)
            lr.add("k0r", k0r, rK=N)
        # loads: the head's constant force on the wire, less what the static profile's
        # height, slope and curvature under the moving head cost it
        R += Nw * (pan.force[0] - m0 * v * v * cp.zs2 - v * cp.zs1 * c00 - cp.zs * k00)
        R[n_s:] -= v * cp.zs1 * pan.damping[rest, 0] + cp.zs * pan.stiffness[rest, 0]
        lr.R += R

    def pantograph_state(
        self,
        cp: ContactPoint,
        pan: LumpedPantograph,
        s,
        sd,
        sdd,
        ysub,
        ydsub,
        yddsub,
        in_contact: bool,
    ):
        y = np.zeros(pan.n)
        yd = np.zeros(pan.n)
        ydd = np.zeros(pan.n)
        rest = self.pan_dofs(pan, in_contact)
        y[rest], yd[rest], ydd[rest] = ysub, ydsub, yddsub
        if not in_contact:
            return y, yd, ydd, 0.0
        v = cp.v
        y[0] = cp.zs + cp.n @ s
        yd[0] = v * cp.zs1 + v * (cp.n1 @ s) + cp.n @ sd
        ydd[0] = v * v * cp.zs2 + v * v * (cp.n2 @ s) + 2 * v * (cp.n1 @ sd) + cp.n @ sdd
        force = pan.force[0] - pan.mass[0] * ydd[0] - pan.damping[0] @ yd - pan.stiffness[0] @ y
        return y, yd, ydd, float(force) / self.head_share


def impact_impulse(
    relative_velocity: float, head_mass: float, n_Minv_n: float, head_share: float = 1.0
) -> float:
    """Impulse [N*s] of an inelastic impact of the head on the wire.

    The head (mass m_0) closes on the wire at ``relative_velocity`` = y_0' - z_w' > 0. The
    impulse P pushes the wire up (``M s' += n P``) and the head down (``m_0 y_0' -= a P``,
    with a = 1 - c the head's share when strip friction acts, 1 without); afterwards both
    move together: ``P = relative_velocity / (a/m_0 + n^T M^{-1} n)``. Without friction
    momentum is conserved; with it the frame takes the difference.
    """
    return relative_velocity / (head_share / head_mass + n_Minv_n)
