r"""The friction transfer coefficient of a single-arm pantograph's articulated frame.

The frame's geometry (joints, head path and velocity) is :mod:`pantodyn.linkage`; this module
holds the statics and virtual work on it and the config's friction factor.

Frame coordinates and joint names (O, P, A, C, H) are those of :mod:`pantodyn.linkage`.

The transfer coefficient is the slope of the head's path,

.. math:: \frac{A}{M}(\theta) = \frac{x_H'(\theta)}{z_H'(\theta)}
          = \frac{\mathrm{d}x_H}{\mathrm{d}z_H} \quad \text{along the head's path},

so that a horizontal force f on the head (f > 0 toward the knuckle) acts on the frame like a
vertical force (A/M) f on the head (z up). Two independent computations are given: the static
equilibrium of the upper arm (the seed's Eq. 16, a 3x3 linear system) and virtual work with the
analytic head velocity; docs/friction.md derives both, and the closed form
(seed Eqs. 18-19, corrected). Angles are in radians here; degrees only in the config and the CLI.

Running direction (docs/friction.md, our reading of the seed's words): knuckle-trailing
('opening') runs from the knuckle toward the head, i.e. along -x, so strip friction on the head
(opposite to the running direction) points along +x and gives +mu (A/M) F_pw; knuckle-leading
('closing') runs along +x and gives -mu (A/M) F_pw.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ..linkage import (  # noqa: F401 - re-exported: the frame's geometry, used with its physics
    FrameAssemblyError,
    FramePoints,
    PantographFrame,
    _cross,
    _solve,
    frame_points,
    head_position,
    head_velocity,
)

if TYPE_CHECKING:  # annotations only
    from ..config.schema import Frame, ModelConfig


def pantograph_frame(section: Frame) -> PantographFrame:
    """The frame of a config section ``pantograph.frame`` (degrees -> radians)."""
    return section.linkage()


def upper_arm_forces(
    frame: PantographFrame, theta: float, friction: float = 1.0
) -> tuple[float, float, float]:
    r"""Forces holding the upper arm against a horizontal force on the head (seed Eq. 16).

    The lower arm and the link are two-force members (pins at both ends, no torque): they push
    on the upper arm along their own lines, F_1 (cos θ, sin θ) at A and F_2 (cos λ, sin λ) at C.
    The head carries the horizontal force ``friction`` (+x: toward the knuckle) and a vertical
    constraint force F_a (z up) that holds the frame still. Force balance in x and z and the
    moment about the knuckle A:

    .. math::
        \begin{bmatrix} \cos\theta & \cos\lambda & 0 \\ \sin\theta & \sin\lambda & 1 \\
        0 & (C-A)\times e_\lambda & (H-A)_x \end{bmatrix}
        \begin{bmatrix} F_1 \\ F_2 \\ F_a \end{bmatrix}
        = \begin{bmatrix} -f \\ 0 \\ (H-A)_z f \end{bmatrix}

    Returns
    -------
    (F_1, F_2, F_a) : tuple of float [N] (per unit of ``friction``'s unit)
        Positive F_1, F_2 push the upper arm away from the base (compression).

    Raises
    ------
    ValueError
        Where the determinant, -(M of seed Eq. 19), vanishes: the head does not move vertically,
        and no vertical force at the head can hold the frame.
    """
    pts, lam, psi = _solve(frame, theta)
    A, C, H = pts.knuckle, pts.lever_end, pts.head
    e_link = np.array([math.cos(lam), math.sin(lam)])
    matrix = np.array(
        [
            [math.cos(theta), e_link[0], 0.0],
            [math.sin(theta), e_link[1], 1.0],
            [0.0, _cross(C - A, e_link), H[0] - A[0]],
        ]
    )
    rhs = np.array([-friction, 0.0, (H[1] - A[1]) * friction])
    try:
        f1, f2, fa = np.linalg.solve(matrix, rhs)
    except np.linalg.LinAlgError:
        raise ValueError(
            f"θ = {math.degrees(theta):g}°: the head does not move vertically here, so A/M is "
            "unbounded (the upper arm's equilibrium is singular)"
        ) from None
    return float(f1), float(f2), float(fa)


def transfer_coefficient(frame: PantographFrame, theta: float) -> float:
    """A/M [-] at ``theta`` [rad] from the upper arm's static equilibrium (seed Eqs. 16-19).

    The vertical constraint force that balances a unit force toward the knuckle is -A/M; the
    friction therefore acts on the head like a vertical force +A/M per unit force (z up).
    """
    return -upper_arm_forces(frame, theta, 1.0)[2]


def transfer_coefficient_virtual_work(frame: PantographFrame, theta: float) -> float:
    """A/M [-] at ``theta`` [rad] by virtual work: f dx_H + F dz_H = 0 for every dθ, so a
    horizontal force f is worth the vertical force F = f (dx_H/dθ)/(dz_H/dθ) (analytic)."""
    dx, dz = head_velocity(frame, theta)
    if dz == 0.0:
        raise ValueError(
            f"θ = {math.degrees(theta):g}°: the head does not move vertically here, so A/M is "
            "unbounded"
        )
    return dx / dz


def friction_vertical_factor(cfg: ModelConfig) -> float:
    """c [-] such that strip friction acts on the head like a vertical force c F_pw (z up).

    c = +mu A/M for 'knuckle-trailing' (the seed's 'opening', its Eq. 17) and -mu A/M for
    'knuckle-leading' ('closing', Eq. 20); A/M is ``friction.transfer_coefficient`` if given,
    else that of ``pantograph.frame`` at its rising angle. 0 when mu = 0.
    """
    fr = cfg.friction
    if fr.mu == 0.0:
        return 0.0
    if fr.transfer_coefficient is not None:
        am = float(fr.transfer_coefficient)
    else:
        section = cfg.pantograph.frame
        am = transfer_coefficient(pantograph_frame(section), math.radians(section.rising_angle_deg))
    sign = 1.0 if fr.direction == "knuckle-trailing" else -1.0
    return sign * fr.mu * am
