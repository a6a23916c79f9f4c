r"""``direct-imex``: the messenger's stable step, sub-cycling, the constraint, and agreement
with ``direct-newmark``.

- **Stable step** (dense eigen-solve): the explicit messenger's stable step, by Lanczos on its
  lumped system with the contact wire held, equals the smallest central-difference bound
  (2/omega)(sqrt(1 + xi^2) - xi) over every mode of the same system solved densely.
- **Sub-cycling** (the same run twice): forcing the messenger into several sub-steps per time
  step changes only its time discretisation, by far less than the criterion; a count whose
  sub-step exceeds the stable step is refused in one line, "auto" sub-cycles a time step
  beyond it; a sub-step forced past the check blows up and says so.
- **The constraint**: in contact, the head is on the wire (read independently from the loop's
  own state) at every record step, to round-off.
- **Against ``direct-newmark``** on a short line: the two are the same FE model with the
  messenger's mass lumped and its time integration explicit, so their difference is what that
  lumping and explicit step change (measured on the reference cases, docs/imex.md).
"""

from __future__ import annotations

import numpy as np
import pytest

import pantodyn
from pantodyn.accuracy import criterion_errors
from pantodyn.config import ConfigError
from pantodyn.fem.lumping import lumped_mass
from pantodyn.fem.model import build_catenary
from pantodyn.simulation import SimulationError, run_extent, simulate
from pantodyn.solvers.structure import fe_structure

SHORT = ["line.spans=3", "analysis.spans=[2]", "simulation.speed_kmh=300"]


@pytest.fixture(scope="module")
def short_runs():
    cfg = pantodyn.load_config("en50318-2002", SHORT)
    out = {"newmark": simulate(cfg, solver="direct-newmark")}
    for n in (1, 4):
        c = pantodyn.load_config("en50318-2002", SHORT + [f"simulation.imex_substeps={n}"])
        out[n] = simulate(c, solver="direct-imex")
    return out


def test_messenger_stable_step_against_a_dense_eigensolve(short_runs):
    """The solver's stable step (Lanczos to 1e-4 on the top mode) against every mode of the
    messenger's lumped system (contact wire held, droppers taut, C = alpha M_l + beta K_mm from
    the config), solved densely."""
    from pantodyn.solvers.imex.solver import partition

    cfg = pantodyn.load_config("en50318-2002", SHORT)
    cat = build_catenary(cfg)
    _, im = partition(fe_structure(cat, cfg.damping))
    m = lumped_mass(cat.M)[cat.free][im]
    K = cat.K[cat.free][:, cat.free][im][:, im].toarray()
    d = 1.0 / np.sqrt(m)
    w = np.sqrt(np.clip(np.linalg.eigvalsh(d[:, None] * K * d[None, :]), 0.0, None))
    w = w[w > 0.0]
    alpha, beta = cfg.damping.alpha, cfg.damping.beta
    xi = (alpha + beta * w * w) / (2.0 * w)
    exact = np.min(2.0 / w * (np.sqrt(1.0 + xi * xi) - xi))
    got = short_runs[1].solver_settings["imex_stable_step_s"]
    # Lanczos' Ritz value is within its 1e-4 tolerance of omega_max (a lower bound: the step
    # errs long by at most that, which "auto"'s 0.9 covers); every other mode's bound is longer
    assert got == pytest.approx(exact, rel=2e-4)
    assert 2.0e-4 < got < 2.5e-4  # the prototype's 0.2246 ms on this mesh (docs/imex.md)


def test_agrees_with_direct_newmark_on_a_short_line(short_runs):
    imex, newmark = short_runs[1], short_runs["newmark"]
    errors = criterion_errors(imex.statistics, newmark.statistics)
    loss = errors.pop("loss_pct")
    # the force statistics and the uplift: lumping the messenger alone moved them by < 0.1 of
    # a tolerance on the three reference cases (docs/explicit.md, "Which wire's mass
    # matters"; the prototype of this solver: <= 0.09), so half a tolerance is a bound with
    # room, and still fails a coupling error (a dropper's messenger end dropped moves the mean
    # force by several tolerances); measured here: <= 0.05 (the actual minimum)
    assert max(errors.values()) <= 0.5, errors
    # the loss of contact counts unfiltered zero-force samples, which the messenger's lumping
    # moves more (0.76 tolerance on en50318-2002 300 km/h, 0.08 point): within the criterion;
    # measured here: 0.61 (4.12 against 4.06 %, two samples of the section)
    assert loss <= 1.0, loss
    s = imex.solver_settings
    assert s["solver"] == "direct-imex" and s["time_loop"] == "compiled"
    assert s["imex_substeps"] == 1  # 0.2 ms within 0.9 of the 0.2246 ms stable step
    assert newmark.solver_settings["imex_substeps"] is None


def test_newmark_integrator_agrees_with_direct_newmark():
    """Newmark's integrator (gamma 0.55) instead of HHT-alpha: its branches of the shared
    steps, with the messenger's load unweighted by alpha; the same bounds as above."""
    newmark = SHORT + ["simulation.integrator=newmark"]
    imex = simulate(pantodyn.load_config("en50318-2002", newmark), solver="direct-imex")
    reference = simulate(pantodyn.load_config("en50318-2002", newmark), solver="direct-newmark")
    assert imex.solver_settings["integrator"] == "newmark"
    errors = criterion_errors(imex.statistics, reference.statistics)
    loss = errors.pop("loss_pct")
    assert max(errors.values()) <= 0.5, errors  # measured: <= 0.17 (the actual minimum)
    # measured: 0.91, three of the section's 3300 samples (one sample is 0.3 tolerance)
    assert loss <= 1.0, loss


