r"""Closed-form solutions and error estimates the verification tests compare the FE model with.

Sign convention as in pantodyn: z up, a force is positive upward, so a weight is negative.
A wire obeys :math:`\rho A\,\ddot w + EI\,w'''' - T\,w'' = f`. The derivations of the
discretisation-error formulas are in ``docs/fem.md`` (section "What the element gets wrong").
"""

from __future__ import annotations

import numpy as np

#: Nodal error of the C1 cubic element at a slope kink J of a string (EI = 0), per J * h:
#: the element cannot represent the kink, and its nodal value there is off by
#: ``KINK_ERROR * J * h`` (J = w'(x+) - w'(x-) of the exact solution; docs/fem.md).
KINK_ERROR = np.sqrt(2.0) / 24.0

#: Ratio by which that error decays per element away from the kink: 3 - 2 sqrt(2), the
#: decaying root of the element's homogeneous difference equations for a string.
KINK_DECAY = 3.0 - 2.0 * np.sqrt(2.0)


def wavenumber(mode, length):
    """k_n = n pi / L [1/m] of the n-th mode of a pinned wire."""
    return np.asarray(mode, dtype=float) * np.pi / length


def pinned_beam_frequencies(mode, length, tension, linear_mass, bending_stiffness):
    r"""f_n = (1/2pi) sqrt((n pi/L)^2 T/rhoA + (n pi/L)^4 EI/rhoA) [Hz] (EN 50318 notes s.7)."""
    k = wavenumber(mode, length)
    return np.sqrt(k**2 * tension / linear_mass + k**4 * bending_stiffness / linear_mass) / (
        2 * np.pi
    )


def string_frequencies(mode, length, tension, linear_mass):
    """f_n = n c / (2 L) [Hz], c = sqrt(T / rhoA) the wave speed."""
    c = np.sqrt(tension / linear_mass)
    return np.asarray(mode, dtype=float) * c / (2 * length)


def discrete_pinned_frequencies(mode, length, n_elements, tension, linear_mass, bending_stiffness):
    r"""Exact natural frequencies [Hz] of the *discrete* model: n uniform Hermite elements.

    On a uniform mesh with pinned ends the FE modes are exactly :math:`w_j = W \sin(k x_j)`,
    :math:`\theta_j = \Theta \cos(k x_j)`, k = n pi / L (the pinned end rows are half an
    interior row by symmetry). Each node's two equations then reduce to a 2 x 2 pencil in
    x = k h whose lower ("acoustic") root is the FE eigenvalue (docs/fem.md). With
    s = sin(x/2) its invariants are free of cancellation:

    .. math::
        \det K = \frac{4 s^2}{5 h^4}\left(240 EI^2 s^2 + EI\,T h^2 (60 - 16 s^2)
                 + T^2 h^4 (1 + s^2)\right), \quad
        \det M = \frac{(\rho A)^2 h^4}{3150} (2 s^4 + 34 s^2 + 15),

    :math:`b = \frac{\rho A}{525}\left(EI (6300 - 4200 s^2 - 240 s^4)
    + T h^2 (105 + 80 s^2 - 16 s^4)\right)`, and
    :math:`\lambda = 2 \det K / (b + \sqrt{b^2 - 4 \det M \det K})`.
    """
    h = length / n_elements
    s2 = np.sin(np.asarray(mode, dtype=float) * np.pi / n_elements / 2) ** 2
    EI, T, m = bending_stiffness, tension, linear_mass
    det_k = (
        4
        * s2
        / (5 * h**4)
        * (240 * EI**2 * s2 + EI * T * h**2 * (60 - 16 * s2) + T**2 * h**4 * (1 + s2))
    )
    det_m = m**2 * h**4 * (2 * s2**2 + 34 * s2 + 15) / 3150
    b = m / 525 * (EI * (6300 - 4200 * s2 - 240 * s2**2) + T * h**2 * (105 + 80 * s2 - 16 * s2**2))
    lam = 2 * det_k / (b + np.sqrt(b * b - 4 * det_m * det_k))
    return np.sqrt(lam) / (2 * np.pi)


def hermite_frequency_error(mode, length, element_length, tension, bending_stiffness):
    r"""Leading-order relative frequency error of the cubic Hermite element with consistent mass.

    A Bloch analysis of the element on a uniform mesh (docs/fem.md) gives, with x = k h,
    ``lambda_h / lambda = 1 + x^4/720 + ...`` for a beam and ``1 + x^6/30240 + ...`` for a
    string; the frequency error is half of it, weighted by each part's share of the stiffness:

    .. math:: \frac{f_h - f}{f} \approx
        \frac{EI k^2\,x^4/1440 + T\,x^6/60480}{EI k^2 + T}

    Returns the estimate (positive: the FE frequencies are upper bounds).
    """
    k = wavenumber(mode, length)
    x = k * element_length
    bending = bending_stiffness * k**2
    return (bending * x**4 / 1440.0 + tension * x**6 / 60480.0) / (bending + tension)


