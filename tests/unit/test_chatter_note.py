"""The note a run gives when its contact chattered (solvers/record.py: note_chatter).

A chattering step is one with more contact losses and regains than a step locates; it is
accepted unresolved and counted (``counters["chatter_steps"]``). The thresholds separate what
was measured: the verification suite's runs have at most 2 such steps (at most 0.13 % of their
steps), the en50318-2002 line at 350 km/h on h = 0.03125 m has 1026 of 117 811 (0.87 %), with
a mean force of 181 N against 118.6 N on every coarser mesh (docs/validation.md).
"""

from __future__ import annotations

import warnings

import pytest

from pantodyn.solvers.record import ContactChatter, note_chatter


def test_the_chattering_run_measured_at_350_kmh_gets_the_note():
    with pytest.warns(ContactChatter, match="the contact chattered in 1026 of 117811 steps"):
        note_chatter({"chatter_steps": 1026, "steps": 117811})


@pytest.mark.parametrize(
    ("chatter", "steps"),
    [(0, 21237), (1, 804), (2, 5280), (9, 100), (50, 100_000)],
    ids=["none", "suite-coarse", "suite-most", "few-steps", "small-share"],
)
def test_a_few_unresolved_steps_get_no_note(chatter, steps):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        note_chatter({"chatter_steps": chatter, "steps": steps})


@pytest.mark.slow
def test_a_run_that_chatters_says_so():
    """End to end (about a minute): a 3-span en50318-2002 line at 350 km/h on h = 0.03125 m,
    dt 0.03125 ms (10 steps per element, the compatibility contact's floor) chatters as the
    full line did (measured: 375 of 45 399 steps, 6712 contact losses, a mean force of 184.5 N
    where the pantograph's momentum balance gives ~118 N), and the run gives the note."""
    import pantodyn
    from pantodyn.simulation import simulate

    cfg = pantodyn.load_config(
        "en50318-2002",
        [
            "line.spans=3",
            "analysis.spans=[2]",
            "mesh.element_length=0.03125",
            "simulation.time_step=3.125e-5",
            "simulation.solver=direct-newmark",
        ],
    )
    with pytest.warns(ContactChatter, match="the contact chattered in"):
        r = simulate(cfg, speed_kmh=350.0)
    assert r.counters["chatter_steps"] >= 0.001 * r.counters["steps"]
    assert r.statistics["mean"] > 150.0  # not a physical run: the note is right to say so
