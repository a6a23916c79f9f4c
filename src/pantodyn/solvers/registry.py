"""Solvers by name: each entry builds its structure (FE or modal) and its integrator."""

from __future__ import annotations

from dataclasses import dataclass

from ..config.schema import ModelConfig
from ..fem.model import Catenary
from ..pantograph.lumped import LumpedPantograph
from .base import Solver
from .modal import RK4Solver, modal_basis
from .newmark import NewmarkSolver
from .structure import fe_structure, modal_structure


@dataclass(frozen=True)
class SolverInfo:
    name: str
    description: str


SOLVERS = {
    "direct-newmark": SolverInfo(
        "direct-newmark", "implicit Newmark on the full FE model (the reference)"
    ),
    "modal-rk4": SolverInfo(
        "modal-rk4", "Galerkin on FE modes (+ static corrections), fixed-step RK4 (the seed's)"
    ),
    "modal-newmark": SolverInfo(
        "modal-newmark",
        "Galerkin on FE modes (+ static corrections), the reference's implicit Newmark and contact",
    ),
}


def compiled_loop(cfg: ModelConfig, structure, contact) -> bool:
    """Whether ``modal-newmark`` or ``direct-newmark`` runs the compiled time loop
    (solvers.compiled): asked for (``simulation.compiled``), Newmark's or HHT-alpha's
    integrator, a contact law imposed by a Lagrange multiplier (``contact.imposition``),
    exactly diagonal modal matrices or the banded FE ones, and numba importable."""
    sim = cfg.simulation
    if not getattr(sim, "compiled", True):
        return False
    if getattr(sim, "integrator", "newmark") not in ("newmark", "hht-alpha"):
        return False
    if getattr(contact, "imposition", None) != "lagrange":
        return False
    try:
        from .compiled.solver import supported
    except ImportError:  # pragma: no cover - numba missing: the Python loop
        return False
    return supported(structure, contact)


def config_basis(cfg: ModelConfig, cat: Catenary, window, info=None):
    """The modal basis (n_free, m) and omega (m,) [rad/s] the config's ``modal`` section asks
    for on this line (:func:`~pantodyn.solvers.modal.modal_basis`, cached on disk)."""
    mc = cfg.modal
    return modal_basis(
        cat,
        mc.max_freq,
        mc.correction,
        window,
        info,
        kind=mc.basis,
        component_max_freq=mc.component_max_freq,
    )


def make_solver(
    name: str,
    cfg: ModelConfig,
    cat: Catenary,
    pan: LumpedPantograph,
    contact,
    *,
    speed: float,
    x_start: float,
    x_end: float,
    window=None,
) -> Solver:
    """Build the named solver with its structure; returns the ready-to-run solver."""
    sim = cfg.simulation
    common = dict(speed=speed, time_step=sim.time_step, x_start=x_start, x_end=x_end)
    # the Newmark solvers' integrator: Newmark's beta, gamma, or HHT-alpha (beta, gamma derived)
    integrator = dict(
        beta=sim.newmark_beta,
        gamma=sim.newmark_gamma,
        integrator=sim.integrator,
        alpha=sim.hht_alpha,
    )
    if name == "direct-newmark":
        st = fe_structure(cat, cfg.damping)
        engine = NewmarkSolver
        if compiled_loop(cfg, st, contact):
            from .compiled.solver import FastNewmarkSolver

            engine = FastNewmarkSolver
        return engine(st, pan, contact, **integrator, **common)
    if name in ("modal-rk4", "modal-newmark"):
        info: dict = {}
        basis, omega = config_basis(cfg, cat, window, info)
        st = modal_structure(cat, basis, cfg.damping, omega=omega)
        if name == "modal-rk4":
            solver = RK4Solver(st, pan, contact, substeps=sim.rk4_substeps, **common)
        else:
            # the same integrator and contact treatment as direct-newmark: with the full basis
            # it is the direct solver in other coordinates (tests/verification); compiled
            # where the case allows it (the same results to round-off)
            engine = NewmarkSolver
            if compiled_loop(cfg, st, contact):
                from .compiled.solver import FastNewmarkSolver

                engine = FastNewmarkSolver
            solver = engine(st, pan, contact, **integrator, **common)
        solver.basis_size = basis.shape[1]
        solver.basis_from_cache = info["from_cache"]
        return solver
    raise ValueError(f"simulation.solver = {name!r}: allowed {', '.join(SOLVERS)}")
