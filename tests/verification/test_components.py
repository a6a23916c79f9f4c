"""The component (Craig-Bampton) basis of pantodyn.fem.components.

On short EN 50318 lines (3 or 6 spans, 0.5 m elements: 1368 / 2724 free DOFs):

- its frequencies are Rayleigh-Ritz upper bounds of the line's (compute_modes, dense) and
  converge to them as the fixed-interface cutoff rises;
- it is mass-orthonormal and K-diagonal to round-off (what the compiled loop needs);
- spans whose interior matrices agree share one fixed-interface eigen-solve;
- modal-newmark on it meets the project's accuracy criterion against direct-newmark.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

import pantodyn
from pantodyn.accuracy import criterion_errors
from pantodyn.fem import components
from pantodyn.fem.modes import compute_modes
from pantodyn.simulation import simulate
from pantodyn.solvers.modal import _diagonal
from pantodyn.solvers.structure import modal_structure
from tolerances import EPS

#: [Hz] the line's modes compared (the contact force is filtered at 20 Hz; 40 Hz takes twice
#: that, 150 modes of the 3-span line)
F_COMPARE = 40.0
#: [Hz] fixed-interface cutoffs, rising
CUTOFFS = (50.0, 100.0, 200.0, 400.0)
#: [-] the largest relative frequency error below F_COMPARE allowed at the highest cutoff.
#: A relative error e of a 40 Hz mode is a phase error of e * 80 cycles over the 2 s of a
#: 3-span run at 300 km/h: 1e-5 gives 1e-3 cycle, nothing the statistics could see.
#: (Measured: 2.5e-3, 2.1e-4, 1.9e-5, 2.8e-7 at 50, 100, 200, 400 Hz.)
FINAL_FREQ_RTOL = 1e-5
#: [-] what the modal structure (solvers.structure._project) accepts as diagonal: off-diagonal
#: entries of basis^T A basis below 1e-10 of the largest diagonal entry (times sqrt(m), which
#: the test leaves out: stricter). The solvers check it by random probes; here it is the full
#: m x m products.
DIAGONAL_RTOL = 1e-10


def _line(spans: int, *extra: str):
    cfg = pantodyn.load_config(
        "en50318-2002", [f"line.spans={spans}", "mesh.element_length=0.5", *extra]
    )
    return cfg, pantodyn.build_catenary(cfg)


@pytest.fixture(scope="module")
def three_spans():
    return _line(3)


def test_partition_is_span_interiors_and_mast_dofs(three_spans):
    _, cat = three_spans
    part = components.partition(cat)
    # masts: 2 ends (pinned: slopes free, 2 each) and 2 interior masts (4 DOFs each)
    assert len(part.interface) == 2 * 2 + 2 * 4
    assert len(part.components) == 3
    sizes = [len(c) for c in part.components]
    assert sum(sizes) + len(part.interface) == len(cat.free)
    assert sizes == [4 * 113] * 3  # 113 interior nodes per span, 4 DOFs each


def test_frequencies_converge_to_the_global_modes_from_above(three_spans):
    _, cat = three_spans
    exact = compute_modes(cat, max_freq=F_COMPARE).frequencies_hz
    M, K = cat.free_matrices()
    n = M.shape[0]
    lam_max = sla.eigh(K.toarray(), M.toarray(), eigvals_only=True, subset_by_index=[n - 1, n - 1])[
        0
    ]
    # round-off of the dense eigensolvers on the f_k, relative (tests/tolerances.py,
    # EIGH_ROUNDOFF_FACTOR's reasoning): EPS * lambda_max / (2 lambda_k), for both solves
    roundoff = 2.0 * EPS * lam_max / (2.0 * (2.0 * np.pi * exact) ** 2)
    errors = []
    for fc in CUTOFFS:
        cb = components.component_basis(cat, fc, correction="none")
        f = cb.omega[: len(exact)] / (2.0 * np.pi)
        rel = (f - exact) / exact
        # Rayleigh-Ritz: the k-th Ritz value bounds the k-th eigenvalue from above
        assert np.all(rel >= -roundoff), fc
        errors.append(rel.max())
    assert all(b < a for a, b in zip(errors, errors[1:], strict=False)), errors
    assert errors[-1] <= FINAL_FREQ_RTOL, errors


def test_basis_is_mass_orthonormal_and_stiffness_diagonal(three_spans):
    cfg, cat = three_spans
    window = (55.0, 110.0)
    cb = components.component_basis(cat, 200.0, "droppers+contact", window)
    W = cb.vectors
    M, K = cat.free_matrices()
    G, Kr = W.T @ (M @ W), W.T @ (K @ W)
    assert np.abs(G - np.eye(len(G))).max() <= DIAGONAL_RTOL
    off = Kr - np.diag(np.diag(Kr))
    assert np.abs(off).max() <= DIAGONAL_RTOL * np.abs(np.diag(Kr)).max()
    assert np.allclose(np.diag(Kr), cb.omega**2, rtol=1e-10, atol=0.0)
    assert np.all(np.diff(cb.omega) >= 0.0)
    # the corrections went in: one per dropper of each span, contact ones in the window's span
    assert cb.n_corrections[0] == cb.n_corrections[2] == 9
    assert cb.n_corrections[1] > 9
    # and the modal structure sees diagonal M, C, K (the compiled loop's condition)
    st = modal_structure(cat, W, cfg.damping, omega=cb.omega)
    assert all(_diagonal(A) is not None for A in (st.M, st.C, st.K))


def test_identical_spans_share_one_eigensolve(monkeypatch):
    _, cat = _line(6)
    calls = []
    solve = components.fixed_interface_modes

    def counted(K_ii, M_ii, max_freq):
        calls.append(K_ii.shape[0])
        return solve(K_ii, M_ii, max_freq)

    monkeypatch.setattr(components, "fixed_interface_modes", counted)
    cb = components.component_basis(cat, 100.0, correction="droppers")
    # the end spans differ from the rest (their dropper lengths: 4e-3), the four interior
    # ones agree within IDENTICAL_RTOL (3.7e-6 at most): three solves for six spans
    assert len(calls) == cb.n_eigensolves == 3
    assert cb.groups.tolist() == [0, 1, 1, 1, 1, 5]
    # without sharing (rtol 0: six solves) the basis is the same to far within what the
    # truncation leaves: sharing swaps a span's subspace for that of a span within
    # delta = 3.7e-6, which moves Ritz values at second order, delta^2 = 1.4e-11 (measured
    # 1.3e-11 below 40 Hz, against a truncation error of 2.6e-4 at this cutoff); 1e-8 has the
    # margin and is still four orders below the truncation
    calls.clear()
    own = components.component_basis(cat, 100.0, correction="droppers", rtol=0.0)
    assert len(calls) == own.n_eigensolves == 6
    k = np.searchsorted(own.omega, 2.0 * np.pi * F_COMPARE)
    assert np.allclose(cb.omega[:k], own.omega[:k], rtol=1e-8, atol=0.0)


def test_modal_newmark_on_components_meets_the_criterion_against_direct():
    """3 spans of EN 50318, h = 0.5 m, dt = 0.25 ms (12 steps per element at 300 km/h),
    analysis in the central span; the component basis (200 Hz fixed-interface modes, dropper
    and contact corrections) against direct-newmark on the same mesh and step. Measured, the
    largest criterion error: 7.2 (loss of contact) at a 50 Hz cutoff, 0.45 at 100 Hz, 0.38 at
    200 Hz, 0.009 at 400 Hz (the global 400 Hz basis: 0.006); the criterion's 1 is the
    tolerance itself, no margin added."""
    cfg = pantodyn.load_config(
        "en50318-2002",
        [
            "line.spans=3",
            "mesh.element_length=0.5",
            "simulation.time_step=0.00025",
            "analysis.spans=[2]",
            "modal.basis=components",
            "modal.component_max_freq=200",
        ],
    )
    direct = simulate(cfg, solver="direct-newmark")
    modal = simulate(cfg, solver="modal-newmark")
    errors = criterion_errors(modal.statistics, direct.statistics)
    assert max(errors.values()) <= 1.0, errors
