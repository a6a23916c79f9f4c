r"""``direct-explicit``: the lumped mass, the stable step, convergence, momentum, the contact.

- **Lumping** (closed form): one Hermite element lumps to rho A h / 2 per end and, with HRZ,
  rho A h^3 / 78 per slope; on the EN 50318 line the lumped translational mass equals the
  consistent matrix's total (the line's mass) to round-off.
- **Frequencies** (convergence rate): the lumped pinned wire's frequencies tend to the tensioned
  beam's closed form with order 2 in h (a lumped mass is second order; the consistent one's
  error is (kh)^4 and smaller).
- **Stable step** (closed form): for one damped oscillator the bound (2/omega)(sqrt(1 + xi^2)
  - xi) is the exact limit of central differences with the half-step velocity; a run set up
  above the line's stable step blows up and says so; a count of sub-steps too small is refused.
- **Momentum** (conservation law): the pantograph's momentum balance over the section (as in
  test_dynamics_momentum) closes, and the gap falls with the record step.
- **Against the implicit reference**: on a short line the two solvers' 20 Hz statistics agree
  within the project's criterion (both discretise the same line: the difference is the two
  discretisation errors, each within it on the presets, docs/explicit.md).
"""

from __future__ import annotations

import numpy as np
import pytest

import pantodyn
from pantodyn.accuracy import criterion_errors
from pantodyn.config import ConfigError
from pantodyn.fem.assembly import assemble_wires
from pantodyn.fem.lumping import HRZ_SLOPE_FACTOR, lumped_mass
from pantodyn.fem.model import build_catenary
from pantodyn.simulation import SimulationError, simulate
from pantodyn.solvers.explicit import stable_step
from tolerances import EPS

from .closed_forms import wavenumber
from .single_wire import pinned_wire
from .test_dynamics_momentum import balance_gap

SHORT = ["line.spans=3", "analysis.spans=[2]", "simulation.speed_kmh=300"]


def test_one_element_lumps_to_its_closed_form():
    wire = pinned_wire(1.0, 1, 20000.0, 1.35, 195.0)
    h, rho = 1.0, 1.35
    # the full (unreduced) element: the wire's 4 DOFs in the two-wire node layout
    _, M, _ = assemble_wires(wire.mesh, wire.wire, wire.wire)
    m = lumped_mass(M)
    cw = [2, 3, 6, 7]  # contact wire: w, slope at node 0; w, slope at node 1
    expected = [rho * h / 2, rho * h**3 / 78, rho * h / 2, rho * h**3 / 78]
    np.testing.assert_allclose(m[cw], expected, rtol=10 * EPS)
    assert HRZ_SLOPE_FACTOR == pytest.approx(420 / 312)


def test_line_keeps_its_mass():
    cfg = pantodyn.load_config("en50318-2002", ["line.spans=3"])
    cat = build_catenary(cfg)
    m = lumped_mass(cat.M)
    dof = np.arange(cat.n_dof)
    trans = (dof % 4) % 2 == 0
    total = cat.M[trans][:, trans].sum()
    # the consistent translational block sums to the line's mass; row sums keep it exactly
    assert m[trans].sum() == pytest.approx(total, rel=1e3 * EPS)
    assert np.all(m > 0.0)


def test_lumped_frequencies_converge_with_order_two():
    length, tension, rho, ei = 55.0, 20000.0, 1.35, 195.0
    modes = np.arange(1, 6)
    k = wavenumber(modes, length)
    exact = k * np.sqrt((tension + ei * k**2) / rho) / (2 * np.pi)
    errors = []
    sizes = (40, 80, 160)
    for n in sizes:
        wire = pinned_wire(length, n, tension, rho, ei)
        _, M, _ = assemble_wires(wire.mesh, wire.wire, wire.wire)
        m = lumped_mass(M)[wire.free]
        d = 1.0 / np.sqrt(m)
        A = (d[:, None] * wire.K.toarray()) * d[None, :]
        f = np.sqrt(np.sort(np.linalg.eigvalsh(A))[: len(modes)]) / (2 * np.pi)
        errors.append(np.max(np.abs(f / exact - 1.0)))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    # second order in h (a halving divides the error by ~4), from the coarsest mesh on
    assert np.all(np.abs(rates - 2.0) < 0.1), (errors, rates)


