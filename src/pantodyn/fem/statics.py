r"""Statics of the catenary: dropper lengths for the design profile, then a nonlinear check.

Step 1 (design, "form finding"). The contact wire alone, under its weight, the clamps, half of
each dropper and the steady arms, is held at its design height at every dropper (and, with
preloaded steady arms, at every mast). The reactions at those points are the dropper tensions
and the steady-arm forces the design needs. A dropper that would have to push is an error.

Step 2. The messenger alone, under its weight, its clamps, half of each dropper and the dropper
tensions, is held at the system height at every support; its reactions are the support preloads.

Step 3. Each dropper's stretched length is the messenger height minus the contact-wire height
at its position; its unstretched length is that less the elastic stretch of its tension.
Dropper masses depend on the lengths, so steps 1-3 are repeated until the lengths settle.

Step 4 (check). The whole line is solved again, coupled, from straight wires, with the
tension-only dropper law (semi-smooth Newton on the set of taut droppers), the support and
steady-arm springs with their preloads. The contact wire must come back to its design profile;
the largest height error and the residual of the solve are reported.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..catenary.droppers import dropper_force, dropper_stiffness


class StaticsError(ValueError):
    """The design profile cannot be held, or the static solve does not converge."""


@dataclass(frozen=True)
class StaticState:
    """The catenary's static equilibrium under gravity.

    Attributes
    ----------
    u : (n_dof,) array — static displacements [m] and slopes from the straight reference lines
    dropper_length : (n_droppers,) [m] — stretched length at equilibrium
    dropper_unstretched_length : (n_droppers,) [m] — length to cut (no load)
    dropper_tension : (n_droppers,) [N] — static tension (> 0)
    dropper_stiffness : (n_droppers,) [N/m] — stiffness in tension
    support_force : (n_supports,) [N] — upward force of each messenger support at equilibrium
    steady_arm_force : (n_supports,) [N] — upward force of each steady arm on the contact wire
    anchor_force : (n_constrained,) [N or N*m] — reactions at the constrained DOFs
    residual : float [-] — ||K(u) u - f|| / ||f|| of the coupled nonlinear check
    iterations : int — Newton iterations of the check
    max_height_error : float [m] — largest |contact-wire height - design| at droppers and
        (preloaded steady arms) at masts, from the check solve
    """

    u: np.ndarray
    dropper_length: np.ndarray
    dropper_unstretched_length: np.ndarray
    dropper_tension: np.ndarray
    dropper_stiffness: np.ndarray
    support_force: np.ndarray
    steady_arm_force: np.ndarray
    anchor_force: np.ndarray
    residual: float
    iterations: int
    max_height_error: float
    details: dict = field(default_factory=dict)

    @property
    def dropper_elongation(self) -> np.ndarray:
        """[m] static stretch of each dropper (tension / stiffness)."""
        return self.dropper_tension / self.dropper_stiffness


def solve_with_prescribed(K: sp.spmatrix, f: np.ndarray, active, fixed, values):
    """Solve K u = f + r on the DOFs ``active``, with u[fixed] = values (fixed within active).

    Returns the full-length u (zero outside ``active``) and the reactions r at ``fixed``.
    """
    active = np.asarray(active)
    fixed = np.asarray(fixed)
    mask = np.isin(active, fixed)
    free = active[~mask]
    u = np.zeros(len(f))
    u[fixed] = values
    K = K.tocsr()
    rhs = f[free] - K[free][:, fixed] @ u[fixed]
    u[free] = spla.spsolve(K[free][:, free].tocsc(), rhs)
    reactions = K[fixed] @ u - f[fixed]
    return u, reactions


def coupled_equilibrium(
    K_linear: sp.spmatrix,
    f_ext: np.ndarray,
    free: np.ndarray,
    B: sp.spmatrix,
    elongation0: np.ndarray,
    k_tension: np.ndarray,
    compression_ratio: float,
    u0: np.ndarray | None = None,
    tol: float = 1e-8,
    max_iter: int = 50,
):
    r"""Solve ``K u + B^T f_d(e0 + B u) = f_ext`` on the free DOFs (semi-smooth Newton).

    ``K_linear`` holds everything but the droppers; ``f_d`` is the dropper law of
    :func:`pantodyn.catenary.dropper_force`. The law is piecewise linear, so Newton converges
    once the set of taut droppers stops changing.

    Returns
    -------
    u : (n_dof,) array, relative residual, iterations
    """
    n = len(f_ext)
    u = np.zeros(n) if u0 is None else u0.copy()
    K = K_linear.tocsr()
    Bf = B.tocsr()[:, free]
    Kff = K[free][:, free]
    fnorm = max(np.linalg.norm(f_ext[free]), 1.0)
    rel = np.inf
    for it in range(1, max_iter + 1):
        e = elongation0 + B @ u
        r = K[free] @ u + Bf.T @ dropper_force(e, k_tension, compression_ratio) - f_ext[free]
        kt = dropper_stiffness(e, k_tension, compression_ratio)
        Kt = (Kff + Bf.T @ sp.diags(kt) @ Bf).tocsc()
        du = spla.spsolve(Kt, -r)
        u[free] += du
        e_new = elongation0 + B @ u
        r_new = (
            K[free] @ u + Bf.T @ dropper_force(e_new, k_tension, compression_ratio) - f_ext[free]
        )
        rel = float(np.linalg.norm(r_new) / fnorm)
        same_set = np.array_equal(e >= 0, e_new >= 0)
        if same_set and rel < tol:
            return u, rel, it
    raise StaticsError(
        f"statics: the nonlinear static solve did not converge in {max_iter} iterations "
        f"(relative residual {rel:.3g})"
    )
