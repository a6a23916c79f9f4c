"""The whole pipeline: config -> catenary -> statics -> solver -> record -> statistics -> Result.

:func:`simulate` is what the CLI, the tests and the sweeps call.
"""

from __future__ import annotations

import math
import time
import warnings
from pathlib import Path

import numpy as np

from .analysis import (
    analysis_window,
    centred_step_means,
    filter_settling_time,
    lowpass,
    statistics_from_record,
)
from .catenary.geometry import line_geometry
from .config import ConfigError, ModelConfig, load_config
from .constants import KMH
from .contact import CompatibilityContact, PenaltyContact
from .fem.model import build_catenary
from .notes import Note
from .pantograph.lumped import lumped_pantograph
from .results import PantographResult, Result
from .solvers import registry
from .solvers.base import SimulationError
from .solvers.record import record, record_train
from .solvers.registry import SOLVERS, CompiledLoopUnavailable, make_solver, make_train_solver
from .solvers.structure import matvec
from .version import __version__

#: the head must cross an element in at least this many steps: with compatibility contact the
#: wire's curvature under the head enters the force, and it jumps at every node; at 5 steps per
#: element the contact chatters even with the presets' damped Newmark (docs/dynamics.md)
MIN_STEPS_PER_ELEMENT = {"compatibility": 10, "penalty": 2}
#: compatibility imposed by a Lagrange multiplier with (nearly) no numerical damping -- the
#: trapezoidal rule (Newmark gamma = 1/2, HHT alpha = 0) up to less than the presets' gamma =
#: 0.55 / alpha = -0.05 -- chatters at the step/element ratios measured: the held mass of
#: tests/verification/test_dynamics_mass_contact.py (strict xfail _LAGRANGE_CHATTER) loses
#: contact 436 times at 10 steps per element with gamma = 1/2 on h = 0.125 m (71 at 12, none
#: from 16), 323 times at 16 on h = 0.0625 m (none from 20), and at 10 steps on h = 0.125 m
#: still 68 times with gamma = 0.52 and 25 with alpha = -0.03 (none at gamma = 0.53, alpha =
#: -0.04); the wire of test_dynamics_energy.py (_LAGRANGE_WIRE) 14 times at 8. Below this
#: numerical damping (gamma - 1/2, or -alpha) such runs need LAGRANGE_UNDAMPED_MIN_STEPS
LAGRANGE_MIN_DAMPING = 0.05
#: the most time steps a run may take: its records (about 20 numbers a step) must fit in memory
MAX_STEPS = 50_000_000
LAGRANGE_UNDAMPED_MIN_STEPS = 20


def resolve_run(
    config: str | Path | ModelConfig,
    speed_kmh: float | None = None,
    solver: str | None = None,
    contact: str | None = None,
) -> ModelConfig:
    """The config a :func:`simulate` call with these arguments runs, checked by
    :func:`check_run` (everything that can be checked before the line is built).

    Raises
    ------
    ConfigError — one line naming the field, the value and what is allowed
    """
    cfg = _resolve(config, speed_kmh, solver, contact)
    check_run(cfg)
    return cfg


def _resolve(config, speed_kmh, solver, contact) -> ModelConfig:
    cfg = config if isinstance(config, ModelConfig) else load_config(config)
    updates = {}
    if speed_kmh is not None:
        updates["simulation.speed_kmh"] = speed_kmh
    if solver is not None:
        updates["simulation.solver"] = solver
    if contact is not None:
        updates["contact.law"] = contact
    cfg = load_config(cfg, updates) if updates else cfg
    if cfg.simulation.solver == registry.AUTO:  # the run's config names the solver that ran
        cfg = load_config(cfg, {"simulation.solver": registry.auto_solver(cfg)})
    return cfg