@pytest.mark.parametrize("xi", [0.0, 0.3, 2.0])
def test_stable_step_of_one_oscillator(xi):
    """The half-step-velocity central difference on m x'' + c x' + k x = 0 is stable exactly
    up to h = (2/w)(sqrt(1 + xi^2) - xi): its amplification matrix's spectral radius crosses 1
    there."""
    import scipy.sparse as sp

    m, k = 2.0, 800.0
    w = np.sqrt(k / m)
    c = 2 * xi * w * m
    h_crit, omega = stable_step(np.array([m]), sp.csr_matrix([[k]]), np.array([c]), 0.0)
    assert omega == pytest.approx(w, rel=1e-12)

    def radius(h):
        # (x_{n+1}, v_{n+1/2}) from (x_n, v_{n-1/2})
        a = np.array([[1 - h * h * k / m, h * (1 - h * c / m)], [-h * k / m, 1 - h * c / m]])
        return np.max(np.abs(np.linalg.eigvals(a)))

    assert radius(0.999 * h_crit) <= 1.0 + 1e-12
    assert radius(1.001 * h_crit) > 1.0


def test_too_few_substeps_are_refused():
    # the line's stable step is ~0.2 ms: one sub-step of 0.3 ms would be unstable
    cfg = pantodyn.load_config(
        "en50318-2002",
        SHORT + ["simulation.explicit_substeps=1", "simulation.time_step=3e-4"],
    )
    with pytest.raises(ConfigError, match="simulation.explicit_substeps = 1"):
        simulate(cfg, solver="direct-explicit", speed_kmh=200.0)


def test_instability_is_reported(monkeypatch):
    """A run whose sub-step exceeds the stable step (forced past the check) stops with the
    blow-up message instead of returning numbers."""
    from pantodyn.solvers import explicit

    monkeypatch.setattr(explicit, "SAFETY", 1.6)  # one sub-step of 0.3 ms: 1.5x the stable step
    cfg = pantodyn.load_config("en50318-2002", SHORT + ["simulation.time_step=3e-4"])
    with pytest.raises(SimulationError, match="numerical blow-up|runaway"):
        simulate(cfg, solver="direct-explicit", speed_kmh=200.0)


@pytest.fixture(scope="module")
def momentum_runs():
    out = {}
    for dt in (2.5e-4, 1.25e-4, 6.25e-5):
        cfg = pantodyn.load_config(
            "en50318-2002",
            SHORT + [f"simulation.time_step={dt}", "mesh.element_length=0.5"],
        )
        out[dt] = simulate(cfg, solver="direct-explicit")
    return out


def test_momentum_balance_closes(momentum_runs):
    gaps = [balance_gap(r) for r in momentum_runs.values()]
    for r in momentum_runs.values():
        assert r.counters["contact_losses"] >= 10  # the section has separations and impacts
    # the balance's gap (end velocities by central differences, the body spring's integral
    # by the trapezoidal rule: second-order terms) falls with the record step
    for a, b in zip(gaps[:-1], gaps[1:], strict=True):
        assert abs(b) <= 0.6 * abs(a), gaps
    assert abs(gaps[-1]) < 0.05  # [N] against a mean of ~118 N


def test_agrees_with_the_implicit_reference_on_a_short_line():
    cfg = pantodyn.load_config("en50318-2002", SHORT)
    explicit = simulate(cfg, solver="direct-explicit")
    implicit = simulate(cfg, solver="direct-newmark")
    errors = criterion_errors(explicit.statistics, implicit.statistics)
    # both within the criterion of the converged solution on the presets (docs/explicit.md):
    # their difference within twice it
    assert max(errors.values()) <= 2.0, errors
    s = explicit.solver_settings
    assert s["explicit_substeps"] >= 1 and s["time_loop"] == "compiled"
    assert s["explicit_stable_step_s"] * s["explicit_substeps"] >= s["time_step_s"] * 0.9


