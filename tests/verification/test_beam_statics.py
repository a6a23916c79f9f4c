r"""Static deflection of a single pinned wire against closed forms.

- Tensioned beam under a point force F at x = a: the sine series
  :math:`w = \sum_n (2F/L) \sin(k_n a) \sin(k_n x) / (EI k_n^4 + T k_n^2)`. The Hermite
  element is not exact here (the exact solution holds cosh/sinh of x/l, l = sqrt(EI/T));
  its nodal error peaks under the load at :math:`F h^4 / (2880\,EI\,l)` for h << l.
- String (EI = 0): the triangle :math:`F a (L - a) / (T L)` under the load. The C1 element
  cannot follow the slope kink: its nodal values are off by :math:`(\sqrt2/24) J h
  (3 - 2\sqrt2)^{|j|}` j elements from the load (J = -F/T the slope jump), exact far away.
- Pure beam (T = 0): the exact solution is a cubic between nodes, so the Hermite solution is
  exact, at the nodes and everywhere between (w, w' and w'' through ``wire_field``). Under a
  uniform load with consistent nodal forces the nodal values and slopes are still exact.

Derivations in docs/fem.md.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla

from pantodyn.config.schema import Wire
from pantodyn.constants import GRAVITY
from pantodyn.fem.assembly import Mesh, assemble_wires, wire_gravity_load
from pantodyn.fem.modes import wire_field
from tolerances import (
    BEAM_STATIC_RTOL,
    ESTIMATE_MARGIN,
    FOURIER_TAIL_ATOL,
    STRING_STATIC_RTOL,
)

from .closed_forms import (
    KINK_DECAY,
    KINK_ERROR,
    beam_point_load_deflection,
    fourier_point_load_deflection,
    string_point_load_deflection,
    tensioned_point_load_deflection,
)
from .single_wire import WIRE, pinned_wire, solve_static

LENGTH = 55.0  # [m]
FORCE = -1000.0  # [N], downward
LOAD_FRACTION = 0.4  # load at 0.4 L (not a symmetry point)
CONTACT_WIRE = {"tension": 20000.0, "linear_mass": 1.35, "bending_stiffness": 195.0}


def tensioned_point_load_error(n_elements: int = 880):
    """Nodal |w_FE - w_series| (max over nodes), its estimate F h^4 / (2880 EI l), deflection
    under the load (FE, series) and the number of series terms.

    880 elements on 55 m: h = 0.0625 m = 0.63 l (l = sqrt(EI/T) = 0.099 m), in the range
    where the nodal error has its asymptotic h^4 form.
    """
    T, EI = CONTACT_WIRE["tension"], CONTACT_WIRE["bending_stiffness"]
    wire = pinned_wire(LENGTH, n_elements, **CONTACT_WIRE)
    node = round(LOAD_FRACTION * n_elements)
    x = wire.mesh.x
    w_fe = wire.nodal_deflection(solve_static(wire, wire.point_load(node, FORCE)))
    # compare on every 8th node and on all nodes within 8 elements of the load
    near = np.arange(node - 8, node + 9)
    check = np.union1d(np.arange(0, wire.mesh.n_nodes, 8), near)
    w_series, n_terms = fourier_point_load_deflection(
        x[check], x[node], LENGTH, T, EI, FORCE, FOURIER_TAIL_ATOL
    )
    h = wire.element_length
    estimate = abs(FORCE) * h**4 / (2880.0 * EI * np.sqrt(EI / T))
    at_load = int(np.flatnonzero(check == node)[0])
    return (
        float(np.max(np.abs(w_fe[check] - w_series))),
        estimate,
        float(w_fe[node]),
        float(w_series[at_load]),
        n_terms,
    )


def test_tensioned_beam_point_load_matches_fourier_series():
    err, estimate, w_fe_load, w_series_load, _ = tensioned_point_load_error()
    assert err <= ESTIMATE_MARGIN * estimate + FOURIER_TAIL_ATOL, (err, estimate)
    # the FE model is stiffer than the continuum (it minimises the energy in a subspace)
    assert abs(w_fe_load) < abs(w_series_load)


def test_fourier_series_equals_hyperbolic_closed_form():
    """The two references agree (the convergence study uses the hyperbolic one)."""
    T, EI = CONTACT_WIRE["tension"], CONTACT_WIRE["bending_stiffness"]
    x = np.linspace(0.0, LENGTH, 111)
    a = LOAD_FRACTION * LENGTH
    series, _ = fourier_point_load_deflection(x, a, LENGTH, T, EI, FORCE, FOURIER_TAIL_ATOL)
    closed = tensioned_point_load_deflection(x, a, LENGTH, T, EI, FORCE)
    # the tail bound, plus the round-off of summing ~1e5 terms (~1e-15 m)
    assert np.max(np.abs(series - closed)) <= FOURIER_TAIL_ATOL


def string_point_load_errors(n_elements: int = 110):
    """For a string: max |w_FE - triangle| and max |w_FE - triangle - kink error| (relative to
    the largest deflection), and the kink error predicted at the load node [m]."""
    T = CONTACT_WIRE["tension"]
    wire = pinned_wire(LENGTH, n_elements, T, CONTACT_WIRE["linear_mass"], 0.0)
    node = round(LOAD_FRACTION * n_elements)
    x = wire.mesh.x
    w_fe = wire.nodal_deflection(solve_static(wire, wire.point_load(node, FORCE)))
    triangle = string_point_load_deflection(x, x[node], LENGTH, T, FORCE)
    slope_jump = -FORCE / T
    kink = KINK_ERROR * slope_jump * wire.element_length
    predicted = kink * KINK_DECAY ** np.abs(np.arange(wire.mesh.n_nodes) - node)
    scale = np.max(np.abs(triangle))
    return (
        float(np.max(np.abs(w_fe - triangle)) / scale),
        float(np.max(np.abs(w_fe - triangle - predicted)) / scale),
        float(kink),
    )


def test_string_point_load_is_triangle_plus_kink_error():
    raw, corrected, kink = string_point_load_errors()
    # the FE is off the triangle only by the C1 element's kink error ...
    assert corrected <= STRING_STATIC_RTOL, corrected
    # ... which is a real, first-order error (here 2.2e-3 of the deflection), not round-off
    assert raw > 1e3 * STRING_STATIC_RTOL


def test_string_self_weight_is_exact():
    """A parabola lies in the cubic space: with consistent loads, exact at every x."""
    T, m = CONTACT_WIRE["tension"], CONTACT_WIRE["linear_mass"]
    wire = pinned_wire(LENGTH, 110, T, m, 0.0)
    f = wire_gravity_load(wire.mesh, WIRE, m, GRAVITY)[wire.free]
    u = wire.full(solve_static(wire, f))
    x = np.linspace(0.0, LENGTH, 1001)
    w, dw, _ = wire_field(wire.mesh, u, WIRE, x)
    q = m * GRAVITY
    exact = -q * x * (LENGTH - x) / (2 * T)
    scale = np.max(np.abs(exact))
    assert np.max(np.abs(w - exact)) <= STRING_STATIC_RTOL * scale
    exact_slope = -q * (LENGTH - 2 * x) / (2 * T)
    assert np.max(np.abs(dw - exact_slope)) <= STRING_STATIC_RTOL * np.max(np.abs(exact_slope))


def _pure_beam(n_elements: int, bending_stiffness: float):
    """K and free DOFs of a pinned beam with T = 0.

    The schema rightly requires a tensioned wire (T > 0); the bare beam is a verification case
    only, so its Wire is built without validation.
    """
    mesh = Mesh(
        x=np.linspace(0.0, LENGTH, n_elements + 1),
        support_nodes=np.array([], dtype=int),
        dropper_nodes=np.array([], dtype=int),
    )
    beam = Wire.model_construct(tension=0.0, linear_mass=1.35, bending_stiffness=bending_stiffness)
    K, _, _ = assemble_wires(mesh, beam, beam)
    nodes = np.arange(mesh.n_nodes)
    dofs = np.union1d(mesh.dof(WIRE, nodes), mesh.dof(WIRE, nodes, slope=True))
    free = np.setdiff1d(dofs, mesh.dof(WIRE, [0, mesh.n_nodes - 1]))
    return mesh, K[free][:, free].tocsc(), free


def pure_beam_point_load_errors(n_elements: int = 20):
    """Relative max errors of w, w', w'' of the pure beam under a point force: at the nodes
    (DOF values) and on 1001 points through wire_field."""
    EI = CONTACT_WIRE["bending_stiffness"]
    mesh, K, free = _pure_beam(n_elements, EI)
    node = round(LOAD_FRACTION * n_elements)
    f = np.zeros(mesh.n_dof)
    f[mesh.dof(WIRE, node)] = FORCE
    u = np.zeros(mesh.n_dof)
    u[free] = spla.spsolve(K, f[free])
    a = mesh.x[node]
    nodes = np.arange(mesh.n_nodes)
    w, dw, ddw = beam_point_load_deflection(mesh.x, a, LENGTH, EI, FORCE)
    errors = {
        "nodal w": np.max(np.abs(u[mesh.dof(WIRE, nodes)] - w)) / np.max(np.abs(w)),
        "nodal w'": np.max(np.abs(u[mesh.dof(WIRE, nodes, slope=True)] - dw)) / np.max(np.abs(dw)),
    }
    x = np.linspace(0.0, LENGTH, 1001)
    exact = beam_point_load_deflection(x, a, LENGTH, EI, FORCE)
    for name, fe, ex in zip(("w", "w'", "w''"), wire_field(mesh, u, WIRE, x), exact, strict=True):
        errors[f"interpolated {name}"] = np.max(np.abs(fe - ex)) / np.max(np.abs(ex))
    return {k: float(v) for k, v in errors.items()}


def test_pure_beam_point_load_is_exact():
    errors = pure_beam_point_load_errors()
    assert all(e <= BEAM_STATIC_RTOL for e in errors.values()), errors


def pure_beam_uniform_load_errors(n_elements: int = 20):
    """Relative max nodal errors of w and w' of the pure beam under its consistent self-weight."""
    EI, m = CONTACT_WIRE["bending_stiffness"], CONTACT_WIRE["linear_mass"]
    mesh, K, free = _pure_beam(n_elements, EI)
    f = wire_gravity_load(mesh, WIRE, m, GRAVITY)
    u = np.zeros(mesh.n_dof)
    u[free] = spla.spsolve(K, f[free])
    x, q, L = mesh.x, -m * GRAVITY, LENGTH
    w = q * x * (L**3 - 2 * L * x**2 + x**3) / (24 * EI)
    dw = q * (L**3 - 6 * L * x**2 + 4 * x**3) / (24 * EI)
    nodes = np.arange(mesh.n_nodes)
    return (
        float(np.max(np.abs(u[mesh.dof(WIRE, nodes)] - w)) / np.max(np.abs(w))),
        float(np.max(np.abs(u[mesh.dof(WIRE, nodes, slope=True)] - dw)) / np.max(np.abs(dw))),
    )


def test_pure_beam_uniform_load_is_exact_at_nodes():
    err_w, err_slope = pure_beam_uniform_load_errors()
    assert err_w <= BEAM_STATIC_RTOL and err_slope <= BEAM_STATIC_RTOL, (err_w, err_slope)