def friction_factor(cfg: ModelConfig) -> float:
    """Vertical friction factor c [-]: strip friction acts on the head as an upward force
    c F_c (seed Eqs. 15-20: c = +mu A/M knuckle-trailing, -mu A/M knuckle-leading)."""
    from .pantograph.frame import friction_vertical_factor

    fr = cfg.friction
    c = friction_vertical_factor(cfg)
    if not c < 1.0:
        raise ConfigError(
            f"friction.mu = {fr.mu:g}: the vertical friction factor mu*A/M = {c:.3g} >= 1 "
            "would lock the frame (the head pulled into the wire); needs mu*A/M < 1"
        )
    return float(c)


def check_run(cfg: ModelConfig) -> None:
    """Reject a run that cannot be meaningful, with one line naming the value."""
    sim = cfg.simulation
    v = sim.speed_kmh * KMH
    cw = cfg.contact_wire
    c = np.sqrt(cw.tension / cw.linear_mass)
    if v >= c:
        raise ConfigError(
            f"simulation.speed_kmh = {sim.speed_kmh:g}: at or above the contact wire's wave "
            f"speed {c / KMH:.1f} km/h (sqrt(contact_wire.tension / contact_wire.linear_mass) "
            f"= sqrt({cw.tension:g} N / {cw.linear_mass:g} kg/m) = {c:.1f} m/s); must be below "
            "it"
        )
    allowed = (*SOLVERS, registry.AUTO)
    if sim.solver not in allowed:
        raise ConfigError(f"simulation.solver = {sim.solver!r}: allowed {', '.join(allowed)}")
    h = cfg.mesh.element_length
    steps = MIN_STEPS_PER_ELEMENT[cfg.contact.law]
    if v * sim.time_step > h / steps:
        raise ConfigError(
            f"simulation.time_step = {sim.time_step:g} s: too coarse for mesh.element_length = "
            f"{h:g} m at {sim.speed_kmh:g} km/h (with {cfg.contact.law} contact the head must "
            f"take at least {steps} steps per element: dt <= {h / steps / v:.3g} s)"
        )
    _check_lagrange_chatter(cfg, v, h)
    if cfg.contact.law == "compatibility" and min(cw.bending_stiffness, 1e300) <= 0.0:
        raise ConfigError(
            "contact_wire.bending_stiffness = 0: the compatibility contact law needs EI > 0 "
            "(on a string the constrained problem is singular)"
        )
    given = cfg.train.pantographs is not None
    for j, p in enumerate(cfg.train_pantographs):
        a, b, c0 = p.aerodynamic
        s = sim.speed_kmh
        uplift = p.static_uplift_force + a * s * s + b * s + c0
        if uplift <= 0.0:
            name = f"train.pantographs[{j}]" if given else "pantograph"
            raise ConfigError(
                f"{name}.aerodynamic = {p.aerodynamic} with "
                f"{name}.static_uplift_force = {p.static_uplift_force:g}: the "
                f"uplift force at {s:g} km/h is {uplift:.4g} N; the pantograph would never touch "
                "the wire (static_uplift_force + a v^2 + b v + c must be > 0)"
            )
    nyquist = 0.5 / sim.time_step
    if cfg.analysis.cutoff_hz >= nyquist:
        raise ConfigError(
            f"analysis.cutoff_hz = {cfg.analysis.cutoff_hz:g}: at or above the Nyquist frequency "
            f"{nyquist:g} Hz of simulation.time_step = {sim.time_step:g} s; must be below it"
        )
    n = cfg.line.spans
    if any(not 1 <= k <= n for k in cfg.analysis.spans):
        raise ConfigError(
            f"analysis.spans = {cfg.analysis.spans}: must be span numbers of the line, 1..{n} "
            f"(line.spans = {n})"
        )
    x_start, x_end, _ = run_extent(cfg)
    steps = (x_end - x_start) / v / sim.time_step
    if steps > MAX_STEPS:
        raise ConfigError(
            f"simulation.time_step = {sim.time_step:g} s: the run of {x_end - x_start:g} m at "
            f"simulation.speed_kmh = {sim.speed_kmh:g} would take {steps:.3g} steps; at most "
            f"{MAX_STEPS:.0e} (a larger step, a higher speed or a shorter run)"
        )
    for c in pantograph_configs(cfg):
        friction_factor(c)