def string_point_load_deflection(x, load_x, length, tension, force):
    """Triangle w(x) of a string pinned at 0 and L under a point force (positive up) at load_x."""
    x = np.asarray(x, dtype=float)
    a = load_x
    return force * np.where(x <= a, x * (length - a), a * (length - x)) / (tension * length)


def beam_point_load_deflection(x, load_x, length, bending_stiffness, force):
    r"""w, w', w'' of a pinned beam (T = 0) under a point force at load_x (a cubic each side).

    For x <= a (b = L - a): :math:`w = F b x (L^2 - b^2 - x^2) / (6 EI L)`; mirrored beyond.
    """
    x = np.asarray(x, dtype=float)
    a, b = load_x, length - load_x
    c = force / (6.0 * bending_stiffness * length)
    left = x <= a
    s = np.where(left, x, length - x)  # distance from the nearer-side support
    far = np.where(left, b, a)  # distance of the load from the other support
    w = c * far * s * (length**2 - far**2 - s**2)
    dw_ds = c * far * (length**2 - far**2 - 3 * s**2)
    d2w_ds2 = c * far * (-6 * s)
    dw = np.where(left, dw_ds, -dw_ds)
    return w, dw, d2w_ds2


def tensioned_point_load_deflection(x, load_x, length, tension, bending_stiffness, force):
    r"""Deflection of a pinned tensioned beam under a point force, in closed form.

    With :math:`l = \sqrt{EI/T}` and the string's triangle :math:`w_s`,

    .. math:: w = w_s(x) - \frac{F l}{T}
        \frac{\sinh((L-a)/l)\,\sinh(x/l)}{\sinh(L/l)} \quad (x \le a),

    mirrored for x > a. The hyperbolic ratio is evaluated as exponentials of non-positive
    arguments, so that long spans (L / l ~ 560 for a contact wire) do not overflow.
    """
    x = np.asarray(x, dtype=float)
    a, L = load_x, length
    ell = np.sqrt(bending_stiffness / tension)
    near = np.where(x <= a, x, L - x)  # distance from the support on the load's side of x
    far = np.where(x <= a, L - a, a)  # distance of the load from the other support
    # sinh(far/l) sinh(near/l) / sinh(L/l), near + far <= L
    e = np.exp
    ratio = (
        e((far + near - L) / ell)
        - e((near - far - L) / ell)
        - e((far - near - L) / ell)
        + e(-(far + near + L) / ell)
    ) / (2.0 * (1.0 - e(-2.0 * L / ell)))
    return string_point_load_deflection(x, a, L, tension, force) - force * ell / tension * ratio


def fourier_point_load_deflection(x, load_x, length, tension, bending_stiffness, force, tail_atol):
    r"""Deflection of a pinned tensioned beam under a point force, by its sine series.

    .. math:: w(x) = \sum_n \frac{2F}{L} \frac{\sin(k_n a)\,\sin(k_n x)}{EI k_n^4 + T k_n^2}

    summed until the tail bound :math:`\sum_{n>N} 2|F| / (L EI k_n^4)
    < 2|F| L^3 / (3 \pi^4 EI N^3)` is below ``tail_atol`` [m].

    Returns the deflection at x and the number of terms summed.
    """
    x = np.asarray(x, dtype=float)
    n_terms = int(
        np.ceil(
            (2 * abs(force) * length**3 / (3 * np.pi**4 * bending_stiffness * tail_atol)) ** (1 / 3)
        )
    )
    w = np.zeros_like(x)
    chunk = 5000
    for start in range(1, n_terms + 1, chunk):
        k = wavenumber(np.arange(start, min(start + chunk, n_terms + 1)), length)
        coef = 2 * force / length * np.sin(k * load_x) / (bending_stiffness * k**4 + tension * k**2)
        w += np.sin(np.outer(x, k)) @ coef
    return w, n_terms


def string_span_sag(x, span_start, span_end, tension, weight_per_length, load_x, forces):
    """Sag of a string span pinned at both ends under its weight and point forces.

    Piecewise linear between the point forces (the slope jumps by -F/T at a force F) plus the
    parabola of the uniform weight. ``weight_per_length`` [N/m] acts downward; ``forces`` [N]
    are positive up.

    Returns
    -------
    w : array like x [m]
    slope_start, slope_end : float — w' at the span's ends (inside the span) [-]
    """
    x = np.asarray(x, dtype=float) - span_start
    span = span_end - span_start
    a = np.asarray(load_x, dtype=float) - span_start
    forces = np.asarray(forces, dtype=float)
    w = -weight_per_length * x * (span - x) / (2 * tension)
    for ai, fi in zip(a, forces, strict=True):
        w = w + string_point_load_deflection(x, ai, span, tension, fi)
    slope_start = (-weight_per_length * span / 2 + np.sum(forces * (span - a) / span)) / tension
    slope_end = (weight_per_length * span / 2 - np.sum(forces * a / span)) / tension
    return w, float(slope_start), float(slope_end)
