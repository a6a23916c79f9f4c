r"""Modes of a whole catenary (pantodyn.fem.modes): normalisation and field interpolation.

- :func:`compute_modes` returns mass-normalised modes: :math:`\Phi^T M \Phi = I` and
  :math:`\Phi^T K \Phi = \mathrm{diag}(\omega^2)`, to round-off.
- :func:`wire_field` interpolates with the element's Hermite shape functions: at a node it
  returns the nodal displacement and slope DOFs exactly (the shape functions are 0 or 1
  there); between nodes it is a cubic in each element, so its derivatives must agree with
  finite differences of itself — exactly, up to round-off, once the known truncation of the
  central difference of a cubic (delta^2 w'''/6, removed by one Richardson step) is taken out.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_array_equal

import pantodyn
from pantodyn.fem.model import build_catenary
from pantodyn.fem.modes import _count_below, compute_modes, wire_field
from tolerances import EPS, FINITE_DIFFERENCE_ROUNDOFF_FACTOR, MODE_ORTHONORMALITY_ATOL

N_MODES = 40
WIRES = ("messenger", "contact_wire")


@pytest.fixture(scope="module", params=["en50318-2002", "chen2017"])
def catenary_modes(request):
    cfg = pantodyn.load_config(request.param, overrides=["analysis.spans=[]", "line.spans=3"])
    cat = pantodyn.build_catenary(cfg)
    return cat, compute_modes(cat, n_modes=N_MODES)


def orthonormality_errors(cat, modes):
    """max |Phi^T M Phi - I| and max |Phi^T K Phi - diag(omega^2)| / omega_max^2."""
    V = modes.vectors
    mass = V.T @ (cat.M @ V)
    stiffness = V.T @ (cat.K @ V)
    w2 = modes.omega**2
    return (
        float(np.abs(mass - np.eye(modes.n_modes)).max()),
        float(np.abs(stiffness - np.diag(w2)).max() / w2.max()),
    )


def test_modes_are_mass_normalised(catenary_modes):
    cat, modes = catenary_modes
    mass_err, stiffness_err = orthonormality_errors(cat, modes)
    assert mass_err <= MODE_ORTHONORMALITY_ATOL
    assert stiffness_err <= MODE_ORTHONORMALITY_ATOL
    assert np.all(np.diff(modes.omega) >= 0.0)
    # zero at the constrained DOFs
    assert_array_equal(modes.vectors[cat.fixed], 0.0)


@pytest.mark.parametrize("wire", WIRES)
def test_wire_field_reproduces_nodal_values(catenary_modes, wire):
    cat, modes = catenary_modes
    mesh = cat.mesh
    nodes = np.arange(mesh.n_nodes)
    w, dw, _ = wire_field(mesh, modes.vectors, wire, mesh.x)
    # exact in floating point: at xi = 0 (and xi = 1 at the last node) N = (1, 0, 0, 0)
    assert_array_equal(w, modes.vectors[mesh.dof(wire, nodes)])
    assert_array_equal(dw, modes.vectors[mesh.dof(wire, nodes, slope=True)])


def finite_difference_errors(mesh, vectors, wire, n_points=400, seed=1):
    """Largest |w' - D1 w|, |w'' - D1 w'| and |w'' - D2 w| over random points inside elements,
    each divided by its round-off estimate (FINITE_DIFFERENCE_ROUNDOFF_FACTOR scale).

    D1 is the central difference (Richardson-extrapolated for w, whose interpolant is a cubic;
    exact for w', a quadratic), D2 the second central difference (exact for a cubic).
    """
    rng = np.random.default_rng(seed)
    e = rng.integers(0, mesh.n_nodes - 1, n_points)
    h = mesh.x[e + 1] - mesh.x[e]
    x = mesh.x[e] + h * rng.uniform(0.2, 0.8, n_points)
    delta = (0.05 * h)[:, None]  # x +- 2 delta stays inside the element

    def field(z):
        return wire_field(mesh, vectors, wire, z)

    w, dw, ddw = field(x)
    wp, dwp, _ = field(x + delta[:, 0])
    wm, dwm, _ = field(x - delta[:, 0])
    wp2, _, _ = field(x + 2 * delta[:, 0])
    wm2, _, _ = field(x - 2 * delta[:, 0])
    d_small = (wp - wm) / (2 * delta)
    d_large = (wp2 - wm2) / (4 * delta)
    slope_fd = (4 * d_small - d_large) / 3  # removes delta^2 w'''/6 exactly
    curvature_from_slope = (dwp - dwm) / (2 * delta)
    curvature_fd = (wp - 2 * w + wm) / delta**2
    w_scale = np.abs(vectors).max(axis=0)
    x_max = float(np.abs(mesh.x).max())
    # round-off: EPS * max|w| on each value, EPS * |x| on each abscissa (times the slope)
    slope_scale = np.abs(dw).max(axis=0)
    curv_scale = np.abs(ddw).max(axis=0)
    roundoff_slope = EPS * (w_scale + x_max * slope_scale) / delta
    roundoff_curv_1 = EPS * (slope_scale + x_max * curv_scale) / delta
    roundoff_curv_2 = EPS * 4 * (w_scale + x_max * slope_scale) / delta**2
    return (
        float((np.abs(dw - slope_fd) / roundoff_slope).max()),
        float((np.abs(ddw - curvature_from_slope) / roundoff_curv_1).max()),
        float((np.abs(ddw - curvature_fd) / roundoff_curv_2).max()),
    )


@pytest.mark.parametrize("wire", WIRES)
def test_wire_field_derivatives_match_finite_differences(catenary_modes, wire):
    cat, modes = catenary_modes
    errors = finite_difference_errors(cat.mesh, modes.vectors, wire)
    assert max(errors) <= FINITE_DIFFERENCE_ROUNDOFF_FACTOR, errors


def test_mode_accessors_use_wire_field(catenary_modes):
    cat, modes = catenary_modes
    x = np.linspace(cat.mesh.x[0], cat.mesh.x[-1], 97)
    for accessor, wire in (
        (modes.contact_wire_at, "contact_wire"),
        (modes.messenger_at, "messenger"),
    ):
        for a, b in zip(accessor(x), wire_field(cat.mesh, modes.vectors, wire, x), strict=True):
            assert_array_equal(a, b)


def test_a_basis_beyond_the_memory_guard_is_refused_with_advice():
    """The full EN 50318 line at h = 0.125 m (17 600 free DOFs) up to 1000 Hz: ~15 000 modes, a
    2 GB basis: a clear one-line error before any eigensolver runs."""
    cat = build_catenary(pantodyn.load_config("en50318-2002", ["mesh.element_length=0.125"]))
    with pytest.raises(ValueError, match="use a coarser mesh, fewer spans or a lower"):
        compute_modes(cat, max_freq=1000.0)


# --------------------------------------------------------------------------------------------
# Spectrum slicing against the dense solver (EN 50318, 4 spans, h = 0.125 m: 7040 free DOFs)
# --------------------------------------------------------------------------------------------

SLICING_MAX_FREQ = 150.0  # [Hz] the default modal.max_freq
#: modes whose eigenvalues lie closer than this (relative) are compared as one subspace: their
#: individual vectors are fixed only to ~ (solver error) / gap, so for tighter pairs only their
#: span is defined. 1e-6 leaves a margin of 1e3 to the 1e-9 frequency agreement.
CLUSTER_RTOL = 1e-6
#: frequency agreement asked by the design: both solvers are backward stable, so each
#: eigenvalue is exact for K, M perturbed by ~ eps |K| (measured 8e-11 here)
SLICED_FREQUENCY_RTOL = 1e-9
#: 1 - |projection of a sliced mode on its dense cluster| asked by the design; the vectors of
#: an isolated eigenvalue are accurate to ~ eps |K| / gap (measured 2e-13 here)
SLICED_SHAPE_ATOL = 1e-6


@pytest.fixture(scope="module")
def four_spans_fine():
    cfg = pantodyn.load_config("en50318-2002", ["line.spans=4", "mesh.element_length=0.125"])
    cat = build_catenary(cfg)
    # above the slicing's 150 Hz, so that the inertia counts are checked past it too
    dense = compute_modes(cat, max_freq=2 * SLICING_MAX_FREQ, _solver="dense")
    return cat, dense


@pytest.mark.slow
def test_inertia_count_equals_the_dense_eigenvalue_count(four_spans_fine):
    cat, dense = four_spans_fine
    M, K = cat.free_matrices()
    w2 = dense.omega**2
    # at the middle of every 7th gap of the spectrum, and at shifts not placed in a gap (short
    # of the top: a shift equal to an eigenvalue has no defined count, the top one included)
    mids = 0.5 * (w2[:-1] + w2[1:])[::7]
    others = np.linspace(1.0, w2[-1], 97, endpoint=False)
    for shift in np.concatenate([[-1.0], mids, others]):
        assert _count_below(K, M, shift) == np.count_nonzero(w2 < shift), shift


@pytest.mark.slow
def test_sliced_modes_equal_the_dense_modes(four_spans_fine):
    cat, dense = four_spans_fine
    sliced = compute_modes(cat, max_freq=SLICING_MAX_FREQ, _solver="sliced")
    keep = dense.frequencies_hz <= SLICING_MAX_FREQ
    omega_d, V_d = dense.omega[keep], dense.vectors[:, keep]
    assert sliced.n_modes == len(omega_d)
    assert np.abs(sliced.omega / omega_d - 1.0).max() <= SLICED_FREQUENCY_RTOL
    # the round-off model of MODE_ORTHONORMALITY_ATOL, n_modes sqrt(n_dof) EPS, at this size
    # (919 modes of 7040 DOFs: 1.7e-11; measured 1.6e-12 to 3.4e-12); the vectors of different
    # slices come from different ARPACK runs, orthogonal only through their accuracy
    roundoff = sliced.n_modes * np.sqrt(len(cat.free)) * EPS
    mass_err, stiffness_err = orthonormality_errors(cat, sliced)
    C = V_d.T @ (cat.M @ sliced.vectors)  # M-inner products, dense x sliced
    shape_err = np.empty(sliced.n_modes)
    for i, w in enumerate(omega_d):
        cluster = np.abs(omega_d**2 - w**2) <= CLUSTER_RTOL * w**2
        shape_err[i] = 1.0 - np.linalg.norm(C[cluster, i])
    assert mass_err <= roundoff
    assert stiffness_err <= roundoff
    assert shape_err.max() <= SLICED_SHAPE_ATOL


def test_sliced_lowest_modes_equal_the_dense_ones():
    """The n_modes form of the slicing (lowest 300 modes, slices of 200), on 3 spans at
    h = 0.25 m: the same eigenvalues as the dense solver, to SLICED_FREQUENCY_RTOL."""
    cfg = pantodyn.load_config("en50318-2002", ["line.spans=3", "mesh.element_length=0.25"])
    cat = build_catenary(cfg)
    sliced = compute_modes(cat, n_modes=300, _solver="sliced")
    dense = compute_modes(cat, n_modes=300, _solver="dense")
    assert sliced.n_modes == 300
    assert np.abs(sliced.omega / dense.omega - 1.0).max() <= SLICED_FREQUENCY_RTOL