def pantograph_configs(cfg: ModelConfig) -> list[ModelConfig]:
    """One config per pantograph of the train, leading first, its ``pantograph`` section that
    pantograph's model (``train.pantographs``); one pantograph: ``[cfg]`` itself."""
    if len(cfg.train.pantograph_offsets) == 1 and cfg.train.pantographs is None:
        return [cfg]
    return [cfg.model_copy(update={"pantograph": p}) for p in cfg.train_pantographs]


def line_key(cfg: ModelConfig) -> str:
    """What a modal basis depends on, as text: two configs with the same key share the basis
    of their line (the catenary, its mesh, the modal settings and the analysis section the
    contact corrections cover); speed, pantograph, contact and friction do not enter. Used to
    build each line's basis once in a sweep (:func:`prepare_basis`); the on-disk cache is keyed
    by the basis' inputs themselves, so a key that groups too much costs time, never a wrong
    basis."""
    import json

    data = cfg.model_dump(mode="json")
    keep = ("line", "messenger", "contact_wire", "droppers", "supports", "steady_arms", "ends")
    keep += ("mesh", "modal")
    key = {k: data[k] for k in keep}
    key["analysis_spans"] = data["analysis"]["spans"]
    return json.dumps(key, sort_keys=True)


def prepare_basis(config: str | Path | ModelConfig) -> bool:
    """Build the modal basis a run of ``config`` needs and store it in the on-disk cache
    (:mod:`pantodyn.cache`), without running it; False (nothing done) when its solver needs no
    basis or the cache is off. What a sweep runs once per line before that line's cases."""
    from . import cache
    from .solvers.registry import config_basis

    cfg = config if isinstance(config, ModelConfig) else load_config(config)
    if not cfg.simulation.solver.startswith("modal") or cache.cache_dir() is None:
        return False
    cat = build_catenary(cfg)
    window = analysis_window(cat.geometry.support_x, cfg.analysis.spans)
    config_basis(cfg, cat, window)
    return True


def _check_lagrange_chatter(cfg: ModelConfig, v: float, h: float) -> None:
    """Refuse compatibility by a Lagrange multiplier with less numerical damping than
    LAGRANGE_MIN_DAMPING at fewer than LAGRANGE_UNDAMPED_MIN_STEPS steps per element."""
    sim = cfg.simulation
    if cfg.contact.law != "compatibility" or cfg.contact.formulation != "lagrange":
        return
    if sim.solver == "modal-rk4":  # always eliminates the head (the seed's method)
        return
    hht = sim.integrator == "hht-alpha"
    damping = -sim.hht_alpha if hht else sim.newmark_gamma - 0.5
    steps = h / (v * sim.time_step)
    if damping >= LAGRANGE_MIN_DAMPING - 1e-12 or steps >= LAGRANGE_UNDAMPED_MIN_STEPS:
        return
    given = f"hht_alpha = {sim.hht_alpha:g}" if hht else f"newmark_gamma = {sim.newmark_gamma:g}"
    raise ConfigError(
        f"simulation.{given}: with compatibility contact by a Lagrange multiplier, numerical "
        f"damping below gamma = 0.55 / alpha = -0.05 makes the contact chatter below "
        f"{LAGRANGE_UNDAMPED_MIN_STEPS} steps per element (here {steps:.3g}; measured: gamma "
        f"= 1/2 loses contact 436 times at 10 steps on h = 0.125 m and 323 times at 16 on "
        f"h = 0.0625 m, tests/verification/test_dynamics_mass_contact.py); give "
        f"simulation.integrator = 'hht-alpha' with hht_alpha <= -0.05, newmark_gamma >= "
        f"0.55, contact.formulation = 'elimination', or "
        f"simulation.time_step <= {h / (LAGRANGE_UNDAMPED_MIN_STEPS * v):.3g} s "
        f"({LAGRANGE_UNDAMPED_MIN_STEPS} steps per element)"
    )


