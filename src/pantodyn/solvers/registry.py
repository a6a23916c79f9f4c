"""Solvers by name: each entry builds its structure (FE or modal) and its integrator."""

from __future__ import annotations

from dataclasses import dataclass

from ..config.schema import ModelConfig
from ..fem.model import Catenary
from ..notes import Note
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
    "direct-explicit": SolverInfo(
        "direct-explicit",
        "explicit central differences on the FE model with a lumped mass (no factorisation)",
    ),
    "direct-imex": SolverInfo(
        "direct-imex",
        "the FE model partitioned: the contact wire as direct-newmark, the messenger explicit "
        "on a lumped mass (one pantograph)",
    ),
}


#: the solver name that chooses one of SOLVERS for the run (:func:`auto_solver`)
AUTO = "auto"


def imex_refusal(cfg: ModelConfig) -> str | None:
    """The field and value of this config that ``direct-imex`` cannot run, or None where it
    can: one pantograph, compatibility by a Lagrange multiplier, Rayleigh damping (its
    structural checks, a messenger held by a support or a mass coupling the wires, cannot
    arise from a config). The one home of that rule: the solver refuses by it, ``auto``
    chooses by it."""
    offsets = list(cfg.train.pantograph_offsets)
    if len(offsets) > 1:
        return f"train.pantograph_offsets = {offsets}"
    if cfg.contact.law != "compatibility":
        return f"contact.law = {cfg.contact.law!r}"
    if cfg.contact.formulation != "lagrange":
        return f"contact.formulation = {cfg.contact.formulation!r}"
    if cfg.damping.kind != "rayleigh":
        return f"damping.kind = {cfg.damping.kind!r}"
    return None


#: what direct-imex runs, for its refusals
IMEX_SCOPE = (
    "simulation.solver = 'direct-imex' runs one pantograph, compatibility by a Lagrange "
    "multiplier (contact.law = 'compatibility', contact.formulation = 'lagrange') and Rayleigh "
    "damping (damping.kind = 'rayleigh') only; direct-newmark runs the others (a train also "
    "direct-explicit, modal-newmark or modal-rk4)"
)


def auto_solver(cfg: ModelConfig) -> str:
    """The solver ``simulation.solver = 'auto'`` runs: ``direct-imex`` where it applies and the
    compiled loop is asked for (``simulation.compiled``: it has no Python loop), the cheapest
    solver measured to meet the accuracy criterion on the reference cases (1.6-1.8x less time
    than direct-newmark on the EN 50318 lines at 300 km/h: docs/imex.md), else
    ``direct-newmark``."""
    imex = imex_refusal(cfg) is None and cfg.simulation.compiled
    return "direct-imex" if imex else "direct-newmark"


class CompiledLoopUnavailable(Note):
    """A run asked for the compiled time loop (``simulation.compiled = true``, the default) and
    cannot have it: it runs the Python loop (the same results to round-off, slower)."""


def _not_lagrange(contact) -> str | None:
    """The config field and value that keep a contact law from being imposed by a Lagrange
    multiplier ("contact.law = 'penalty'", ...), or None where it is."""
    imposition = getattr(contact, "imposition", None)
    if imposition == "lagrange":
        return None
    if imposition == "penalty":
        return "contact.law = 'penalty'"
    return f"contact.formulation = {imposition!r}"


def compiled_loop_refusal(cfg: ModelConfig, structure, contact) -> str | None:
    """Why ``modal-newmark`` or ``direct-newmark`` cannot run the compiled time loop
    (solvers.compiled) on this case, or None where it can. It needs Newmark's or HHT-alpha's
    integrator, a contact law imposed by a Lagrange multiplier (``contact.imposition``),
    exactly diagonal modal matrices or the banded FE ones, and numba importable."""
    sim = cfg.simulation
    integrator = getattr(sim, "integrator", "newmark")
    if integrator not in ("newmark", "hht-alpha"):
        return f"simulation.integrator = {integrator!r} has no compiled loop"
    what = _not_lagrange(contact)
    if what is not None:
        return f"{what}: the compiled loop imposes compatibility by a Lagrange multiplier only"
    try:
        from .compiled.solver import supported
    except ImportError as exc:  # numba missing: the Python loop
        return f"the compiled loop cannot be imported (numba missing? {exc})"
    if not supported(structure, contact):
        if getattr(structure, "kind", None) == "modal":
            return "the modal basis' matrices are not diagonal (the compiled loop needs them so)"
        return "the structure's matrices are not banded (the compiled loop needs them so)"
    return None


