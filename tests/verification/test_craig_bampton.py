"""``modal.coordinates = 'craig-bampton'``: modal-newmark in the component basis' own
coordinates (each span's modes and corrections, the masts' DOFs; pantodyn.fem.components
.craig_bampton, pantodyn.solvers.structure.craig_bampton_structure) and the compiled loop's
bordered-diagonal algebra (pantodyn.solvers.compiled.bordered).

- the bordered kernels are the dense product and solve, to round-off;
- the structure's M, K are T^T M T and T^T K T of the FE line, to round-off (which is what
  dropping the Rayleigh-Ritz step's round-off, M_qq = I and K_qq = diag(lam), costs);
- a run in these coordinates gives what modal-newmark gives on the component basis, which
  orthonormalises the same subspace (Newmark's and HHT-alpha's steps, the constraint and the
  dropper rows do not depend on the coordinates chosen in a subspace);
- the compiled loop gives what the Python loop gives in the same coordinates.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest
import scipy.sparse as sp

import pantodyn
from pantodyn.accuracy import criterion_errors
from pantodyn.fem import components
from pantodyn.simulation import simulate
from pantodyn.solvers.compiled import bordered
from pantodyn.solvers.structure import craig_bampton_structure
from tolerances import EPS

#: the 3-span case of test_components (h = 0.5 m, dt = 0.25 ms, the central span analysed,
#: 200 Hz fixed-interface modes with the dropper and contact corrections)
CASE = [
    "line.spans=3",
    "mesh.element_length=0.5",
    "simulation.time_step=0.00025",
    "analysis.spans=[2]",
    "modal.basis=components",
    "modal.component_max_freq=200",
]

#: [criterion tolerances] the two coordinates' runs may differ by what each path drops as
#: round-off: the component basis' W^T K W off-diagonal (accepted below 1e-10 of its
#: diagonal, solvers.structure) and here M_qq - I, K_qq - diag(lam) (~1e-13, below), carried
#: through 8000 steps of contact history. Measured 1.2e-5 to 6e-5 (Fm-3sigma, in three
#: versions of the kernels that sum in different orders; the loss of contact identical);
#: 1e-3 of a tolerance is far below anything the criterion can see and 16x the largest.
SAME_SUBSPACE = 1e-3

#: [relative] compiled against Python loop in the same coordinates: the same operations but
#: for the order of sums (a Schur complement against scipy's sparse LU), ~1e-12 per step
#: relative; the contact force's statistics, accumulated over the run, measured to agree to
#: 1e-9 in the main suite's compiled-modal test (test_fastmodal); here the same bound
LOOPS_RTOL = 1e-7


@numba.njit
def _mv_called(ab, bd, x):
    """:func:`bordered._bordered_mv` (a kernel without a Python wrapper) called from numba."""
    return bordered._bordered_mv(ab, bd, x)


@numba.njit
def _solve_called(fac, fbd, b):
    return bordered._bordered_solve(fac, fbd, b)


@numba.njit
def _rows_called(rows, x):
    return bordered._span_rows_times(rows, x)


def _spans(rng, sizes, nb, w):
    """(n_spans, 3) spans (lo, hi, s0): rows of the given sizes, each on w interface columns."""
    lo = np.concatenate([[0], np.cumsum(sizes)])
    return np.array(
        [(lo[c], lo[c + 1], rng.integers(0, nb - w + 1)) for c in range(len(sizes))],
        dtype=np.int64,
    )


def _bordered(rng, spans, nb, w):
    """A random SPD bordered-diagonal matrix on ``spans``: (dense A, ab, (Et, spans, F))."""
    nq = int(spans[-1, 1])
    E = rng.normal(size=(nq, w)) * 0.1
    d = 1.0 + rng.random(nq)
    n = nq + nb
    A = np.zeros((n, n))
    A[np.arange(nq), np.arange(nq)] = d
    for a, b, s0 in spans:
        A[a:b, nq + s0 : nq + s0 + w] = E[a:b]
        A[nq + s0 : nq + s0 + w, a:b] = E[a:b].T
    G = rng.normal(size=(nb, nb))
    F = G @ G.T + nb * np.eye(nb)
    A[nq:, nq:] = F
    ab = np.concatenate([d, np.zeros(nb)])[None, :]
    return A, ab, (np.ascontiguousarray(E.T), spans, F)


def test_bordered_product_factor_and_solve_are_the_dense_ones():
    """Each kernel against numpy on the dense matrix; round-off bounds: a product's entry sums
    w + nb terms (|error| <= (w + nb) EPS sum |a x|), the solve is backward stable through the
    Schur complement (error <= c n EPS cond(A) |x|, cond ~10 here; c = 10)."""
    rng = np.random.default_rng(3)
    sizes, nb, w = (17, 25, 3, 15), 12, 8
    nq = sum(sizes)
    # the three matrices share their spans (as K, M, C of one line do)
    spans = _spans(rng, sizes, nb, w)
    K, abK, bdK = _bordered(rng, spans, nb, w)
    M2, abM, bdM = _bordered(rng, spans, nb, w)
    C2, abC, bdC = _bordered(rng, spans, nb, w)
    x = rng.normal(size=nq + nb)
    y = _mv_called(abK, bdK, x)
    bound = (w + nb) * EPS * (np.abs(K) @ np.abs(x))
    assert np.all(np.abs(y - K @ x) <= bound)
    a0, a1 = 2.5, 0.3
    S = K + a0 * M2 + a1 * C2
    fac, fbd = bordered.bordered_factor(abK, abM, abC, bdK, bdM, bdC, a0, a1)
    sol = _solve_called(fac, fbd, x)
    ref = np.linalg.solve(S, x)
    n = nq + nb
    assert np.max(np.abs(sol - ref)) <= 10 * n * EPS * np.linalg.cond(S) * np.max(np.abs(ref))


@pytest.fixture(scope="module")
def three_spans():
    cfg = pantodyn.load_config("en50318-2002", CASE)
    cat = pantodyn.build_catenary(cfg)
    cb = components.craig_bampton(cat, 200.0, "droppers+contact")
    return cfg, cat, cb


def test_structure_is_the_projection_of_the_line(three_spans):
    """M, K of the Craig-Bampton structure against T^T M T, T^T K T (sparse, exact products):
    relative to the largest entry, below 1e-11 (the Rayleigh-Ritz step's M_qq = I and
    K_qq = diag(lam) to round-off: measured ~1e-13 and ~1e-12)."""
    cfg, cat, cb = three_spans
    st = craig_bampton_structure(cat, cb, cfg.damping)
    Mf, Kf = cat.free_matrices()
    T = cb.T.tocsc()
    for A, ref in ((st.M, T.T @ Mf @ T), (st.K, T.T @ Kf @ T)):
        diff = abs(sp.csr_matrix(A) - ref).max()
        assert diff <= 1e-11 * abs(ref).max(), diff
    # the dropper rows by span (the compiled loop's slack test) are the rows of B T
    from pantodyn.solvers.compiled.solver import span_rows

    x = np.random.default_rng(1).normal(size=st.n)
    rows = span_rows(st.B, st.bordered[1][0][1])
    ref = st.B @ x
    assert np.max(np.abs(_rows_called(rows, x) - ref)) <= 1e-12 * np.max(np.abs(st.B) @ np.abs(x))
    # Rayleigh damping keeps the form: C = alpha M + beta K
    a, b = cfg.damping.alpha, cfg.damping.beta
    assert abs(st.C - (a * st.M + b * st.K)).max() <= 4 * EPS * abs(st.C).max()


def test_run_equals_the_component_basis_run():
    """modal-newmark in the Craig-Bampton coordinates and on the orthonormalised component
    basis (the same subspace): every statistic within SAME_SUBSPACE of a criterion tolerance,
    the loss of contact the same."""
    cfg = pantodyn.load_config("en50318-2002", CASE)
    ref = simulate(cfg, solver="modal-newmark")
    cfg_cb = pantodyn.load_config("en50318-2002", [*CASE, "modal.coordinates=craig-bampton"])
    got = simulate(cfg_cb, solver="modal-newmark")
    assert got.solver_settings["time_loop"] == ref.solver_settings["time_loop"]
    errors = criterion_errors(got.statistics, ref.statistics)
    assert max(errors.values()) <= SAME_SUBSPACE, errors
    assert got.statistics["loss_pct"] == ref.statistics["loss_pct"]


def test_compiled_loop_equals_python_loop():
    """The same coordinates, the compiled loop against the Python loop (scipy's sparse LU for
    the step), a 2-span line for the Python loop's time."""
    case = [*CASE[:-1], "line.spans=2", "analysis.spans=[1]", "modal.component_max_freq=100"]
    case += ["modal.coordinates=craig-bampton"]
    cfg = pantodyn.load_config("en50318-2002", case)
    fast = simulate(cfg, solver="modal-newmark")
    slow = simulate(
        pantodyn.load_config(cfg, {"simulation.compiled": False}), solver="modal-newmark"
    )
    assert fast.solver_settings["time_loop"] != slow.solver_settings["time_loop"]
    for k, v in slow.statistics.items():
        assert fast.statistics[k] == pytest.approx(v, rel=LOOPS_RTOL, abs=1e-9), k