def run_extent(cfg: ModelConfig) -> tuple[float, float, tuple[float, float]]:
    """Where the run starts and ends [m] (the leading pantograph's positions) and its analysis
    section, from the line's geometry (no FE); raises ConfigError naming the field when they do
    not fit the line or each other. With several pantographs (``train.pantograph_offsets``) the
    run starts by default with the last one at the first support, every pantograph on the line,
    and must last until the last one has passed the analysis section."""
    geom = line_geometry(cfg)
    sim = cfg.simulation
    offsets = cfg.train.pantograph_offsets
    last = float(offsets[-1])  # the last pantograph's distance behind the leading one [m]
    # the leading pantograph's start: by default the last one starts at the first support
    first = geom.support_x[0] + last if last else geom.support_x[0]
    x_start = float(first if sim.start_x is None else sim.start_x)
    try:
        window = analysis_window(geom.support_x, cfg.analysis.spans)
    except ValueError as exc:
        raise ConfigError(
            f"analysis.spans = {cfg.analysis.spans}: {exc}; give contiguous span numbers in "
            f"1..{geom.n_spans}, each once"
        ) from None
    if sim.end_x is None:
        # the last pantograph leaves the section, and the filter settles: nothing later
        # reaches the statistics (analysis.filter_settling_time), so the run stops there
        v = sim.speed_kmh * KMH
        an = cfg.analysis
        settle = v * filter_settling_time(an.cutoff_hz, an.filter_order)
        x_end = float(min(geom.support_x[-1], window[1] + last + settle))
    else:
        x_end = float(sim.end_x)
    for name, x in (("simulation.start_x", x_start), ("simulation.end_x", x_end)):
        if not geom.x_start <= x <= geom.x_end:
            raise ConfigError(
                f"{name} = {x:g}: must lie on the line [{geom.x_start:g}, {geom.x_end:g}] m"
            )
    if x_end <= x_start:
        raise ConfigError(
            f"simulation.end_x = {x_end:g}: must lie beyond simulation.start_x = {x_start:g} m "
            "(the pantograph runs toward +x)"
        )
    if last and (x_start - last < geom.x_start or x_end - last < window[1] or x_start > window[0]):
        # every pantograph on the line at the start, each through the whole section
        raise ConfigError(
            f"train.pantograph_offsets = {offsets}: a train {last:g} m long does not fit the "
            f"run of the leading pantograph {x_start:g}..{x_end:g} m on the line "
            f"[{geom.x_start:g}, {geom.x_end:g}] m with the analysis section "
            f"{window[0]:g}..{window[1]:g} m: every pantograph must start on the line, the "
            f"leading one before the section, and the last one must pass it (offsets <= "
            f"{min(window[0] - geom.support_x[0], x_end - window[1]):g} m here, "
            "or a longer line / other simulation.start_x, end_x)"
        )
    if window[0] < x_start or window[1] > x_end:
        raise ConfigError(
            f"analysis.spans = {cfg.analysis.spans}: the section {window[0]:g}..{window[1]:g} m "
            f"is not inside the run {x_start:g}..{x_end:g} m (simulation.start_x / end_x)"
        )
    return x_start, x_end, window