def compiled_loop(cfg: ModelConfig, structure, contact) -> bool:
    """Whether ``modal-newmark`` or ``direct-newmark`` runs the compiled time loop: asked for
    (``simulation.compiled``) and possible (:func:`compiled_loop_refusal`)."""
    if not getattr(cfg.simulation, "compiled", True):
        return False
    return compiled_loop_refusal(cfg, structure, contact) is None


def _newmark_engine(cfg: ModelConfig, st, contact):
    """(the Newmark solver class for the case, why the compiled loop was refused or None)."""
    if not getattr(cfg.simulation, "compiled", True):
        return NewmarkSolver, None  # the Python loop, as asked
    refusal = compiled_loop_refusal(cfg, st, contact)
    if refusal is not None:
        return NewmarkSolver, refusal
    from .compiled.solver import FastNewmarkSolver

    return FastNewmarkSolver, None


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
    if name == "direct-explicit":
        return _explicit(cfg, cat, [pan], [contact], [0.0], common)
    if name == "direct-imex":
        return _imex(cfg, cat, pan, contact, integrator, common)
    if name == "direct-newmark":
        st = fe_structure(cat, cfg.damping)
        engine, refusal = _newmark_engine(cfg, st, contact)
        solver = engine(st, pan, contact, **integrator, **common)
        solver.compiled_refusal = refusal
        return solver
    if name == "modal-newmark" and cfg.modal.coordinates == "craig-bampton":
        return _craig_bampton_newmark(cfg, cat, pan, contact, window, integrator, common)
    if name in ("modal-rk4", "modal-newmark"):
        if cfg.modal.coordinates == "craig-bampton":
            raise ValueError(
                "modal.coordinates = 'craig-bampton': integrated by 'modal-newmark' only "
                "(modal-rk4 needs the orthonormal modal coordinates, modal.coordinates = 'modal')"
            )
        info: dict = {}
        basis, omega = config_basis(cfg, cat, window, info)
        st = modal_structure(cat, basis, cfg.damping, omega=omega)
        if name == "modal-rk4":
            solver = RK4Solver(st, pan, contact, substeps=sim.rk4_substeps, **common)
            solver.compiled_refusal = (
                "simulation.solver = 'modal-rk4': the compiled loop is Newmark's and "
                "HHT-alpha's (direct-newmark, modal-newmark)"
                if getattr(sim, "compiled", True)
                else None
            )
        else:
            # the same integrator and contact treatment as direct-newmark: with the full basis
            # it is the direct solver in other coordinates (tests/verification); compiled
            # where the case allows it (the same results to round-off)
            engine, refusal = _newmark_engine(cfg, st, contact)
            solver = engine(st, pan, contact, **integrator, **common)
            solver.compiled_refusal = refusal
        solver.basis_size = basis.shape[1]
        solver.basis_from_cache = info["from_cache"]
        return solver
    raise ValueError(f"simulation.solver = {name!r}: allowed {', '.join(SOLVERS)}")


def _craig_bampton_newmark(cfg, cat, pan, contact, window, integrator, common):
    """``modal-newmark`` in the component basis' own Craig-Bampton coordinates
    (``modal.coordinates = 'craig-bampton'``: no reduced eigen-solve)."""
    from .modal import craig_bampton_system
    from .structure import craig_bampton_structure

    mc = cfg.modal
    if cfg.damping.kind != "rayleigh":  # (before the basis is built: craig_bampton_structure)
        raise ValueError(
            f"damping.kind = {cfg.damping.kind!r}: modal.coordinates = 'craig-bampton' needs "
            "'rayleigh' damping (C = alpha M + beta K keeps the coordinates' bordered form)"
        )
    info: dict = {}
    cb = craig_bampton_system(cat, mc.component_max_freq, mc.correction, window, info)
    st = craig_bampton_structure(cat, cb, cfg.damping)
    engine, refusal = _newmark_engine(cfg, st, contact)
    solver = engine(st, pan, contact, **integrator, **common)
    solver.compiled_refusal = refusal
    solver.basis_size = st.n
    solver.basis_from_cache = info["from_cache"]
    return solver


