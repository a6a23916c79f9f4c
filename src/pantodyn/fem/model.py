"""The catenary FE model in its static state: :func:`build_catenary` runs geometry -> mesh ->
matrices -> statics and returns a :class:`Catenary`, plain data that later stages read.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..catenary.droppers import dropper_force
from ..catenary.geometry import LineGeometry, line_geometry
from ..config.schema import ModelConfig, Wire
from ..constants import GRAVITY
from . import assembly as asm
from .statics import StaticsError, StaticState, coupled_equilibrium, solve_with_prescribed


@dataclass(frozen=True)
class Catenary:
    """A catenary FE model linearised about its static state.

    Attributes
    ----------
    geometry : LineGeometry
    mesh : Mesh
    free : (n_free,) int array — unconstrained DOFs
    fixed : (n_fixed,) int array — constrained DOFs (anchors, fixed supports)
    M : (n_dof, n_dof) sparse — mass: consistent wire mass plus lumped clamps, half droppers,
        steady arms and support masses [kg]
    K_wires : sparse — bending + tension stiffness of both wires
    K_ground : sparse — support and steady-arm springs to ground
    K_droppers : sparse — droppers, all taut, with their stiffness in tension
    C_viscous : sparse — distributed viscous damping of the wires (if any)
    B_droppers : (n_droppers, n_dof) sparse — dropper elongation operator
    f_gravity : (n_dof,) — gravity load [N]
    f_preload : (n_dof,) — support / steady-arm preloads [N]
    compression_ratio : float — dropper stiffness in compression / in tension
    static : StaticState
    messenger, contact_wire : Wire — the wires' data
    """

    geometry: LineGeometry
    mesh: asm.Mesh
    free: np.ndarray
    fixed: np.ndarray
    M: sp.csr_matrix
    K_wires: sp.csr_matrix
    K_ground: sp.csr_matrix
    K_droppers: sp.csr_matrix
    C_viscous: sp.csr_matrix
    B_droppers: sp.csr_matrix
    f_gravity: np.ndarray
    f_preload: np.ndarray
    compression_ratio: float
    static: StaticState
    messenger: Wire
    contact_wire: Wire

    @property
    def K(self) -> sp.csr_matrix:
        """Tangent stiffness about the static state (all droppers taut)."""
        return (self.K_wires + self.K_ground + self.K_droppers).tocsr()

    @property
    def n_dof(self) -> int:
        return self.mesh.n_dof

    def free_matrices(self):
        """(M, K) restricted to the free DOFs, as CSC matrices."""
        f = self.free
        return self.M[f][:, f].tocsc(), self.K[f][:, f].tocsc()


def _constrained_dofs(mesh: asm.Mesh, cfg: ModelConfig) -> np.ndarray:
    ends = [0, mesh.n_nodes - 1]
    fixed = [mesh.dof(w, ends) for w in ("messenger", "contact_wire")]
    if cfg.ends.condition == "clamped":
        fixed += [mesh.dof(w, ends, slope=True) for w in ("messenger", "contact_wire")]
    if cfg.supports.kind == "fixed":
        fixed.append(mesh.dof("messenger", mesh.support_nodes))
    return np.unique(np.concatenate(fixed))


def build_catenary(cfg: ModelConfig, max_length_iterations: int = 20) -> Catenary:
    """Build the FE model of the line and solve its statics.

    Raises
    ------
    StaticsError
        If a dropper would need compression (or a negative length) to hold the design profile.
    """
    geom = line_geometry(cfg)
    mesh = asm.build_mesh(geom, cfg.mesh.element_length)
    n = mesh.n_dof
    g = GRAVITY
    d = cfg.droppers
    damp = cfg.damping
    viscous = (
        (damp.messenger_viscous, damp.contact_wire_viscous) if damp.kind == "viscous" else (0, 0)
    )
    K_wires, M_wires, C_visc = asm.assemble_wires(mesh, cfg.messenger, cfg.contact_wire, viscous)
    fixed = _constrained_dofs(mesh, cfg)
    free = np.setdiff1d(np.arange(n), fixed)

    m_dofs = mesh.dof("messenger", mesh.dropper_nodes)
    c_dofs = mesh.dof("contact_wire", mesh.dropper_nodes)
    s_dofs = mesh.dof("messenger", mesh.support_nodes)
    a_dofs = mesh.dof("contact_wire", mesh.support_nodes)
    f_wires = asm.wire_gravity_load(
        mesh, "messenger", cfg.messenger.linear_mass, g
    ) + asm.wire_gravity_load(mesh, "contact_wire", cfg.contact_wire.linear_mass, g)
    n_sup = len(mesh.support_nodes)

    # fixed lumped masses (not depending on dropper lengths)
    lumped_dofs = np.concatenate([m_dofs, c_dofs, s_dofs, a_dofs])
    lumped_fixed = np.concatenate(
        [
            np.full(len(m_dofs), d.clamp_mass_messenger),
            np.full(len(c_dofs), d.clamp_mass_contact_wire),
            np.full(n_sup, cfg.supports.mass),
            np.full(n_sup, cfg.steady_arms.mass),
        ]
    )
    H = geom.system_height
    z_design = geom.dropper_design_z
    cw_active = np.setdiff1d(
        np.concatenate(
            [
                mesh.dof("contact_wire", np.arange(mesh.n_nodes)),
                mesh.dof("contact_wire", np.arange(mesh.n_nodes), slope=True),
            ]
        ),
        fixed,
    )
    m_active = np.setdiff1d(
        np.concatenate(
            [
                mesh.dof("messenger", np.arange(mesh.n_nodes)),
                mesh.dof("messenger", np.arange(mesh.n_nodes), slope=True),
            ]
        ),
        fixed,
    )
    preloaded = cfg.steady_arms.mode == "preloaded"
    cw_targets = list(zip(c_dofs, z_design, strict=True))
    if preloaded:
        cw_targets += [(dof, 0.0) for dof in a_dofs if dof not in fixed]
    cw_fixed = np.array([t[0] for t in cw_targets], dtype=int)
    cw_values = np.array([t[1] for t in cw_targets])
    sup_fixed = np.array([dof for dof in s_dofs if dof not in fixed], dtype=int)

    length = H - z_design  # first guess of the dropper lengths
    for _ in range(max_length_iterations):
        half_dropper = 0.5 * d.linear_mass * length
        lumped = np.concatenate([lumped_fixed, half_dropper, half_dropper])
        lumped_all_dofs = np.concatenate([lumped_dofs, m_dofs, c_dofs])
        f_lumped = np.zeros(n)
        np.add.at(f_lumped, lumped_all_dofs, -g * lumped)
        f_grav = f_wires + f_lumped
        # step 1: contact wire held at its design profile
        u_cw, r_cw = solve_with_prescribed(K_wires, f_grav, cw_active, cw_fixed, cw_values)
        tension = r_cw[: len(c_dofs)]
        # step 2: messenger under the dropper tensions, held at the supports
        f_m = f_grav.copy()
        np.add.at(f_m, m_dofs, -tension)
        u_m, r_m = solve_with_prescribed(
            K_wires, f_m, m_active, sup_fixed, np.zeros(len(sup_fixed))
        )
        new_length = H + u_m[m_dofs] - z_design
        change = float(np.max(np.abs(new_length - length)))
        length = new_length
        converged = change < 1e-12
        if converged:
            break
    else:
        raise StaticsError(
            f"statics: the dropper lengths did not settle in {max_length_iterations} passes "
            f"(last change {change:.2e} m)"
        )

    bad = np.flatnonzero(tension <= 0)
    if bad.size:
        i = bad[0]
        raise StaticsError(
            f"statics: dropper {i} at x = {geom.dropper_x[i]:.3f} m would need compression "
            f"({tension[i]:.4g} N) to hold the design contact-wire profile; "
            f"{bad.size} dropper(s) affected: change the pre-sag, dropper positions or tensions"
        )
    if d.axial_rigidity is not None:
        unstretched = length / (1.0 + tension / d.axial_rigidity)
        k_t = d.axial_rigidity / unstretched
    else:
        k_t = np.full(len(length), float(d.tension_stiffness))
        unstretched = length - tension / k_t
    if np.any(unstretched <= 0):
        i = int(np.argmin(unstretched))
        raise StaticsError(
            f"statics: dropper {i} at x = {geom.dropper_x[i]:.3f} m gets a length of "
            f"{unstretched[i]:.4f} m: the system height {H} m is too small for the messenger sag"
        )

    # the preloads: support forces as found in step 2, steady-arm forces from step 1
    support_force = np.zeros(n_sup)
    for j, dof in enumerate(s_dofs):
        hit = np.flatnonzero(sup_fixed == dof)
        if hit.size:
            support_force[j] = r_m[hit[0]]
    steady_force = np.zeros(n_sup)
    if preloaded:
        for j, dof in enumerate(a_dofs):
            hit = np.flatnonzero(cw_fixed == dof)
            if hit.size:
                steady_force[j] = r_cw[hit[0]]

    # linear springs to ground and their preloads about the static state
    ground_dofs, ground_k = [], []
    if cfg.supports.kind == "spring":
        ground_dofs.append(s_dofs)
        ground_k.append(np.full(n_sup, cfg.supports.stiffness))
    ground_dofs.append(a_dofs)
    ground_k.append(np.full(n_sup, cfg.steady_arms.stiffness))
    K_ground = asm.diagonal_matrix(n, np.concatenate(ground_dofs), np.concatenate(ground_k))
    f_preload = np.zeros(n)
    np.add.at(f_preload, s_dofs, support_force)
    np.add.at(f_preload, a_dofs, steady_force)
    if not preloaded:
        # a free steady arm carries no static load: its spring rests at the static position
        f_preload[a_dofs] += cfg.steady_arms.stiffness * u_cw[a_dofs]
    M = (M_wires + asm.diagonal_matrix(n, lumped_all_dofs, lumped)).tocsr()
    K_dropper = asm.dropper_matrix(mesh, k_t)
    B = asm.dropper_elongation_operator(mesh)

    # step 4: the coupled nonlinear check, from straight wires
    K_lin = (K_wires + K_ground).tocsr()
    u, residual, iterations = coupled_equilibrium(
        K_lin, f_grav + f_preload, free, B, H - unstretched, k_t, d.compression_ratio
    )
    err = np.abs(u[c_dofs] - z_design)
    if preloaded:
        inner = np.setdiff1d(a_dofs, fixed)
        err = np.concatenate([err, np.abs(u[inner])])
    tension_check = dropper_force(H - unstretched + B @ u, k_t, d.compression_ratio)
    internal = K_lin @ u + B.T @ tension_check
    anchor_force = internal[fixed] - (f_grav + f_preload)[fixed]

    static = StaticState(
        u=u,
        dropper_length=H + u[m_dofs] - u[c_dofs],
        dropper_unstretched_length=unstretched,
        dropper_tension=tension_check,
        dropper_stiffness=k_t,
        support_force=support_force + _fixed_support_reactions(cfg, s_dofs, fixed, anchor_force),
        steady_arm_force=steady_force,
        anchor_force=anchor_force,
        residual=residual,
        iterations=iterations,
        max_height_error=float(err.max()) if err.size else 0.0,
        details={
            "design_tension": tension,
            "design_u_contact_wire": u_cw,
            "design_u_messenger": u_m,
        },
    )
    return Catenary(
        geometry=geom,
        mesh=mesh,
        free=free,
        fixed=fixed,
        M=M,
        K_wires=K_wires,
        K_ground=K_ground,
        K_droppers=K_dropper,
        C_viscous=C_visc,
        B_droppers=B,
        f_gravity=f_grav,
        f_preload=f_preload,
        compression_ratio=float(d.compression_ratio),
        static=static,
        messenger=cfg.messenger,
        contact_wire=cfg.contact_wire,
    )


def _fixed_support_reactions(cfg, s_dofs, fixed, anchor_force) -> np.ndarray:
    """Reactions of supports that are constrained DOFs (fixed supports, end anchors)."""
    out = np.zeros(len(s_dofs))
    for j, dof in enumerate(s_dofs):
        hit = np.flatnonzero(fixed == dof)
        if hit.size:
            out[j] = anchor_force[hit[0]]
    return out


def single_wire(
    length: float,
    wire: Wire,
    element_length: float,
    damping_beta: float = 0.0,
) -> tuple[Catenary, Damping]:  # noqa: F821
    """A single straight, weightless tensioned wire pinned at both ends, as a Catenary.

    For verification against closed forms (moving loads on strings and beams): the contact
    wire is the given wire on ``[0, length]``; every messenger DOF is constrained; there are no
    droppers, supports or steady arms, and the static state is the straight wire (u = 0).
    Returns the Catenary and a matching Rayleigh damping (stiffness-proportional beta [s]).
    """
    from ..catenary.geometry import LineGeometry
    from ..config.schema import Damping

    geom = LineGeometry(
        support_x=np.array([0.0, float(length)]),
        dropper_x=np.zeros(0),
        dropper_span=np.zeros(0, dtype=int),
        x_start=0.0,
        x_end=float(length),
        system_height=1.0,
        dropper_design_z=np.zeros(0),
        span_presag=(),
    )
    mesh = asm.build_mesh(geom, element_length)
    n = mesh.n_dof
    nodes = np.arange(mesh.n_nodes)
    dead = Wire(tension=1.0, linear_mass=1.0, bending_stiffness=0.0)
    K_wires, M, C_visc = asm.assemble_wires(mesh, dead, wire)
    fixed = np.unique(
        np.concatenate(
            [
                mesh.dof("messenger", nodes),
                mesh.dof("messenger", nodes, slope=True),
                mesh.dof("contact_wire", [0, mesh.n_nodes - 1]),
            ]
        )
    )
    free = np.setdiff1d(np.arange(n), fixed)
    zero = sp.csr_matrix((n, n))
    static = StaticState(
        u=np.zeros(n),
        dropper_length=np.zeros(0),
        dropper_unstretched_length=np.zeros(0),
        dropper_tension=np.zeros(0),
        dropper_stiffness=np.ones(0),
        support_force=np.zeros(2),
        steady_arm_force=np.zeros(2),
        anchor_force=np.zeros(len(fixed)),
        residual=0.0,
        iterations=0,
        max_height_error=0.0,
    )
    cat = Catenary(
        geometry=geom,
        mesh=mesh,
        free=free,
        fixed=fixed,
        M=M,
        K_wires=K_wires,
        K_ground=zero,
        K_droppers=zero,
        C_viscous=C_visc,
        B_droppers=sp.csr_matrix((0, n)),
        f_gravity=np.zeros(n),
        f_preload=np.zeros(n),
        compression_ratio=0.0,
        static=static,
        messenger=dead,
        contact_wire=wire,
    )
    return cat, Damping(kind="rayleigh", alpha=0.0, beta=damping_beta)
