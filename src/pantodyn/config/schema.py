"""Validated configuration of a pantodyn model.

Every quantity is in SI units; the unit of each field is the bracketed prefix of its
description (``[N]``, ``[kg/m]``, ...).  Heights use z up, measured from the contact
wire's design height at the supports (z = 0 there); x runs along the line from the
first support.

The schema is the single source of truth for what a config may contain: the loader,
``pantodyn show`` (which prints units from these descriptions) and the presets all
go through it.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from .pantographs import Frame, Pantograph, Train  # noqa: F401 (Frame: the schema's, re-exported)
from .sections import PositiveFloat, _brief, _Section

#: the most elements per wire a model may have (1000 spans of 55 m at 0.125 m take 440 000):
#: beyond it the build would exhaust the memory before anything is said
MAX_ELEMENTS = 1_000_000


class Meta(_Section):
    """What the model is and where it comes from."""

    name: str = Field("custom", description="short name of the model")
    description: str = Field("", description="one-line description")
    source: str = Field("", description="where the model's data come from")


class Presag(_Section):
    """Design pre-sag of the contact wire in each span (a parabola below z = 0)."""

    kind: Literal["none", "parabolic"] = Field(
        "none", description="'none' (flat contact wire) or 'parabolic'"
    )
    midspan: float = Field(
        0.0, ge=0, description="[m] pre-sag at the middle of the span (downward, >= 0)"
    )
    between: Literal["supports", "end-droppers"] = Field(
        "supports",
        description="parabola runs between the two 'supports' or the first and last dropper "
        "('end-droppers'; flat outside)",
    )


class Line(_Section):
    """Geometry of the line: spans, system height, droppers."""

    spans: int = Field(10, ge=1, le=1000, description="[-] number of spans")
    span_length: float | list[PositiveFloat] = Field(
        55.0,
        description="[m] span length: one value for every span, or one value per span",
    )
    system_height: PositiveFloat = Field(
        1.2, description="[m] messenger height above the contact wire at the supports"
    )
    dropper_positions: list[float] = Field(
        default_factory=lambda: [4.5 + 5.75 * k for k in range(9)],
        description="[m] dropper positions from the span's first support, the same in every span",
    )
    presag: Presag = Field(default_factory=Presag)

    @field_validator("span_length")
    @classmethod
    def _span_positive(cls, v):
        if isinstance(v, float | int) and v <= 0:
            raise ValueError("must be > 0")
        return v

    @model_validator(mode="after")
    def _check_geometry(self):
        lengths = self.span_lengths
        if isinstance(self.span_length, list) and len(self.span_length) != self.spans:
            raise ValueError(
                f"line.span_length = {self.span_length} has {len(self.span_length)} values but "
                f"line.spans = {self.spans}: give one value, or one per span"
            )
        pos = self.dropper_positions
        if not pos:
            raise ValueError("line.dropper_positions = []: give at least one dropper per span")
        if any(b <= a for a, b in zip(pos, pos[1:], strict=False)):
            raise ValueError(f"line.dropper_positions = {pos}: must be strictly increasing")
        shortest = min(lengths)
        if pos and (pos[0] <= 0 or pos[-1] >= shortest):
            raise ValueError(
                f"line.dropper_positions = {pos}: must lie strictly inside the shortest span "
                f"(0, {shortest:g}) m of line.span_length"
            )
        if self.presag.kind == "parabolic" and self.presag.between == "end-droppers":
            if len(pos) < 2:
                raise ValueError(
                    "line.presag.between = 'end-droppers' needs at least two droppers per span"
                )
        return self

    @property
    def span_lengths(self) -> list[float]:
        """[m] length of each span."""
        if isinstance(self.span_length, list):
            return [float(s) for s in self.span_length]
        return [float(self.span_length)] * self.spans


class Wire(_Section):
    """A tensioned wire (messenger or contact wire) as an Euler-Bernoulli beam."""

    tension: PositiveFloat = Field(description="[N] axial tension")
    linear_mass: PositiveFloat = Field(description="[kg/m] mass per unit length")
    bending_stiffness: float = Field(
        description="[N*m^2] bending stiffness EI (> 0 needed by compatibility contact)",
        ge=0,
    )


class Droppers(_Section):
    """Droppers: springs, stiff in tension, nearly slack in compression."""

    tension_stiffness: PositiveFloat | None = Field(
        None, description="[N/m] stiffness in tension (give this or axial_rigidity)"
    )
    axial_rigidity: PositiveFloat | None = Field(
        None, description="[N] EA; stiffness in tension is EA / unstretched length"
    )
    compression_ratio: float = Field(
        0.0, ge=0, le=1, description="[-] stiffness in compression / stiffness in tension"
    )
    linear_mass: float = Field(0.117, ge=0, description="[kg/m] dropper mass per unit length")
    clamp_mass_messenger: float = Field(0.0, ge=0, description="[kg] clamp mass on the messenger")
    clamp_mass_contact_wire: float = Field(
        0.0, ge=0, description="[kg] clamp mass on the contact wire"
    )

    @model_validator(mode="after")
    def _one_stiffness(self):
        if (self.tension_stiffness is None) == (self.axial_rigidity is None):
            raise ValueError(
                "droppers: give exactly one of tension_stiffness [N/m] or axial_rigidity [N] "
                f"(given: tension_stiffness = {self.tension_stiffness}, "
                f"axial_rigidity = {self.axial_rigidity})"
            )
        return self


class Supports(_Section):
    """Messenger supports at the masts."""

    kind: Literal["spring", "fixed"] = Field(
        "spring", description="'spring' (vertical spring) or 'fixed' (no vertical motion)"
    )
    stiffness: PositiveFloat = Field(
        5.0e4, description="[N/m] vertical stiffness of a messenger support (kind = 'spring')"
    )
    mass: float = Field(0.0, ge=0, description="[kg] mass lumped at the messenger support point")


class SteadyArms(_Section):
    """Steady arms at the masts, acting on the contact wire."""

    mode: Literal["preloaded", "free"] = Field(
        "preloaded",
        description="'preloaded': holds the contact wire at its design height at the mast; "
        "'free': hangs on the wire, carrying no static load",
    )
    mass: float = Field(1.0, ge=0, description="[kg] steady-arm mass lumped on the contact wire")
    stiffness: float = Field(
        0.0, ge=0, description="[N/m] vertical stiffness of the steady arm (to ground)"
    )


class Ends(_Section):
    """How the wires end beyond the first and last support."""

    condition: Literal["pinned", "clamped"] = Field(
        "pinned",
        description="at the anchor points both wires are 'pinned' (no vertical motion) or "
        "'clamped' (no vertical motion, no rotation)",
    )
    extension: float = Field(
        0.0,
        ge=0,
        description="[m] wire length beyond the end supports up to the anchor points "
        "(0: anchored at the end supports)",
    )


class Damping(_Section):
    """Structural damping of the catenary."""

    kind: Literal["rayleigh", "modal", "viscous"] = Field(
        "rayleigh",
        description="'rayleigh' (C = alpha*M + beta*K), 'modal' (one ratio for every mode) or "
        "'viscous' (distributed dashpots on each wire)",
    )
    alpha: float = Field(0.0, ge=0, description="[1/s] mass-proportional Rayleigh coefficient")
    beta: float = Field(0.0, ge=0, description="[s] stiffness-proportional Rayleigh coefficient")
    ratio: float = Field(0.0, ge=0, lt=1, description="[-] modal damping ratio (kind = 'modal')")
    messenger_viscous: float = Field(
        0.0, ge=0, description="[N*s/m^2] distributed viscous damping on the messenger"
    )
    contact_wire_viscous: float = Field(
        0.0, ge=0, description="[N*s/m^2] distributed viscous damping on the contact wire"
    )


class Mesh(_Section):
    """Finite-element discretisation."""

    element_length: float = Field(0.2, gt=0, le=10, description="[m] largest beam element length")


class Simulation(_Section):
    """The dynamic run: speed, solver, time step."""

    speed_kmh: float = Field(300.0, gt=0, description="[km/h] running speed")
    solver: Literal[
        "direct-newmark", "modal-rk4", "modal-newmark", "direct-explicit", "direct-imex", "auto"
    ] = Field(
        "direct-newmark",
        description="'auto' (the EN 50318 presets: direct-imex where it applies, i.e. one "
        "pantograph, compatibility by a Lagrange multiplier, Rayleigh damping and the compiled "
        "loop, else direct-newmark; the run's config names the one that ran), "
        "'direct-newmark' (implicit Newmark on the full FE model, the reference), "
        "'modal-rk4' (the seed's method: Galerkin on FE modes, fixed-step RK4), "
        "'modal-newmark' (the same basis, integrated as direct-newmark) or 'direct-explicit' "
        "(the FE model with a lumped mass, explicit central differences: ~8x less CPU, force "
        "statistics within the accuracy criterion on the reference cases, the loss of contact "
        "0.1-0.4 point off; "
        "docs/explicit.md) or 'direct-imex' (the contact wire as direct-newmark, the messenger "
        "explicit on a lumped mass: ~2x less CPU in the dynamics, within the criterion on the "
        "reference cases; one pantograph; docs/imex.md)",
    )
    time_step: float = Field(2e-4, gt=0, le=0.01, description="[s] time step")
    start_x: float | None = Field(
        None, description="[m] pantograph position at t = 0 (default: the first support)"
    )
    end_x: float | None = Field(
        None,
        description="[m] position where the run ends (default: where nothing later reaches the "
        "statistics: the last pantograph 0.29 s past the analysis section at the 20 Hz filter, "
        "analysis.filter_settling_time; the last support if that is nearer; give the last "
        "support's x to run the whole line)",
    )
    integrator: Literal["newmark", "hht-alpha"] = Field(
        "hht-alpha",
        description="time integration of the Newmark solvers (direct-newmark, modal-newmark): "
        "'newmark' (Newmark's family with newmark_beta and newmark_gamma) or 'hht-alpha' "
        "(Hilber-Hughes-Taylor: second order with high-frequency damping; beta and gamma "
        "follow from hht_alpha; see docs/dynamics.md)",
    )
    hht_alpha: float = Field(
        -0.05,
        ge=-1.0 / 3.0,
        le=0.0,
        description="[-] HHT alpha (integrator = 'hht-alpha' only): the forces are weighted "
        "(1 + alpha) at t_n+1 and -alpha at t_n; beta = (1 - alpha)^2 / 4 and gamma = 1/2 - "
        "alpha are derived from it; 0 is the trapezoidal rule, more negative damps more",
    )
    newmark_beta: float = Field(
        0.275625,
        gt=0,
        le=0.5,
        description="[-] Newmark beta ((gamma + 1/2)^2 / 4); not used with integrator = "
        "'hht-alpha' (derived from hht_alpha there)",
    )
    newmark_gamma: float = Field(
        0.55,
        ge=0.5,
        le=1.0,
        description="[-] Newmark gamma (> 1/2 damps high frequencies: see docs/dynamics.md); "
        "not used with integrator = 'hht-alpha' (derived from hht_alpha there)",
    )
    rk4_substeps: Annotated[int, Field(ge=1, le=10000)] | Literal["auto"] = Field(
        "auto",
        description="[-] modal-rk4 only: classical RK4 sub-steps per time step; 'auto' takes "
        "the fewest that keep each sub-step within 0.9 of RK4's exact stable step on the basis "
        "(damping included: stiffness-damped top modes are overdamped and limit it); a count "
        "too small for stability is refused",
    )
    explicit_substeps: Annotated[int, Field(ge=1, le=10000)] | Literal["auto"] = Field(
        "auto",
        description="[-] direct-explicit only: central-difference sub-steps per time step; "
        "'auto' takes the fewest that keep each sub-step within 0.9 of the lumped model's "
        "stable step (damping included); a count too small for stability is refused",
    )
    imex_substeps: Annotated[int, Field(ge=1, le=10000)] | Literal["auto"] = Field(
        "auto",
        description="[-] direct-imex only: the explicit messenger's sub-steps per time step; "
        "'auto' takes the fewest that keep each within 0.9 of the messenger's stable step "
        "(damping included, the contact wire held); a count too small for stability is refused",
    )
    compiled: bool = Field(
        True,
        description="modal-newmark, direct-newmark: run the time loop compiled (numba) where "
        "it applies (integrator 'newmark' or 'hht-alpha', compatibility contact by a Lagrange "
        "multiplier; diagonal modal matrices or the banded FE ones); false forces the Python "
        "loop (the same results to round-off)",
    )


class Contact(_Section):
    """The pantograph-catenary contact law."""

    law: Literal["compatibility", "penalty"] = Field(
        "compatibility",
        description="'compatibility' (head moves with the wire while in contact; the seed's "
        "method) or 'penalty' (a stiff spring, as most published codes)",
    )
    formulation: Literal["lagrange", "elimination"] = Field(
        "lagrange",
        description="how the Newmark solvers impose compatibility: 'lagrange' (multiplier at "
        "acceleration level, then projection) or 'elimination' (the seed's null-space "
        "elimination; modal-rk4 always eliminates)",
    )
    stiffness: float = Field(5.0e4, gt=0, description="[N/m] penalty stiffness (law = 'penalty')")
    damping: float = Field(0.0, ge=0, description="[N*s/m] penalty damping (law = 'penalty')")


_FRICTION_DIRECTION_ALIASES = {"opening": "knuckle-trailing", "closing": "knuckle-leading"}


class Friction(_Section):
    """Coulomb friction at the strip, felt vertically through the pantograph frame (seed s.2.4).

    The friction force mu*F_pw on the head is longitudinal; through the articulated frame it
    acts on the head like a vertical force of (A/M)*mu*F_pw (seed Eqs. 15-20), which adds to
    the uplift in one running direction and takes from it in the other.
    """

    mu: float = Field(
        0.0, ge=0, le=2.0, description="[-] Coulomb friction coefficient strip-wire (0: off)"
    )
    direction: Literal["knuckle-trailing", "knuckle-leading"] = Field(
        "knuckle-trailing",
        description="running direction of the frame: 'knuckle-trailing' (the seed's "
        "'opening'; friction adds to the uplift where A/M > 0) or 'knuckle-leading' (the "
        "seed's 'closing'); the seed's words are accepted as aliases",
    )
    transfer_coefficient: float | None = Field(
        None,
        description="[-] transfer coefficient A/M given directly (empty: computed from "
        "pantograph.frame at its rising angle)",
    )

    @field_validator("direction", mode="before")
    @classmethod
    def _alias(cls, value):
        return _FRICTION_DIRECTION_ALIASES.get(value, value)


#: [Hz] modal.max_freq's default (the global basis' cut-off)
GLOBAL_MAX_FREQ = 400.0


class Modal(_Section):
    """The modal basis of the 'modal-rk4' and 'modal-newmark' solvers."""

    max_freq: float = Field(
        GLOBAL_MAX_FREQ,
        gt=0,
        description="[Hz] basis = 'global': keep all modes of the taut line below this frequency",
    )
    correction: Literal["none", "droppers", "droppers+contact"] = Field(
        "droppers+contact",
        description="static correction vectors added to the modes: 'none' (plain truncation), "
        "'droppers' (one per dropper), 'droppers+contact' (also unit loads along the contact "
        "wire of the analysis section)",
    )
    basis: Literal["global", "components"] = Field(
        "global",
        description="how the basis is built: 'global' (the line's modes below max_freq from one "
        "eigen-solve of the whole line, plus the corrections) or 'components' (component mode "
        "synthesis, Craig-Bampton: each span's fixed-interface modes below component_max_freq, "
        "the static constraint modes of the mast DOFs and the corrections, orthonormalised by "
        "one reduced eigen-solve; no eigen-solve of the whole line; docs/components.md)",
    )
    component_max_freq: float = Field(
        300.0,
        gt=0,
        description="[Hz] basis = 'components': keep each span's fixed-interface modes (the "
        "masts' DOFs clamped) below this frequency (max_freq is then not used)",
    )
    coordinates: Literal["modal", "craig-bampton"] = Field(
        "modal",
        description="the coordinates 'modal-newmark' integrates in: 'modal' (the basis "
        "orthonormalised, M = I and K diagonal) or 'craig-bampton' (basis = 'components' "
        "only: each span's own modes and the masts' DOFs, without the reduced eigen-solve; "
        "the same subspace, so the same results to round-off; Rayleigh damping; "
        "docs/components.md)",
    )

    @model_validator(mode="after")
    def _check_cutoff(self):
        # a cut-off the basis would not use must not pass silently: a component basis (the
        # EN 50318 presets') ignores max_freq, the global basis' cut-off
        if self.basis == "components" and self.max_freq != GLOBAL_MAX_FREQ:
            raise ValueError(
                f"modal.max_freq = {self.max_freq:g}: the global basis' cut-off, not used by "
                "modal.basis = 'components' (its cut-off is modal.component_max_freq = "
                f"{self.component_max_freq:g} Hz): set modal.basis = 'global' for the line's "
                f"modes below {self.max_freq:g} Hz, or modal.component_max_freq"
            )
        if self.coordinates == "craig-bampton" and self.basis != "components":
            raise ValueError(
                f"modal.coordinates = 'craig-bampton' with modal.basis = {self.basis!r}: the "
                "Craig-Bampton coordinates are those of the component basis; set modal.basis = "
                "'components'"
            )
        return self


class Analysis(_Section):
    """Post-processing of the contact force (EN 50317/50318 practice)."""

    cutoff_hz: float = Field(20.0, gt=0, description="[Hz] low-pass cut-off of the contact force")
    filter_order: int = Field(
        4, ge=1, le=12, description="[-] Butterworth order (applied forward and backward)"
    )
    spans: list[Annotated[int, Field(ge=1)]] = Field(
        default_factory=list,
        description="[-] analysis section as span numbers, 1-based (empty: the two central spans)",
    )
    loss_threshold: float = Field(
        0.0, ge=0, description="[N] contact counts as lost where the raw force is <= this"
    )


class SourceNote(_Section):
    """Where one config value comes from and how sure it is."""

    source: str
    confidence: Literal["confirmed", "agreed", "provisional", "stand-in", "choice"] = Field(
        description="'confirmed' (two independent sources), 'agreed' (sources we saw agree), "
        "'provisional' (sources disagree or unverified), 'stand-in' (not given; a documented "
        "assumption), 'choice' (a modelling choice of pantodyn's)"
    )
    note: str = ""


class ModelConfig(_Section):
    """A whole pantodyn model: the catenary, its discretisation and the pantograph."""

    meta: Meta = Field(default_factory=Meta)
    line: Line = Field(default_factory=Line)
    messenger: Wire = Field(
        default_factory=lambda: Wire(tension=16000.0, linear_mass=1.08, bending_stiffness=131.7)
    )
    contact_wire: Wire = Field(
        default_factory=lambda: Wire(tension=22000.0, linear_mass=1.35, bending_stiffness=195.0)
    )
    droppers: Droppers = Field(default_factory=lambda: Droppers(axial_rigidity=2.0e5))
    supports: Supports = Field(default_factory=Supports)
    steady_arms: SteadyArms = Field(default_factory=SteadyArms)
    ends: Ends = Field(default_factory=Ends)
    damping: Damping = Field(default_factory=Damping)
    mesh: Mesh = Field(default_factory=Mesh)
    pantograph: Pantograph = Field(default_factory=Pantograph)
    train: Train = Field(default_factory=Train)
    simulation: Simulation = Field(default_factory=Simulation)
    contact: Contact = Field(default_factory=Contact)
    friction: Friction = Field(default_factory=Friction)
    modal: Modal = Field(default_factory=Modal)
    analysis: Analysis = Field(default_factory=Analysis)
    sources: dict[str, SourceNote] = Field(
        default_factory=dict,
        description="source and confidence of each value, keyed by its dotted name",
    )

    @property
    def train_pantographs(self) -> list[Pantograph]:
        """The model of each pantograph of the train, leading first (``train.pantographs``,
        else ``pantograph`` for each of ``train.pantograph_offsets``)."""
        given = self.train.pantographs
        return (
            list(given)
            if given is not None
            else [self.pantograph] * len(self.train.pantograph_offsets)
        )

    @model_validator(mode="after")
    def _mesh_fits_the_line(self):
        line, h = self.line, self.mesh.element_length
        pos, lengths = line.dropper_positions, line.span_lengths
        # the elements end at every mast and dropper: an element_length above the shortest
        # bay would not be the mesh's, and the run's checks (steps per element) rely on it
        bays = [pos[0], *(b - a for a, b in zip(pos, pos[1:], strict=False))]
        bays.append(min(lengths) - pos[-1])
        shortest = min(bays)
        if h > shortest * (1.0 + 1e-12):
            raise ValueError(
                f"mesh.element_length = {h:g}: longer than the shortest dropper bay "
                f"{shortest:g} m (line.dropper_positions, line.span_length); the elements end at "
                f"every mast and dropper, give mesh.element_length <= {shortest:g} m"
            )
        per_wire = (sum(lengths) + 2.0 * self.ends.extension) / h
        if per_wire > MAX_ELEMENTS:
            raise ValueError(
                f"mesh.element_length = {h:g}: line.span_length = {_brief(line.span_length)} "
                f"over line.spans = {line.spans} ({sum(lengths):g} m) and ends.extension = "
                f"{self.ends.extension:g} m at each end would take {per_wire:.3g} elements per "
                f"wire; at most {MAX_ELEMENTS:.0e} are allowed (a coarser mesh or a shorter line)"
            )
        return self
