"""A single pinned wire kept to its first mode (38.3 rad/s, 6.09 Hz; the second is 12.2 Hz),
for the integrator tests: the modal structure of one mode with mass-proportional damping.

Shared by test_dynamics_integrators.py and test_rk4_stability.py.
"""

from __future__ import annotations

from pantodyn.config.schema import Damping, Wire
from pantodyn.fem.model import single_wire
from pantodyn.solvers.modal import modal_basis
from pantodyn.solvers.structure import modal_structure

WIRE = Wire(tension=20000.0, linear_mass=1.35, bending_stiffness=195.0)
LENGTH, ELEMENT = 10.0, 0.5  # first mode 6.09 Hz, second 12.2 Hz
X0 = 3.3  # inside an element: the head's shape-function weights are all non-trivial
#: a tiny speed: the run is at rest for all purposes (the head moves by 5e-10 m in 0.5 s;
#: the convective terms are ~1e-9 relative), but Solver needs v > 0 to define its run
CREEP = 2.0**-30


def one_mode(alpha: float):
    """(structure, omega [rad/s]) of the wire's first mode with modal damping c = alpha [1/s]."""
    cat, _ = single_wire(LENGTH, WIRE, ELEMENT)
    basis, omega = modal_basis(cat, max_freq=8.0)
    assert basis.shape[1] == 1
    st = modal_structure(cat, basis, Damping(kind="rayleigh", alpha=alpha, beta=0.0))
    return st, float(omega[0])
