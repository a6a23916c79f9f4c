"""The compiled modal-newmark time loop (solvers.compiled) is the Python loop, to round-off.

A run of the EN 50318 line cut to two spans (h = 1 m) at 300 km/h over the whole line, with
the preset's pantograph and damping: it loses and regains contact (16 times), droppers go
slack (up to 4), and steps are cut at nodes and events, so every branch of the loop runs. The
same run with strip friction, in both directions, exercises the head's share of the force in
the multiplier, the impact and the projection. Every recorded array must equal the Python
loop's (``simulation.compiled = false``) to round-off and every counter exactly. The same with
HHT-alpha's integrator at the preset's alpha = -0.05 (without and with opening friction) and
at -0.3 (near its most dissipative end, -1/3).
"""

from __future__ import annotations

import re
import sys
import types
import warnings

# numba is a dependency and these tests are the compiled loop's: without it they must fail,
# not skip (a missing numba would otherwise pass CI with every run on the Python loop)
import numba  # noqa: F401
import numpy as np
import pytest

import pantodyn
from pantodyn.simulation import simulate
from pantodyn.solvers.base import SimulationError, Solver
from pantodyn.solvers.compiled.solver import supported
from pantodyn.solvers.registry import CompiledLoopUnavailable, compiled_loop

# the pairwise tests shared with the other compiled-loop module, run here on this module's pair
from .compiled_loop_checks import (  # noqa: F401
    assert_agree_to_the_event_sensitivity,
    assert_constraint_measures_agree,
    assert_exercises_events_and_slack_droppers,
    assert_records_agree,
    assert_statistics_agree,
    hht,
    max_record_difference,
    run_pair,
    test_constraint_measures_agree,
    test_counters_are_identical,
    test_records_agree_to_round_off,
    test_statistics_agree,
    test_the_run_exercises_events_and_slack_droppers,
)

BASE = [
    "line.spans=2",
    "analysis.spans=[]",
    "mesh.element_length=1.0",
    # the numerics these cases (and their documented event sensitivities) were measured at:
    # the third session's defaults, Newmark gamma 0.55 at 0.25 ms
    "simulation.integrator=newmark",
    "simulation.time_step=2.5e-4",
    "simulation.speed_kmh=300",
    "simulation.solver='modal-newmark'",
    # the basis these cases were measured on (the defaults have since grown to 150 Hz with
    # contact corrections: see test_default_basis_agrees_to_the_event_sensitivity)
    "modal.basis='global'",
    "modal.max_freq=100",
    "modal.correction='droppers'",
]
FRICTION = {
    "none": [],
    "opening": ["friction.mu=0.3", "friction.transfer_coefficient=0.12"],
    "closing": [
        "friction.mu=0.3",
        "friction.transfer_coefficient=0.12",
        "friction.direction='closing'",
    ],
}

#: the cases of the pairwise tests: Newmark without and with friction, and HHT-alpha
CASES = {
    **FRICTION,
    "hht-alpha -0.05": hht(-0.05),
    "hht-alpha -0.3": hht(-0.3),
    "hht-alpha -0.05 opening": hht(-0.05) + FRICTION["opening"],
}


def _pair(extra):
    return run_pair(BASE, extra)


@pytest.fixture(scope="module", params=list(CASES))
def pair(request):
    return request.param, _pair(CASES[request.param])


def test_the_compiled_loop_ran(pair):
    _, (fast, slow) = pair
    assert fast.solver_settings["time_loop"] == "compiled"
    assert slow.solver_settings["time_loop"] == "python"


def test_progress_is_reported_to_the_end():
    calls = []
    cfg = pantodyn.load_config(
        "en50318-2002", BASE + ["analysis.spans=[1]", "simulation.end_x=60.0"]
    )
    r = simulate(cfg, progress=lambda done, total: calls.append((done, total)))
    assert r.solver_settings["time_loop"] == "compiled"
    assert calls and calls[-1][0] == calls[-1][1] == r.counters["steps"]
    assert [d for d, _ in calls] == sorted(d for d, _ in calls)


def _messages(extra):
    out = []
    for compiled in (True, False):
        cfg = pantodyn.load_config(
            "en50318-2002", BASE + extra + [f"simulation.compiled={str(compiled).lower()}"]
        )
        with pytest.raises(SimulationError) as info:
            simulate(cfg)
        out.append(str(info.value))
    return out


def test_a_runaway_reports_the_same_error():
    # an uplift of 10 MN pushes the wire, and the head with it, 10 m up within 5 ms
    fast, slow = _messages(["pantograph.static_uplift_force=1e7"])
    assert fast.startswith("runaway at t = ")
    assert fast == slow


def test_a_non_finite_state_reports_the_same_error(monkeypatch):
    original = Solver.initial_state

    def poisoned(self):
        state = original(self)
        state.sd[0] = np.nan
        return state

    monkeypatch.setattr(Solver, "initial_state", poisoned)
    fast, slow = _messages([])
    assert fast == "numerical blow-up at t = 0.0003 s: non-finite solution"
    assert fast == slow


