r"""Geometry of a single-arm pantograph's articulated frame: a planar four-bar linkage.

Pure kinematics (numpy only): the loop's closure, the joints and the head's path and velocity
against the rising angle θ. It sits below the config (which checks a frame's working position
when it validates) and below :mod:`pantodyn.pantograph.frame` (the friction transfer
coefficient, the physics). Angles are in radians here; degrees only in the config and the CLI.

The frame has one degree of freedom, the rising angle θ of the
lower arm above the horizontal (seed s.2.4, Figs. 5-6 and Appendix). Frame coordinates: origin at
the lower arm's hinge O on the base frame, x horizontal **toward the knuckle** (the side the lower
arm leans to), z up. They are fixed to the frame, not to the line::

    O  hinge of the lower arm on the base frame (fixed)        (0, 0)
    P  pivot of the link on the base frame (fixed)             (link_base_x, link_base_z)
    A  knuckle                                                  O + lower_arm (cos θ, sin θ)
    C  lever end: |AC| = knuckle_lever, |PC| = link_length      (two circles meet)
    H  head: |AH| = upper_arm; the lever AC continues the line H -> A, turned by
       knuckle_lever_angle (counterclockwise)

Bars: ground OP, crank OA (lower arm), coupler C-A-H (the upper arm, one rigid body with its lever
beyond the knuckle), rocker PC (the link, or push rod). Of the two ways to close the loop, C is
taken on the side of the line P-A away from O: the uncrossed four-bar, a "Z"-shaped frame with
the link beside the lower arm and the head back over the base.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


class FrameAssemblyError(ValueError):
    """The linkage cannot be closed at the requested rising angle."""


@dataclass(frozen=True)
class PantographFrame:
    """Geometry of the four-bar frame (lengths [m], angle [rad]).

    Attributes
    ----------
    lower_arm : float — |OA|, base hinge to knuckle [m]
    upper_arm : float — |AH|, knuckle to head [m]
    knuckle_lever : float — |AC|, knuckle to the link's pin on the upper arm [m]
    knuckle_lever_angle : float — angle from the line H -> A (continued) to the lever A -> C,
        counterclockwise in frame coordinates [rad] (0: the lever continues the upper arm)
    link_base_x, link_base_z : float — P, the link's pivot on the base frame [m]
    link_length : float — |PC| [m]
    """

    lower_arm: float
    upper_arm: float
    knuckle_lever: float
    knuckle_lever_angle: float
    link_base_x: float
    link_base_z: float
    link_length: float

    def __post_init__(self):
        for name in ("lower_arm", "upper_arm", "knuckle_lever", "link_length"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} = {value!r}: must be a finite length > 0 m")
        for name in ("knuckle_lever_angle", "link_base_x", "link_base_z"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} = {getattr(self, name)!r}: must be finite")

    @property
    def link_base(self) -> np.ndarray:
        """(2,) P [m]."""
        return np.array([self.link_base_x, self.link_base_z])


class FramePoints(NamedTuple):
    """The joints of the frame at one rising angle, each (2,) [m] as (x, z)."""

    base_hinge: np.ndarray  # O
    link_base: np.ndarray  # P
    knuckle: np.ndarray  # A
    lever_end: np.ndarray  # C
    head: np.ndarray  # H


def _rotate(v: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _assembly_intervals_deg(frame: PantographFrame, step_deg: float = 0.01) -> list[tuple]:
    """Intervals of θ in (0, 90) deg where the loop closes (to ``step_deg``; for messages)."""
    th = np.radians(np.arange(step_deg, 90.0, step_deg))
    ax, az = frame.lower_arm * np.cos(th), frame.lower_arm * np.sin(th)
    d = np.hypot(ax - frame.link_base_x, az - frame.link_base_z)
    ok = (d > abs(frame.link_length - frame.knuckle_lever)) & (
        d < frame.link_length + frame.knuckle_lever
    )
    deg = np.degrees(th)
    out, start = [], None
    for i, flag in enumerate(ok):
        if flag and start is None:
            start = deg[i]
        if start is not None and (not flag or i == len(ok) - 1):
            out.append((start, deg[i - 1] if not flag else deg[i]))
            start = None
    return out


def _solve(frame: PantographFrame, theta: float):
    """Joints and the angles of the link (λ, of P -> C) and the lever (ψ, of A -> C) [rad]."""
    if not math.isfinite(theta):
        raise FrameAssemblyError(f"rising angle θ = {theta!r}: must be finite")
    A = frame.lower_arm * np.array([math.cos(theta), math.sin(theta)])
    P = frame.link_base
    r, ell = frame.knuckle_lever, frame.link_length
    PA = A - P
    d = math.hypot(PA[0], PA[1])
    # the link's pin C is where the circle of the link about P meets that of the lever about A
    a = (ell * ell - r * r + d * d) / (2.0 * d) if d > 0 else math.nan
    h2 = ell * ell - a * a if d > 0 else -1.0
    if not h2 > 0.0:
        spans = _assembly_intervals_deg(frame)
        where = (
            ", ".join(f"{lo:.2f}°..{hi:.2f}°" for lo, hi in spans) if spans else "no θ in (0°, 90°)"
        )
        raise FrameAssemblyError(
            f"this frame cannot be assembled at θ = {math.degrees(theta):g}°: the knuckle is "
            f"{d:.4g} m from the link's base pivot, but link_length = {ell:g} m and "
            f"knuckle_lever = {r:g} m reach {abs(ell - r):.4g}..{ell + r:.4g} m only; it "
            f"assembles for {where}"
        )
    e = PA / d
    n = np.array([-e[1], e[0]])  # e turned +90°
    # uncrossed four-bar: C on the side of the line P-A away from O (clockwise side if O is on it)
    side = -1.0 if _cross(PA, -P) >= 0.0 else 1.0
    C = P + a * e + side * math.sqrt(h2) * n
    lever = (C - A) / r
    head = A - frame.upper_arm * _rotate(lever, -frame.knuckle_lever_angle)
    lam = math.atan2(C[1] - P[1], C[0] - P[0])
    psi = math.atan2(lever[1], lever[0])
    return FramePoints(np.zeros(2), P, A, C, head), lam, psi


def frame_points(frame: PantographFrame, theta: float) -> FramePoints:
    """All joints at the rising angle ``theta`` [rad] (for drawing); see the module docstring.

    Raises
    ------
    FrameAssemblyError
        If the loop does not close at ``theta`` (the message gives the range where it does).
    """
    return _solve(frame, theta)[0]


def head_position(frame: PantographFrame, theta: float) -> tuple[float, float]:
    """(x_H, z_H) [m] of the head at the rising angle ``theta`` [rad], frame coordinates."""
    head = _solve(frame, theta)[0].head
    return float(head[0]), float(head[1])


def head_velocity(frame: PantographFrame, theta: float) -> tuple[float, float]:
    r"""(dx_H/dθ, dz_H/dθ) [m/rad], analytic, from the loop's velocity closure.

    With λ and ψ the angles of the link P -> C and of the lever A -> C, and δ the lever angle,
    differentiating A + r e(ψ) = P + ℓ e(λ) and projecting on e(λ) gives

    .. math:: \psi' = -\frac{L_l \sin(\lambda-\theta)}{r \sin(\lambda-\psi)}, \qquad
              H' = A' + L_u \psi' \,(\sin(\psi-\delta), -\cos(\psi-\delta)),

    with A' = L_l (-sin θ, cos θ). sin(λ - ψ) = 0 is the toggle where the link and the lever line
    up, the edge of the assembly range (excluded by :func:`frame_points`).
    """
    pts, lam, psi = _solve(frame, theta)
    lower, upper, r = frame.lower_arm, frame.upper_arm, frame.knuckle_lever
    dpsi = -lower * math.sin(lam - theta) / (r * math.sin(lam - psi))
    phi = psi - frame.knuckle_lever_angle
    dx = -lower * math.sin(theta) + upper * dpsi * math.sin(phi)
    dz = lower * math.cos(theta) - upper * dpsi * math.cos(phi)
    return float(dx), float(dz)


def working_position_problem(frame: PantographFrame, theta: float) -> str | None:
    """Why ``frame`` cannot work at the rising angle ``theta`` [rad] (one line), or None: the
    loop does not close there, or the head does not rise with θ there."""
    try:
        dz = head_velocity(frame, theta)[1]
    except FrameAssemblyError as exc:
        return str(exc)
    if not dz > 0.0:
        return (
            f"the head does not rise with θ there (dz_H/dθ = {dz:.3g} m/rad): not a working "
            "position of this frame"
        )
    return None