def simulate(
    config: str | Path | ModelConfig,
    speed_kmh: float | None = None,
    solver: str | None = None,
    contact: str | None = None,
    progress=None,
) -> Result:
    """Run one pantograph along the line and return its Result.

    Parameters
    ----------
    config : preset name, TOML path or ModelConfig
    speed_kmh : float, optional — overrides simulation.speed_kmh [km/h]
    solver : 'direct-newmark', 'modal-rk4' or 'modal-newmark', optional — overrides
        simulation.solver
    contact : 'compatibility' or 'penalty', optional — overrides contact.law
    progress : callable(done, total), optional — called after every step

    Raises
    ------
    ConfigError — inputs that cannot give a meaningful run
    StaticsError — a line that cannot hold its design profile
    SimulationError — a numerical blow-up
    """
    cfg = resolve_run(config, speed_kmh, solver, contact)
    timings = {}
    t0 = time.perf_counter()
    cat = build_catenary(cfg)
    timings["build_statics_s"] = time.perf_counter() - t0
    geom = cat.geometry
    sim = cfg.simulation
    v = sim.speed_kmh * KMH
    x_start, x_end, window = run_extent(cfg)
    offsets = [float(d) for d in cfg.train.pantograph_offsets]
    _note_short_run_in(cfg, x_start, window, geom.support_x[0])
    pan_cfgs = pantograph_configs(cfg)
    pans = [lumped_pantograph(pc.pantograph, sim.speed_kmh) for pc in pan_cfgs]
    frictions = [friction_factor(pc) for pc in pan_cfgs]
    laws = [_contact_law(cfg, c) for c in frictions]
    train = len(pans) > 1
    t0 = time.perf_counter()
    try:
        if train:
            engine = make_train_solver(
                sim.solver,
                cfg,
                cat,
                pans,
                laws,
                offsets,
                speed=v,
                x_start=x_start,
                x_end=x_end,
                window=window,
            )
        else:
            engine = make_solver(
                sim.solver,
                cfg,
                cat,
                pans[0],
                laws[0],
                speed=v,
                x_start=x_start,
                x_end=x_end,
                window=window,
            )
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    timings["basis_s"] = time.perf_counter() - t0
    refusal = getattr(engine, "compiled_refusal", None)
    if refusal is not None:  # asked for (simulation.compiled = true) and not possible: say so
        warnings.warn(
            "simulation.compiled = true, but the time loop runs in Python (the same results "
            f"to round-off, slower): {refusal}",
            CompiledLoopUnavailable,
            stacklevel=2,
        )

    n_steps = int(np.ceil(engine.t_end / engine.dt - 1e-9))
    n_rec = n_steps + 1
    n_sup = len(geom.support_x)
    support_uplift = matvec(engine.structure.support_rows)
    t0 = time.perf_counter()
    if train:
        rec_t, rec_f, rec_y, rec_c, rec_u, rec_j, rec_i, k = record_train(
            engine, n_rec, n_sup, support_uplift, progress
        )
    else:
        rec_t, rec_f, rec_y, rec_c, rec_u, rec_j, rec_i, k = record(
            engine, n_rec, n_sup, support_uplift, progress
        )
    timings["dynamics_s"] = time.perf_counter() - t0
    if k >= 3 and rec_t[k - 1] - rec_t[k - 2] < (1.0 - 1e-6) * sim.time_step:
        # a run that is not a whole number of steps ends with a shorter one: the record
        # (filtered as a uniform series) stops at the last full step, less than dt earlier
        k -= 1
    rec_t, rec_f, rec_y, rec_c, rec_u = rec_t[:k], rec_f[:k], rec_y[:k], rec_c[:k], rec_u[:k]
    rec_j, rec_i = rec_j[:k], rec_i[:k]

    t0 = time.perf_counter()
    if train:  # per pantograph j: its own columns, positions offsets[j] behind
        heads = engine.heads
        per = [
            _post(
                cfg,
                rec_t,
                x_start - d + v * rec_t,
                rec_f[:, j],
                rec_c[:, j],
                rec_u,
                rec_j[:, j],
                rec_i[:, j],
                geom.support_x,
            )
            + (rec_y[:, heads[j] : heads[j] + pans[j].n],)
            for j, d in enumerate(offsets)
        ]
    else:
        position = x_start + v * rec_t
        per = [_post(cfg, rec_t, position, rec_f, rec_c, rec_u, rec_j, rec_i, geom.support_x)]
        per[0] += (rec_y,)
    timings["post_s"] = time.perf_counter() - t0
    c = frictions[0]
    # the sub-stepping solvers (modal-rk4, direct-explicit, direct-imex's messenger): their
    # sub-steps and stable step, under their own config names; None for the others
    kind = getattr(engine, "substep_kind", None)
    substeps = {
        f"{k}_{what}": (cast(getattr(engine, attr)) if k == kind else None)
        for k in ("rk4", "explicit", "imex")
        for what, attr, cast in (
            ("substeps", "substeps", int),
            ("stable_step_s", "stable_step", float),
        )
    }
    settings = {
        "solver": sim.solver,
        "contact_law": cfg.contact.law,
        "contact_formulation": cfg.contact.formulation
        if cfg.contact.law == "compatibility"
        else None,
        "friction_factor": c,
        # the time integrator and the parameters it actually used (HHT-alpha derives beta and
        # gamma from alpha; modal-rk4 has none of them)
        "integrator": getattr(engine, "integrator", "rk4"),
        "hht_alpha": float(engine.alpha) if getattr(engine, "hht", False) else None,
        "newmark_beta": float(engine.beta) if hasattr(engine, "beta") else None,
        "newmark_gamma": float(engine.gamma) if hasattr(engine, "gamma") else None,
        "time_step_s": sim.time_step,
        "speed_m_s": v,
        "x_start_m": float(x_start),
        "x_end_m": float(x_end),
        "analysis_window_m": [float(window[0]), float(window[1])],
        "n_dof": int(cat.n_dof),
        "n_free_dof": int(len(cat.free)),
        "basis_size": int(getattr(engine, "basis_size", engine.structure.n)),
        # modal solvers: whether the basis came from the on-disk cache (else computed here)
        "basis_from_cache": getattr(engine, "basis_from_cache", None),
        "time_loop": "compiled" if hasattr(engine, "run_recorded") else "python",
        # why the compiled loop was not used although asked for (None: used, or not asked)
        "time_loop_refusal": refusal,
        # modal-rk4 / direct-explicit / direct-imex: the sub-steps per time step it ran, and the
        # stable step they keep to (rk4_substeps, rk4_stable_step_s, explicit_substeps, ...)
        **substeps,
        "max_constraint_error_m": float(engine.max_constraint_error),
        "max_constraint_drift_m": float(getattr(engine, "max_constraint_drift", 0.0)),
        "pantodyn_version": __version__,
        "timings_s": timings,
    }
    if train:  # the leading pantograph's friction factor above; every one's here
        settings["pantograph_offsets_m"] = offsets
        settings["friction_factors"] = frictions
    lead = per[0]
    records = None
    if train:
        n_mass = max(p.n for p in pans)
        disp = np.full((len(pans), k, n_mass), np.nan)
        for j, row in enumerate(per):
            disp[j, :, : pans[j].n] = row[7]
        records = {
            name: np.stack([row[i] for row in per]) for i, name in enumerate(_RECORDS) if name
        }
        records["pantograph_displacement"] = disp
        records["head_displacement"] = disp[:, :, 0]
    return Result(
        time=rec_t,
        position=lead[0],
        contact_force=lead[1],
        contact_force_filtered=lead[4],
        contact_impulse=lead[5],
        contact_force_step_mean=lead[6],
        head_displacement=lead[7][:, 0],
        in_contact=lead[2],
        pantograph_displacement=lead[7],
        support_uplift=rec_u,
        support_x=geom.support_x,
        statistics=lead[3],
        config=cfg,
        solver_settings=settings,
        status="ok",
        message="",
        counters=dict(engine.counters),
        pantographs=tuple(PantographResult(d, row[3]) for d, row in zip(offsets, per, strict=True)),
        pantograph_records=records,
    )


