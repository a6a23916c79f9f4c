r"""Closed forms for the dynamic verification tests (moving loads and masses on a wire).

Sign convention as in pantodyn: z up, the pantograph pushes the wire up. A wire of tension T,
linear mass rhoA and bending stiffness EI obeys :math:`\rho A\,\ddot w + EI\,w'''' - T\,w'' = f`;
``c = sqrt(T/rhoA)`` is the string's wave speed and ``Z = 2 sqrt(T rhoA)`` the impedance a
string offers to a point force (both sides together). The derivations are in
``docs/verification-dynamics.md``.

Two levels of model:

- **string** (EI = 0), the closed forms of the reference notes (section 7): a constant force F
  moving at v < c from rest raises the point under it at the constant rate F/Z; a mass m pressed
  up by F0 and held on the string feels ``P(t) = F0 (1 - exp(-Z t / m))``;
- **tensioned beam** (EI > 0, what the FE model discretises): the same problems solved exactly in
  the Laplace domain and inverted numerically (fixed Talbot contour). The bending stiffness
  rounds the kink under the load over ``ell = sqrt(EI/T)`` and stiffens the point response at
  high frequency; with the project's wire (ell = 0.1 m) that changes the mass-on-wire force by
  up to 3 % in the first 20 ms, far more than the discretisation error at fine meshes, so the
  convergence tests compare with this exact beam solution.
"""

from __future__ import annotations

import itertools

import numpy as np


def impedance(tension: float, linear_mass: float) -> float:
    """Z = 2 sqrt(T rhoA) [N s/m]: point impedance of a string (both sides)."""
    return 2.0 * np.sqrt(tension * linear_mass)


def wave_speed(tension: float, linear_mass: float) -> float:
    """c = sqrt(T / rhoA) [m/s]."""
    return float(np.sqrt(tension / linear_mass))


# -- constant moving force ---------------------------------------------------------------------
def string_moving_force_peak(force, t, tension, linear_mass):
    """Deflection under a constant force F moving at any v < c on a string: F t / Z [m]."""
    return force * np.asarray(t) / impedance(tension, linear_mass)


def string_moving_force_slopes(force, speed, tension, linear_mass):
    """(ahead, behind) wire slopes of the growing triangle: -F/(2T(1-a)), F/(2T(1+a)), a = v/c.

    Ahead of the load (x > vt) the wire falls towards the front, behind it rises from the rear
    front; both magnitudes as in the reference notes s.7.
    """
    a = speed / wave_speed(tension, linear_mass)
    return -force / (2 * tension * (1 - a)), force / (2 * tension * (1 + a))


def beam_kink_rounding(force, speed, tension, linear_mass, bending_stiffness):
    r"""How much lower the point under a moving force sits on a tensioned beam than on a string [m].

    In the load's frame the growing triangle has a slope jump ``J = F / (T (1 - a^2))``; near
    the load the beam equation reduces to ``EI w'''' - T (1 - a^2) w'' = F delta`` (the growing
    part is linear in x - vt), whose solution rounds the kink with
    ``-J/(2k) exp(-k |xi|)``, ``k = sqrt(T (1 - a^2) / EI)``. The peak is lowered by

    .. math:: \delta = \frac{F\,\ell}{2 T (1 - a^2)^{3/2}}, \qquad \ell = \sqrt{EI/T}.
    """
    a = speed / wave_speed(tension, linear_mass)
    ell = np.sqrt(bending_stiffness / tension)
    return force * ell / (2 * tension * (1 - a * a) ** 1.5)


# -- mass held on the wire ---------------------------------------------------------------------
def string_mass_force(t, force, mass, tension, linear_mass):
    """P(t) = F0 (1 - exp(-Z t / m)) [N]: mass pressed by F0 and held on a string, from rest."""
    z = impedance(tension, linear_mass)
    return force * (1.0 - np.exp(-z * np.asarray(t, dtype=float) / mass))


_PERMS = np.array(list(itertools.permutations(range(4))))


def _quartic_roots(s, speed, tension, linear_mass, bending_stiffness):
    """Roots k of EI k^4 + (rhoA v^2 - T) k^2 - 2 rhoA v s k + rhoA s^2 = 0, shape s.shape + (4,).

    W(xi, s) = exp(k xi) solves the wire's Laplace-transformed equation in the load's frame
    xi = x - v t: ``rhoA (s - v d/dxi)^2 W + EI W'''' - T W'' = 0``.
    """
    s = np.asarray(s, dtype=complex)
    shape = s.shape
    s = s.ravel()
    rho, ei = linear_mass, bending_stiffness
    comp = np.zeros((s.size, 4, 4), dtype=complex)  # companion matrix of the monic quartic
    comp[:, 0, 1] = -(rho * speed**2 - tension) / ei
    comp[:, 0, 2] = 2 * rho * speed * s / ei
    comp[:, 0, 3] = -rho * s * s / ei
    comp[:, 1, 0] = comp[:, 2, 1] = comp[:, 3, 2] = 1.0
    return np.linalg.eigvals(comp).reshape(shape + (4,))