@pytest.mark.filterwarnings("ignore::pantodyn.simulation.ShortRunIn")  # a short line: said
def test_a_train_runs_compiled():
    cfg = pantodyn.load_config(
        "en50318-2002",
        ["line.spans=5", "analysis.spans=[3]", "train.pantograph_offsets=[0.0, 50.0]"],
    )
    r = simulate(cfg, solver="direct-explicit")
    assert len(r.pantographs) == 2
    for p in r.pantographs:
        assert 100.0 < p.statistics["mean"] < 140.0
    assert r.solver_settings["time_loop"] == "compiled"


def _line_operator():
    cfg = pantodyn.load_config("en50318-2002", ["line.spans=2", "mesh.element_length=0.5"])
    cat = build_catenary(cfg)
    f = cat.free
    return lumped_mass(cat.M)[f], cat.K[f][:, f], np.zeros(len(f)), cfg.damping.beta


def test_stable_step_of_a_line_by_lanczos_against_dense():
    m, K, c, beta = _line_operator()
    h, w = stable_step(m, K, c, beta)
    d = 1.0 / np.sqrt(m)
    exact = np.sqrt(np.linalg.eigvalsh(d[:, None] * K.toarray() * d[None, :])[-1])
    # Lanczos to 1e-4: a lower bound on omega_max within far less than the 0.9 safety factor
    assert w == pytest.approx(exact, rel=1e-4) and w <= exact * (1 + 1e-12)


def test_stable_step_falls_back_to_gershgorin(monkeypatch):
    import scipy.sparse.linalg as spla

    from pantodyn.solvers import explicit

    m, K, c, beta = _line_operator()
    h_lanczos, w_lanczos = stable_step(m, K, c, beta)

    def no_convergence(*args, **kwargs):
        raise spla.ArpackNoConvergence("no convergence", np.zeros(0), np.zeros((0, 0)))

    monkeypatch.setattr(explicit.sla, "eigsh", no_convergence)
    h, w = stable_step(m, K, c, beta)
    # Gershgorin's bound is an upper bound on omega_max: a shorter, still stable step
    assert w >= w_lanczos and h <= h_lanczos


def test_head_on_the_wire_in_contact_and_below_it_in_flight(monkeypatch):
    """The forward-increment multiplier holds the head exactly on the wire at every sub-step
    end in contact and never lets it above the wire: checked at every record step from the
    loop's own state, the wire read independently (static + dynamic field, Hermite functions
    of pantodyn.fem.modes.wire_field)."""
    from pantodyn.fem.modes import wire_field
    from pantodyn.solvers import explicit

    cfg = pantodyn.load_config(
        "en50318-2002", ["line.spans=2", "analysis.spans=[]", "mesh.element_length=1.0"]
    )
    cat = build_catenary(cfg)
    seen = {"contact": 0, "free": 0}
    real = explicit.run_chunk
    state_holder = {}

    def checked(state, k0, k1, *rest):
        last = k0 - 1
        for k in range(k0, k1):  # one record step at a time, then look
            last = real(state, k, k + 1, *rest)
            X, _, y, _, lam, _, tk, _, contact = state
            n = cat.mesh.n_nodes
            # the static field plus the dynamic one, back in the node-by-node DOF order
            u = cat.static.u + X[explicit.kind_major(n)]
            x = state_holder["x0"] + state_holder["v"] * tk[0]
            z, _, _ = wire_field(cat.mesh, u, "contact_wire", x)
            assert lam[0] >= 0.0
            if contact[0]:
                seen["contact"] += 1
                assert abs(y[0] - z) < 1e-12, (k, y[0], z)  # heights ~0.1 m: round-off
            else:
                seen["free"] += 1
                assert y[0] - z < 0.0, (k, y[0], z)  # below the wire: free flight
        return last

    monkeypatch.setattr(explicit, "run_chunk", checked)
    sim = cfg.simulation
    from pantodyn.simulation import run_extent

    x0, _, _ = run_extent(cfg)
    state_holder.update(x0=x0, v=sim.speed_kmh / 3.6)
    r = simulate(cfg, solver="direct-explicit")
    assert r.counters["contact_losses"] >= 1 and seen["free"] >= 1 and seen["contact"] >= 100
    # the solver's own account of it, over every sub-step: round-off too
    assert 0.0 < r.solver_settings["max_constraint_error_m"] < 1e-12