@pytest.mark.parametrize(
    "extra, refusal",
    [
        (["simulation.compiled=false"], None),
        (["contact.formulation='elimination'"], "contact.formulation = 'elimination'"),
        (["contact.law='penalty'"], "contact.law = 'penalty'"),
        (["simulation.solver='modal-rk4'"], "simulation.solver = 'modal-rk4'"),
    ],
)
def test_unsupported_cases_fall_back_to_the_python_loop(extra, refusal):
    """The Python loop where the compiled one cannot run; a case that asked for the compiled
    loop (simulation.compiled = true, the default) is told so, once, by a warning naming why
    (and the result records it); one that asked for the Python loop is not."""
    cfg = pantodyn.load_config(
        "en50318-2002", BASE + extra + ["analysis.spans=[1]", "simulation.end_x=56.0"]
    )
    if refusal is None:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            result = simulate(cfg)
    else:
        with pytest.warns(CompiledLoopUnavailable, match=re.escape(refusal)) as caught:
            result = simulate(cfg)
        assert len(caught) == 1
    assert result.solver_settings["time_loop"] == "python"
    recorded = result.solver_settings["time_loop_refusal"]
    assert recorded is None if refusal is None else refusal in recorded


def test_a_missing_numba_is_said_once_and_runs_the_python_loop(monkeypatch):
    """The compiled loop's module that cannot be imported (numba missing): the run goes on in
    Python and the warning says why."""
    monkeypatch.setitem(sys.modules, "pantodyn.solvers.compiled.solver", None)
    cfg = pantodyn.load_config(
        "en50318-2002", BASE + ["analysis.spans=[1]", "simulation.end_x=56.0"]
    )
    with pytest.warns(CompiledLoopUnavailable, match="cannot be imported") as caught:
        result = simulate(cfg)
    assert len(caught) == 1 and result.solver_settings["time_loop"] == "python"


def test_another_integrator_or_a_non_diagonal_basis_falls_back():
    cfg = pantodyn.load_config("en50318-2002", BASE)
    law = types.SimpleNamespace()
    other = types.SimpleNamespace(
        simulation=types.SimpleNamespace(compiled=True, integrator="hht"), contact=cfg.contact
    )
    assert not compiled_loop(other, None, law)
    eye = np.eye(3)
    coupled = eye.copy()
    coupled[0, 1] = coupled[1, 0] = 1e-3
    from pantodyn.contact import CompatibilityContact

    law = CompatibilityContact(imposition="lagrange")
    eliminated = CompatibilityContact(imposition="elimination")
    st = types.SimpleNamespace(kind="modal", M=eye, C=eye, K=eye)
    assert supported(st, law)
    assert not supported(st, eliminated)
    assert not supported(types.SimpleNamespace(kind="modal", M=eye, C=coupled, K=eye), law)
    assert not supported(types.SimpleNamespace(kind="fe", M=eye, C=eye, K=eye), law)


def test_default_basis_agrees_to_the_event_sensitivity():
    """The default basis (150 Hz + dropper and contact corrections) on the knuckle-leading case:
    here the other summation order flips one slack-dropper iteration (a dropper elongation
    within round-off of zero: measured 5497 against 5496 iterations), and the records then
    differ by 1.1e-8 of their scale, not by round-off alone. The step's algorithm is the same
    (every other counter, the contact events, agree); 1e-6 is the level of a wrong term
    (COMPILED_LOOP_RTOL's note), so the records must stay well below it.

    How far round-off moves this case depends on the host: on the fifteenth session's (AMD
    EPYC, AVX2) no iteration flips, the records differ by 1.7e-7 of their scale (a chattering
    step at t = 1.1755 s, 2e-3 N apart, then the force's growth to 754 kN at the run's end:
    0.13 N apart there), and the Python loop against itself with the static uplift force
    changed by 1e-15 (relative) differs by 1.4e-7: the case's own sensitivity, with the code
    this test was written for as with the session's. So, as for HHT's short piece
    (test_fastdirect), the records must agree within ten times what that perturbed Python
    run differs by (or within the 1e-7 the test had before, where that is larger), and stay
    below the wrong term's 1e-6; the counters but the dropper iterations, and the contact
    flags, exactly."""
    extra = [
        "modal.basis='global'",
        "modal.max_freq=150",
        "modal.correction='droppers+contact'",
        *FRICTION["closing"],
    ]
    fast, slow = (
        simulate(
            pantodyn.load_config(
                "en50318-2002", BASE + extra + [f"simulation.compiled={str(c).lower()}"]
            )
        )
        for c in (True, False)
    )
    cfg = pantodyn.load_config("en50318-2002", BASE + extra + ["simulation.compiled=false"])
    cfg.pantograph.static_uplift_force *= 1.0 + 1e-15
    sensitivity = max_record_difference(simulate(cfg), slow)
    assert_agree_to_the_event_sensitivity(
        "closing", fast, slow, rtol=min(1e-6, max(1e-7, 10.0 * sensitivity))
    )