def make_train_solver(
    name: str,
    cfg: ModelConfig,
    cat: Catenary,
    pans: list[LumpedPantograph],
    contacts: list,
    offsets: list[float],
    *,
    speed: float,
    x_start: float,
    x_end: float,
    window=None,
) -> Solver:
    """Build the named solver for several pantographs (one model, one contact law and one
    offset [m] behind the leading one each, leading first; :mod:`.train`). The compiled loop
    is single-contact: a train runs the Python loop, and says so (``compiled_refusal``) when
    the compiled one was asked for."""
    from .train_modal import TrainRK4Solver
    from .train_newmark import TrainNewmarkSolver

    sim = cfg.simulation
    common = dict(speed=speed, time_step=sim.time_step, x_start=x_start, x_end=x_end)
    train = dict(offsets=[float(d) for d in offsets])
    integrator = dict(
        beta=sim.newmark_beta,
        gamma=sim.newmark_gamma,
        integrator=sim.integrator,
        alpha=sim.hht_alpha,
    )
    asked = getattr(sim, "compiled", True)
    if name == "direct-imex":
        what = imex_refusal(cfg) or f"train.pantograph_offsets = {list(offsets)}"
        raise ValueError(f"{what}: {IMEX_SCOPE}")
    if name == "direct-explicit":
        return _explicit(cfg, cat, pans, contacts, offsets, common)
    if name == "direct-newmark":
        st = fe_structure(cat, cfg.damping)
        solver = TrainNewmarkSolver(st, pans, contacts, **train, **integrator, **common)
    elif name in ("modal-rk4", "modal-newmark"):
        if cfg.modal.coordinates == "craig-bampton":
            raise ValueError(
                "modal.coordinates = 'craig-bampton': one pantograph only (the train's solvers "
                "take the orthonormal modal coordinates, modal.coordinates = 'modal')"
            )
        info: dict = {}
        basis, omega = config_basis(cfg, cat, window, info)
        st = modal_structure(cat, basis, cfg.damping, omega=omega)
        if name == "modal-rk4":
            solver = TrainRK4Solver(
                st, pans, contacts, substeps=sim.rk4_substeps, **train, **common
            )
        else:
            solver = TrainNewmarkSolver(st, pans, contacts, **train, **integrator, **common)
        solver.basis_size = basis.shape[1]
        solver.basis_from_cache = info["from_cache"]
    else:
        raise ValueError(f"simulation.solver = {name!r}: allowed {', '.join(SOLVERS)}")
    solver.compiled_refusal = None
    if asked:
        solver.compiled_refusal = (
            "simulation.solver = 'modal-rk4': the compiled loop is Newmark's and HHT-alpha's "
            "(direct-newmark, modal-newmark)"
            if name == "modal-rk4"
            else f"train.pantograph_offsets = {list(offsets)}: the compiled loop is "
            f"single-contact, {len(pans)} pantographs run the Python loop"
        )
    return solver


def _explicit(cfg: ModelConfig, cat: Catenary, pans, contacts, offsets, common) -> Solver:
    """``direct-explicit`` for one pantograph or a train (its loop is compiled for both).
    Imported here, not at the top: importing the compiled kernels' module decorates them,
    which must happen inside the command's warning handling (a read-only install's note)."""
    from .explicit import CentralDifferenceSolver

    st = fe_structure(cat, cfg.damping)
    solver = CentralDifferenceSolver(
        st,
        pans,
        contacts,
        offsets,
        cfg.damping,
        substeps=cfg.simulation.explicit_substeps,
        **common,
    )
    solver.compiled_refusal = None
    return solver


def _imex(cfg: ModelConfig, cat: Catenary, pan, contact, integrator, common) -> Solver:
    """``direct-imex``: one pantograph, compatibility by a Lagrange multiplier, Rayleigh
    damping, the FE structure (refused otherwise, in one line naming the field). Imported
    here, as :func:`_explicit`'s solver is."""
    what = imex_refusal(cfg)
    if what is not None:
        raise ValueError(f"{what}: {IMEX_SCOPE}")
    from .imex.solver import ImexSolver

    st = fe_structure(cat, cfg.damping)
    solver = ImexSolver(
        st, pan, contact, substeps=cfg.simulation.imex_substeps, **integrator, **common
    )
    solver.compiled_refusal = None
    return solver