#: the order of :func:`_post`'s arrays in a Result's ``pantograph_records``
_RECORDS = (
    "position",
    "contact_force",
    "in_contact",
    None,
    "contact_force_filtered",
    "contact_impulse",
    "contact_force_step_mean",
)


class ShortRunIn(Note):
    """A train's leading pantograph starts closer to the analysis section than one pantograph
    would (at the first support): its start-up transient is in its statistics. Measured on
    en50318-2002 at 300 km/h: starting one span later than the first support moves sigma by
    2.1 and the actual minimum by 16 tolerances of the accuracy criterion (docs/performance.md),
    so the statistics of a train whose leading pantograph starts late are not those of a
    pantograph in steady running. The command line shows it as one ``note:`` line."""


def _note_short_run_in(cfg: ModelConfig, x_start: float, window, first_support: float) -> None:
    """Say so (:class:`ShortRunIn`) when a train's default start leaves its leading pantograph
    less run-in before the section [m] than one pantograph starting at the first support."""
    last = float(cfg.train.pantograph_offsets[-1])
    if not last or cfg.simulation.start_x is not None:
        return  # one pantograph, or a start the user chose
    run_in, single = window[0] - x_start, window[0] - first_support
    if run_in < single - 1e-9:
        warnings.warn(
            f"train.pantograph_offsets = {list(cfg.train.pantograph_offsets)}: the leading "
            f"pantograph starts {run_in:g} m before the analysis section (one pantograph: "
            f"{single:g} m, at the first support), so its start-up is in its statistics; "
            f"a line {math.ceil(last / (window[1] - window[0]) * len(cfg.analysis.spans))} "
            "span(s) longer (line.spans) with the section moved as far (analysis.spans) "
            "gives it the full run-in",
            ShortRunIn,
            stacklevel=3,
        )


