"""Strip friction felt through the frame: an exact equivalence, and friction off is no friction.

With strip friction the head feels ``-(1 - c) F_c`` while the wire feels ``+F_c`` (seed Eq. 7
with Eqs. 17/20, ``c = +-mu A/M``). For a one-mass pantograph the head's equation divided by
``1 - c`` is that of a frictionless head with mass, damping, stiffness and uplift all divided by
``1 - c``, and the wire's equations are unchanged: the two runs must give the same contact
force to round-off, on every solver and contact-law path. This checks that F_c is solved
consistently within the constraint (a force lagged by one step would not be equivalent), and
that the impact at a regain and the constraint projection use the head's share.
"""

from __future__ import annotations

import numpy as np
import pytest

import pantodyn
from pantodyn.config.loader import ConfigError
from pantodyn.contact.compatibility import impact_impulse
from pantodyn.simulation import simulate
from tolerances import FRICTION_EQUIVALENCE_RTOL

# EN 50318 line cut to 2 spans, coarse mesh, 150 km/h over the second span (one contact loss
# at the start, so the regain's impact is exercised too)
BASE = [
    "line.spans=2",
    "analysis.spans=[2]",
    "mesh.element_length=2.0",
    "simulation.speed_kmh=150",
    "simulation.start_x=50.0",
]
MU, AM = 0.3, 0.12
#: the paths without a compiled loop ask for the Python one (else a CompiledLoopUnavailable
#: warning says they cannot have it)
PATHS = {
    "direct-lagrange": [],
    "direct-elimination": ["contact.formulation='elimination'", "simulation.compiled=false"],
    "direct-penalty": ["contact.law='penalty'", "simulation.compiled=false"],
    "modal-rk4": ["simulation.solver='modal-rk4'", "simulation.compiled=false"],
    "modal-newmark": ["simulation.solver='modal-newmark'"],
}


def _one_mass(scale: float = 1.0) -> list[str]:
    return [
        f"pantograph.masses=[{7.2 * scale!r}]",
        f"pantograph.stiffness=[{50.0 * scale!r}]",
        f"pantograph.damping=[{90.0 * scale!r}]",
        f"pantograph.static_uplift_force={120.0 * scale!r}",
    ]


@pytest.mark.parametrize("direction, sign", [("opening", 1.0), ("closing", -1.0)])
@pytest.mark.parametrize("path", PATHS)
def test_friction_equals_the_equivalent_frictionless_head(path, direction, sign):
    c = sign * MU * AM
    fric = [
        f"friction.mu={MU}",
        f"friction.transfer_coefficient={AM}",
        f"friction.direction='{direction}'",
    ]
    a = simulate(pantodyn.load_config("en50318-2002", BASE + PATHS[path] + _one_mass() + fric))
    b = simulate(
        pantodyn.load_config("en50318-2002", BASE + PATHS[path] + _one_mass(1.0 / (1.0 - c)))
    )
    assert a.solver_settings["friction_factor"] == pytest.approx(c, rel=1e-15)
    assert a.counters["contact_losses"] == b.counters["contact_losses"]
    scale = np.max(np.abs(b.contact_force))
    diff = np.max(np.abs(a.contact_force - b.contact_force)) / scale
    assert diff <= FRICTION_EQUIVALENCE_RTOL, f"{path}: friction run differs by {diff:.2e}"


def test_friction_off_is_the_frictionless_run_bit_for_bit():
    a = simulate(pantodyn.load_config("en50318-2002", BASE))
    b = simulate(
        pantodyn.load_config(
            "en50318-2002",
            BASE
            + [
                "friction.mu=0.0",
                "friction.direction='closing'",
                "friction.transfer_coefficient=0.5",
            ],
        )
    )
    assert np.array_equal(a.contact_force, b.contact_force)
    assert a.statistics == b.statistics


def test_a_frame_locked_by_friction_is_refused():
    cfg = pantodyn.load_config(
        "en50318-2002", BASE + ["friction.mu=0.8", "friction.transfer_coefficient=1.5"]
    )
    with pytest.raises(ConfigError, match=r"friction\.mu = 0\.8: .* >= 1"):
        simulate(cfg)


@pytest.mark.parametrize("share", [1.0, 0.964, 1.036])
def test_impact_leaves_head_and_wire_moving_together(share):
    # head m0 closing at 0.3 m/s on a wire point of modal inverse mass n.M^-1.n = 0.05 1/kg
    m0, nMn, rel = 7.2, 0.05, 0.3
    P = impact_impulse(rel, m0, nMn, share)
    head = -share * P / m0  # change of the head's velocity
    wire = nMn * P  # change of the wire's velocity under the head
    assert rel + head - wire == pytest.approx(0.0, abs=1e-15)