def _talbot_nodes(t, n_terms):
    """Fixed-Talbot contour (Abate & Valko 2004): nodes s (nt, M), weights so that
    f(t) ~ sum Re(weight * F(s))."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    r = 2.0 * n_terms / (5.0 * t)  # (nt,)
    k = np.arange(1, n_terms)
    th = k * np.pi / n_terms
    cot = 1.0 / np.tan(th)
    sigma = th * cot + 1j * th  # contour shape; s = r * sigma
    s = np.concatenate([r[:, None], r[:, None] * sigma[None, :]], axis=1)
    dsig = th + (th * cot - 1.0) * cot
    w = np.concatenate(
        [0.5 * np.ones((len(t), 1)), (1.0 + 1j * dsig)[None, :] * np.ones((len(t), 1))], axis=1
    )
    weight = (r / n_terms)[:, None] * np.exp(t[:, None] * s) * w
    return s, weight


def _moving_receptance_on_talbot(t, n_terms, speed, tension, linear_mass, bending_stiffness, q):
    """Point receptance W(0, s)/P(s) of the beam under a load moving at v, at the Talbot nodes.

    For Re s > 0 two roots of the quartic decay ahead of the load (Re k < 0) and two behind.
    The Talbot contour reaches into Re s < 0, where the split by the sign of Re k is no longer
    the analytic continuation (roots cross the imaginary axis when s does), so the roots are
    followed continuously along the contour from its real point s = r, on ``q`` sub-steps per
    node interval. At each node the four amplitudes follow from continuity of W, W', W'' and
    the shear jump ``EI [W'''] = P`` at xi = 0.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    r = 2.0 * n_terms / (5.0 * t)
    j = np.arange(0, (n_terms - 1) * q + 1)
    th = j * np.pi / (n_terms * q)
    with np.errstate(divide="ignore", invalid="ignore"):
        sigma = np.where(th == 0.0, 1.0 + 0j, th / np.tan(th) + 1j * th)
    roots = _quartic_roots(
        r[:, None] * sigma[None, :], speed, tension, linear_mass, bending_stiffness
    )  # (nt, nj, 4)
    nt = len(t)
    cur = roots[:, 0, :]
    side = cur.real < 0.0  # True: decays for xi > 0 (ahead of the load)
    if not np.all(side.sum(axis=1) == 2):
        raise ValueError("root split at the real point of the contour is not 2 + 2")
    at_nodes = [cur]
    for i in range(1, len(j)):
        cand = roots[:, i, :][:, _PERMS]  # (nt, 24, 4)
        dist = np.abs(cand - cur[:, None, :]).sum(axis=2)
        cur = cand[np.arange(nt), np.argmin(dist, axis=1)]
        if i % q == 0:
            at_nodes.append(cur)
    k = np.stack(at_nodes, axis=1)  # (nt, M, 4)
    sign = np.where(side, 1.0, -1.0)[:, None, :]  # W = sum_ahead A e^{k xi} - (behind)...
    mat = np.stack([k**n * sign for n in range(4)], axis=-2)  # (nt, M, 4 eq, 4 unknowns)
    rhs = np.zeros(mat.shape[:-1], dtype=complex)
    rhs[..., 3] = 1.0 / bending_stiffness
    amp = np.linalg.solve(mat, rhs[..., None])[..., 0]
    return np.sum(amp * side[:, None, :], axis=-1)


def beam_point_receptance(s, tension, linear_mass, bending_stiffness):
    r"""Receptance W(0, s) / P(s) of an infinite tensioned beam under a fixed point force.

    .. math:: G(s) = \frac{1}{2 s \sqrt{\rho A\,(T + 2 s \sqrt{\rho A\,EI})}}

    (roots k^2 of EI k^4 - T k^2 + rhoA s^2 = 0; W' = 0 and EI [W'''] = P at the load).
    EI -> 0 gives the string's 1/(Z s).
    """
    s = np.asarray(s, dtype=complex)
    a = 2.0 * np.sqrt(linear_mass * bending_stiffness)
    return 1.0 / (2.0 * s * np.sqrt(linear_mass) * np.sqrt(tension + a * s))


def beam_mass_force(
    t, force, mass, speed, tension, linear_mass, bending_stiffness, n_terms=24, q=10
):
    r"""Contact force [N] of a mass m pressed up by F0 and held on an infinite tensioned beam,
    moving at v from rest (both at rest at t = 0), by Talbot inversion of

    .. math:: P(s) = \frac{F_0}{s\,(1 + m s^2 G_v(s))}

    (the head's equation ``m y'' = F0 - P`` with ``y = G_v P``, y the wire under the load).
    For v = 0 the receptance is :func:`beam_point_receptance`; for v > 0 it is computed from
    the roots of the moving-frame equation (:func:`_moving_receptance_on_talbot`).
    Accuracy (24 terms): about 1e-10 F0 against the string closed form with EI -> 0.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    out = np.zeros_like(t)
    pos = t > 0
    s, weight = _talbot_nodes(t[pos], n_terms)
    if speed == 0.0:
        g = beam_point_receptance(s, tension, linear_mass, bending_stiffness)
    else:
        g = _moving_receptance_on_talbot(
            t[pos], n_terms, speed, tension, linear_mass, bending_stiffness, q
        )
    transform = force / (s * (1.0 + mass * s * s * g))
    out[pos] = np.sum((weight * transform).real, axis=1)
    return out
