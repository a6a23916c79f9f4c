"""What a contact law gives the solvers (one interface, two laws, three impositions).

A law says how it is imposed (``imposition``): ``"penalty"`` (a force law: the head is an
unknown of every step), ``"lagrange"`` (a constraint whose multiplier is the contact force) or
``"elimination"`` (a constraint that removes the head's unknown, the seed's method). The solvers
read the law's imposition and terms; they carry no contact-formulation setting of their own.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from ..pantograph.lumped import LumpedPantograph

if TYPE_CHECKING:
    from ..linalg.lowrank import LowRank

#: how a contact law can be imposed
IMPOSITIONS = ("penalty", "lagrange", "elimination")


@dataclass(frozen=True)
class ContactPoint:
    """Everything about the contact point at one instant.

    Attributes
    ----------
    x : float [m] — position of the pantograph
    v : float [m/s] — speed
    n, n1, n2 : (n_s,) — contact-wire displacement, slope, curvature at x as linear forms of s
    zs, zs1, zs2 : float — static contact-wire height [m], slope [-], curvature [1/m] at x
    """

    x: float
    v: float
    n: np.ndarray
    n1: np.ndarray
    n2: np.ndarray
    zs: float
    zs1: float
    zs2: float

    def wire(self, s, sd):
        """Contact-wire height [m] and its total time derivative [m/s] under the head."""
        z = self.zs + self.n @ s
        zd = self.v * self.zs1 + self.v * (self.n1 @ s) + self.n @ sd
        return float(z), float(zd)


class ContactLaw(Protocol):
    """A contact law: which pantograph DOFs are unknowns, the coupling terms, the force."""

    name: str
    #: one of :data:`IMPOSITIONS`
    imposition: str
    #: whether, in contact, the head is held on the wire (a constraint: contact is lost when
    #: the force would turn negative and regained by an impact); False for a force law
    constrained: bool
    #: the share 1 - c of the contact force the head feels (c: vertical friction factor)
    head_share: float

    def pan_dofs(self, pan: LumpedPantograph, in_contact: bool) -> np.ndarray:
        """Indices of the pantograph masses that are unknowns of the solve."""

    def add_terms(
        self,
        lr: LowRank,
        cp: ContactPoint,
        pan: LumpedPantograph,
        n_s: int,
        in_contact: bool,
        inertia_scale: float = 1.0,
    ) -> None:
        """Add the coupling terms and loads (Q = [s; y[pan_dofs]]); the law's inertia terms
        (if any) multiplied by ``inertia_scale`` (HHT-alpha's 1 / (1 + alpha))."""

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
        """Full pantograph (y, yd, ydd) and the contact force [N] from the solved state."""
