r"""Tensioned Euler-Bernoulli beam on 2-node cubic Hermite elements.

Governing equation of a wire (z up, load f per unit length positive upward):

.. math:: \rho A\,\ddot w + EI\,w'''' - T\,w'' = f(x, t)

(The seed paper prints ``+ T w''`` in its Eqs. 1 and 3; with z up and a tensile T the
restoring term is ``- T w''``.) Each element has the nodal DOFs ``(w1, w1', w2, w2')``.
The weak form gives the bending stiffness, the geometric stiffness of the tension and the
consistent mass below (e.g. Przemieniecki, *Theory of Matrix Structural Analysis*, 1968,
ch. 11; Cook et al., *Concepts and Applications of FEA*, 4th ed., sec. 18.4). Derivations
are in ``docs/fem.md``.
"""

from __future__ import annotations

import numpy as np


def bending_stiffness(h: float, EI: float) -> np.ndarray:
    """(4, 4) bending stiffness [N/m, N, N*m] of an element of length h [m]."""
    return (
        EI
        / h**3
        * np.array(
            [
                [12.0, 6 * h, -12.0, 6 * h],
                [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                [-12.0, -6 * h, 12.0, -6 * h],
                [6 * h, 2 * h * h, -6 * h, 4 * h * h],
            ]
        )
    )


def geometric_stiffness(h: float, tension: float) -> np.ndarray:
    """(4, 4) stiffness of the axial tension [N] acting on transverse motion."""
    return (
        tension
        / (30.0 * h)
        * np.array(
            [
                [36.0, 3 * h, -36.0, 3 * h],
                [3 * h, 4 * h * h, -3 * h, -h * h],
                [-36.0, -3 * h, 36.0, -3 * h],
                [3 * h, -h * h, -3 * h, 4 * h * h],
            ]
        )
    )


def consistent_mass(h: float, linear_mass: float) -> np.ndarray:
    """(4, 4) consistent mass [kg, kg*m, kg*m^2] of an element."""
    return (
        linear_mass
        * h
        / 420.0
        * np.array(
            [
                [156.0, 22 * h, 54.0, -13 * h],
                [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                [54.0, 13 * h, 156.0, -22 * h],
                [-13 * h, -3 * h * h, -22 * h, 4 * h * h],
            ]
        )
    )


def uniform_load(h: float, q: float) -> np.ndarray:
    """(4,) consistent nodal loads [N, N*m] of a uniform load q [N/m] (positive up)."""
    return q * np.array([h / 2.0, h * h / 12.0, h / 2.0, -h * h / 12.0])


def shape_functions(xi, h):
    """Hermite shape functions and their x-derivatives at local coordinate xi in [0, 1].

    Returns
    -------
    N, dN, ddN : arrays of shape (..., 4)
        Values, first and second derivatives with respect to x [1, 1/m, 1/m^2] for the DOFs
        (w1, w1', w2, w2') of an element of length h.
    """
    xi = np.asarray(xi, dtype=float)
    h = np.asarray(h, dtype=float)
    xi2, xi3 = xi * xi, xi * xi * xi
    N = np.stack(
        [1 - 3 * xi2 + 2 * xi3, h * (xi - 2 * xi2 + xi3), 3 * xi2 - 2 * xi3, h * (xi3 - xi2)],
        axis=-1,
    )
    dN = np.stack(
        [(-6 * xi + 6 * xi2) / h, 1 - 4 * xi + 3 * xi2, (6 * xi - 6 * xi2) / h, 3 * xi2 - 2 * xi],
        axis=-1,
    )
    ddN = np.stack(
        [(-6 + 12 * xi) / h**2, (-4 + 6 * xi) / h, (6 - 12 * xi) / h**2, (6 * xi - 2) / h],
        axis=-1,
    )
    return N, dN, ddN


def shape_functions_scalar(xi: float, h: float) -> np.ndarray:
    """(3, 4) array of N, dN/dx, d2N/dx2 at one point: the fast path of the time loop."""
    xi2 = xi * xi
    xi3 = xi2 * xi
    return np.array(
        [
            [1 - 3 * xi2 + 2 * xi3, h * (xi - 2 * xi2 + xi3), 3 * xi2 - 2 * xi3, h * (xi3 - xi2)],
            [
                (-6 * xi + 6 * xi2) / h,
                1 - 4 * xi + 3 * xi2,
                (6 * xi - 6 * xi2) / h,
                3 * xi2 - 2 * xi,
            ],
            [
                (-6 + 12 * xi) / (h * h),
                (-4 + 6 * xi) / h,
                (6 - 12 * xi) / (h * h),
                (6 * xi - 2) / h,
            ],
        ]
    )
