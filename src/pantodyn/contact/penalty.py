r"""Penalty contact: a stiff spring (and optional dashpot) between head and wire.

``F_c = k_p g + c_p g'`` while positive, else 0, with the penetration ``g = y_0 - z_w`` (head
above the wire's surface) and ``g' = y_0' - z_w'``. The head is always an unknown. As
``k_p -> infinity`` this tends to the compatibility law; how fast is measured in the docs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..pantograph.lumped import LumpedPantograph
from .base import ContactPoint

if TYPE_CHECKING:
    from ..linalg.lowrank import LowRank


class PenaltyContact:
    """Penalty law with stiffness [N/m] and damping [N*s/m]."""

    name = "penalty"
    imposition = "penalty"
    constrained = False

    def __init__(self, stiffness: float, damping: float = 0.0, friction: float = 0.0):
        self.stiffness = float(stiffness)
        self.damping = float(damping)
        #: vertical friction factor c (see CompatibilityContact): the head feels -(1 - c) F_c
        self.friction = float(friction)
        if not self.friction < 1.0:
            raise ValueError(f"friction factor c = {self.friction:g}: must be < 1")
        self.head_share = 1.0 - self.friction

    def pan_dofs(self, pan: LumpedPantograph, in_contact: bool) -> np.ndarray:
        return np.arange(pan.n)

    def add_terms(
        self,
        lr: LowRank,
        cp: ContactPoint,
        pan: LumpedPantograph,
        n_s: int,
        in_contact: bool,
        inertia_scale: float = 1.0,
    ) -> None:
        """Add the coupling terms and loads (no inertia among them: ``inertia_scale`` is
        accepted for the interface and has nothing to scale)."""
        lr.R[n_s:] += pan.force
        if not in_contact:
            return
        kp, cpd, v = self.stiffness, self.damping, cp.v
        h = np.zeros(lr.n)
        h[:n_s] = -cp.n
        h[n_s] = 1.0
        N1 = np.zeros(lr.n)
        N1[:n_s] = cp.n1
        # F_c = kp g + cp g' pushes the wire up by F_c and the head down by (1 - c) F_c
        left = h.copy()
        left[n_s] = self.head_share
        lr.add("h", left, rC=cpd * h, rK=kp * h - cpd * v * N1)
        lr.R += left * (kp * cp.zs + cpd * v * cp.zs1)

    def force(self, cp: ContactPoint, s, sd, y0: float, yd0: float) -> float:
        """Penalty force [N] (may be negative: then there is no contact)."""
        z, zd = cp.wire(s, sd)
        return self.stiffness * (y0 - z) + self.damping * (yd0 - zd)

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
        f = self.force(cp, s, sd, ysub[0], ydsub[0])
        return ysub.copy(), ydsub.copy(), yddsub.copy(), float(f) if in_contact else 0.0