PENALTY_SHORT = SHORT + ["contact.law=penalty", "simulation.start_x=50", "simulation.end_x=115"]


def test_penalty_agrees_with_the_implicit_penalty_run():
    """The penalty law, stepped explicitly, against direct-newmark's (the Python loop: the
    penalty law has no compiled Newmark loop) on the same short stretch: both discretise the
    same line and law, so their statistics differ by the two discretisations' errors."""
    cfg = pantodyn.load_config("en50318-2002", PENALTY_SHORT)
    explicit = simulate(cfg, solver="direct-explicit")
    python_loop = pantodyn.load_config(
        "en50318-2002", PENALTY_SHORT + ["simulation.compiled=false"]
    )
    implicit = simulate(python_loop, solver="direct-newmark")
    errors = criterion_errors(explicit.statistics, implicit.statistics)
    assert max(errors.values()) <= 2.0, errors


def test_a_stiff_penalty_spring_shortens_the_step():
    """k_p enters the stable step (omega_max^2 <= the line's + k_p times the largest point
    mobility): a spring 1e4 times the preset's needs more sub-steps, and the run stays finite."""
    soft = pantodyn.load_config("en50318-2002", PENALTY_SHORT)
    stiff = pantodyn.load_config("en50318-2002", PENALTY_SHORT + ["contact.stiffness=5e8"])
    a = simulate(soft, solver="direct-explicit").solver_settings
    r = simulate(stiff, solver="direct-explicit")
    b = r.solver_settings
    assert b["explicit_stable_step_s"] < a["explicit_stable_step_s"]
    assert b["explicit_substeps"] > a["explicit_substeps"]
    assert np.isfinite(r.statistics["mean"])


@pytest.mark.filterwarnings("ignore::pantodyn.simulation.ShortRunIn")  # a short line: said
def test_a_train_agrees_with_the_implicit_train():
    """Two pantographs 50 m apart on 5 spans against direct-newmark's train solver (its Python
    loop, ~16 s). Measured (tolerances of the criterion, leading / trailing): mean 0.14 / 0.12,
    sigma 0.32 / 0.17, Fm+3sigma 0.23 / 0.15, Fm-3sigma 0.23 / 0.15, max 0.30 / 0.20, uplift
    0.15 / 0.04; the actual minimum 0.05 / 3.41 and the loss of contact 1.82 / 3.33 (0.18 /
    0.33 point): the lumped line's known difference in the unfiltered force (docs/explicit.md),
    so those two are held to what the single-pantograph cases show (min within 5 tolerances,
    loss of contact within 0.5 point) and the rest to the criterion."""
    cfg = pantodyn.load_config(
        "en50318-2002",
        ["line.spans=5", "analysis.spans=[3]", "train.pantograph_offsets=[0.0, 50.0]"],
    )
    a = simulate(cfg, solver="direct-explicit")
    python_loop = pantodyn.load_config(
        "en50318-2002",
        ["line.spans=5", "analysis.spans=[3]", "train.pantograph_offsets=[0.0, 50.0]"]
        + ["simulation.compiled=false"],  # the Newmark train runs in Python: asked, not noted
    )
    b = simulate(python_loop, solver="direct-newmark")
    for pa, pb in zip(a.pantographs, b.pantographs, strict=True):
        errors = criterion_errors(pa.statistics, pb.statistics)
        loss, low = errors.pop("loss_pct"), errors.pop("min")
        assert max(errors.values()) <= 1.0, errors
        assert low <= 5.0 and loss <= 5.0, (low, loss)
