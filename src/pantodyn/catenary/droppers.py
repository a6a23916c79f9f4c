"""The dropper law: a spring stiff in tension, nearly slack in compression (seed Eq. 6).

The dropper force is ``f = k_t * e`` for an elongation ``e >= 0`` and ``f = k_c * e`` for
``e < 0``, with ``e`` the stretch beyond the unstretched length (positive = longer) and
``k_c = compression_ratio * k_t``. A positive ``f`` pulls the two wires together.
"""

from __future__ import annotations

import numpy as np


def dropper_force(elongation, tension_stiffness, compression_ratio):
    """Dropper force [N] for elongation(s) [m]; array-friendly, no Python loop."""
    e = np.asarray(elongation, dtype=float)
    k = np.where(e >= 0.0, tension_stiffness, compression_ratio * np.asarray(tension_stiffness))
    return k * e


def dropper_stiffness(elongation, tension_stiffness, compression_ratio):
    """Tangent stiffness [N/m] of the dropper law at the given elongation(s)."""
    e = np.asarray(elongation, dtype=float)
    kt = np.asarray(tension_stiffness, dtype=float)
    return np.where(e >= 0.0, kt, compression_ratio * kt)