def test_subcycling_agrees_with_the_single_step(short_runs):
    one, four = short_runs[1], short_runs[4]
    assert four.solver_settings["imex_substeps"] == 4
    errors = criterion_errors(four.statistics, one.statistics)
    # the same run but the messenger's explicit Newmark step (second order) at 0.05 instead of
    # 0.2 ms and the contact wire extrapolated inside the step: the messenger's time error at
    # 0.2 ms is ~(omega tau)^2 / 24 in phase, < 1e-3 up to 100 Hz, far below the criterion's
    # 1 % of a force statistic; a tenth of a tolerance bounds it and fails a sub-cycle that
    # loses or doubles the messenger's load (a 25 % error in the dropper forces); measured:
    # <= 0.008 (the uplift)
    assert max(errors.values()) <= 0.1, errors


def test_too_few_substeps_are_refused():
    # one messenger sub-step of 0.3 ms: beyond its 0.2246 ms stable step
    cfg = pantodyn.load_config(
        "en50318-2002", SHORT + ["simulation.imex_substeps=1", "simulation.time_step=3e-4"]
    )
    with pytest.raises(ConfigError, match=r"simulation.imex_substeps = 1: .* allowed: at least 2"):
        simulate(cfg, solver="direct-imex", speed_kmh=200.0)


def test_auto_subcycles_a_step_beyond_the_stable_step():
    cfg = pantodyn.load_config("en50318-2002", SHORT + ["simulation.time_step=3e-4"])
    r = simulate(cfg, solver="direct-imex", speed_kmh=200.0)
    s = r.solver_settings
    assert s["imex_substeps"] == 2  # 0.3 ms over 0.9 x 0.2246 ms: two sub-steps of 0.15 ms
    assert s["time_step_s"] / s["imex_substeps"] <= 0.9 * s["imex_stable_step_s"]
    assert 100.0 < r.statistics["mean"] < 140.0


def test_instability_is_reported(monkeypatch):
    """A messenger sub-step beyond the stable step (forced past the check) stops the run with
    the blow-up message instead of returning numbers."""
    from pantodyn.solvers.imex import solver

    monkeypatch.setattr(solver, "SAFETY", 1.6)  # one sub-step of 0.3 ms: 1.34x the stable step
    cfg = pantodyn.load_config("en50318-2002", SHORT + ["simulation.time_step=3e-4"])
    with pytest.raises(SimulationError, match="numerical blow-up|runaway"):
        simulate(cfg, solver="direct-imex", speed_kmh=200.0)


def test_head_on_the_wire_in_contact(monkeypatch):
    """At every record step in contact the head is on the contact wire (and below it in
    flight), the wire read from the loop's state (the contact wire's and the messenger's DOFs
    put back in the line's order, plus the static shape) by pantodyn.fem.modes.wire_field,
    independently of the loop's Hermite readers."""
    from pantodyn.fem.modes import wire_field
    from pantodyn.solvers.compiled import solver as compiled_solver
    from pantodyn.solvers.compiled.layout import _CHATTER
    from pantodyn.solvers.imex.solver import partition

    cfg = pantodyn.load_config(
        "en50318-2002", ["line.spans=2", "analysis.spans=[]", "mesh.element_length=1.0"]
    )
    cat = build_catenary(cfg)
    ic, im = partition(fe_structure(cat, cfg.damping))
    free = np.asarray(cat.free)
    x0, _, _ = run_extent(cfg)
    v = cfg.simulation.speed_kmh / 3.6
    seen = {"contact": 0, "free": 0}
    real = compiled_solver.run_chunk

    def checked(st, k0, k1, *rest):
        last = k0 - 1
        counters = rest[2][0]  # run_chunk(st, k0, k1, n_steps, M, W, ...): W[0]
        for k in range(k0, k1):  # one record step at a time, then look
            chatter = counters[_CHATTER]
            st, last = real(st, k, k + 1, *rest)
            if last < k:
                break
            u = cat.static.u.copy()
            u[free[ic]] += st[3]
            u[free[im]] += st[10]
            z, _, _ = wire_field(cat.mesh, u, "contact_wire", x0 + v * st[0])
            if st[2]:
                seen["contact"] += 1
                assert abs(st[6][0] - z) < 1e-12, (k, st[6][0], z)  # heights ~0.1 m
            elif counters[_CHATTER] == chatter:
                # in flight below the wire, except in a step whose event budget was spent
                # (the solver's max_events_per_step: its last piece is taken whatever happens)
                seen["free"] += 1
                assert st[6][0] - z < 1e-12, (k, st[6][0], z)
        return st, last

    monkeypatch.setattr(compiled_solver, "run_chunk", checked)
    r = simulate(cfg, solver="direct-imex")
    assert seen["contact"] >= 100 and seen["free"] >= 10
    # the solver's own account, at every record step in contact: round-off
    assert r.solver_settings["max_constraint_error_m"] < 1e-12


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        (["contact.law=penalty"], "contact.law = 'penalty'"),
        (["contact.formulation=elimination"], "contact.formulation = 'elimination'"),
        (["train.pantograph_offsets=[0.0, 50.0]"], "train.pantograph_offsets"),
        (["damping.kind=modal", "damping.ratio=0.01"], "damping.kind = 'modal'"),
    ],
)
@pytest.mark.filterwarnings("ignore::pantodyn.simulation.ShortRunIn")  # a short line: said
def test_unsupported_cases_are_refused_in_one_line(overrides, field):
    cfg = pantodyn.load_config("en50318-2002", ["line.spans=5", "analysis.spans=[3]", *overrides])
    with pytest.raises(ConfigError) as info:
        simulate(cfg, solver="direct-imex")
    message = str(info.value)
    assert message.startswith(field) and "direct-imex" in message and "\n" not in message