@pytest.mark.parametrize(
    "overrides, words",
    [
        (["modal.coordinates=craig-bampton", "modal.basis=global"], "modal.basis = 'components'"),
    ],
)
def test_bad_settings_are_refused_in_one_line(overrides, words):
    with pytest.raises(ValueError, match="craig-bampton") as info:
        pantodyn.load_config("en50318-2002", overrides)
    assert words in str(info.value)


@pytest.mark.parametrize(
    "solver, overrides, words",
    [
        ("modal-rk4", [], "modal-newmark' only"),
        ("modal-newmark", ["damping.kind=viscous"], "'rayleigh' damping"),
        (
            "modal-newmark",
            ["line.spans=5", "analysis.spans=[3]", "train.pantograph_offsets=[0, 20]"],
            "one pantograph only",
        ),
    ],
)
@pytest.mark.filterwarnings("ignore::pantodyn.simulation.ShortRunIn")  # a short line: said
def test_what_the_coordinates_cannot_run_is_refused(solver, overrides, words):
    """Refused in one line, before any basis is built."""
    cfg = pantodyn.load_config(
        "en50318-2002",
        ["line.spans=2", "analysis.spans=[1]", "modal.coordinates=craig-bampton", *overrides],
    )
    with pytest.raises(ValueError, match="craig-bampton") as info:
        simulate(cfg, solver=solver)
    assert words in str(info.value)