def _contact_law(cfg: ModelConfig, friction: float):
    """The config's contact law with a pantograph's vertical friction factor."""
    if cfg.contact.law == "compatibility":
        return CompatibilityContact(friction=friction, imposition=cfg.contact.formulation)
    return PenaltyContact(cfg.contact.stiffness, cfg.contact.damping, friction=friction)


def _post(cfg, rec_t, position, rec_f, rec_c, rec_u, rec_j, rec_i, support_x):
    """One pantograph's record to (position, force, in contact, statistics, filtered force,
    impulse per step, step mean force)."""
    dt = cfg.simulation.time_step
    k = len(rec_t)
    # the impulse of the impacts in the step ending at each sample, and the step's mean force
    # with them (the momentum the wire received in the step over dt; the first sample: F_0)
    rec_p = np.diff(rec_j, prepend=0.0)
    rec_m = (np.diff(rec_i, prepend=0.0) + rec_p) / dt
    if k:
        rec_m[0] = rec_f[0]
    an = cfg.analysis
    try:
        filtered = lowpass(rec_t, centred_step_means(rec_m), an.cutoff_hz, an.filter_order)
        stats = statistics_from_record(
            rec_t,
            position,
            rec_f,
            rec_c,
            rec_u,
            support_x,
            spans=an.spans,
            cutoff_hz=an.cutoff_hz,
            order=an.filter_order,
            loss_threshold=an.loss_threshold,
            step_mean=rec_m,
        )
    except ValueError as exc:  # a record the filter or the statistics cannot take
        raise SimulationError(f"post-processing the contact force: {exc}") from None
    return position, rec_f, rec_c, stats, filtered, rec_p, rec_m


__all__ = [
    "CompiledLoopUnavailable",
    "ShortRunIn",
    "SimulationError",
    "check_run",
    "resolve_run",
    "run_extent",
    "line_key",
    "prepare_basis",
    "simulate",
]
