"""The compiled direct-newmark time loop (solvers.compiled on the FE structure) is the Python
loop, to round-off; its banded Cholesky kernels are LAPACK's.

The run of test_fastmodal.py on the full FE model: the EN 50318 line cut to two spans
(h = 1 m) at 300 km/h over the whole line, with the preset's pantograph and damping. It loses
and regains contact (30 times), droppers go slack (up to 4), steps are cut at nodes and
events, so every branch of the loop runs; with strip friction in both directions as well.
Every recorded array must equal the Python loop's (``simulation.compiled = false``) to
round-off and every counter exactly. The same with HHT-alpha's integrator at alpha = -0.3
(near its most dissipative end, -1/3); at the preset's -0.05 the run has a piece of 4e-4 dt
after an impact, whose round-off the case itself amplifies
(test_hht_after_a_short_piece_agrees_to_the_case_sensitivity).
"""

from __future__ import annotations

import re
import warnings

# numba is a dependency and these tests are the compiled loop's: without it they must fail,
# not skip (a missing numba would otherwise pass CI with every run on the Python loop)
import numba
import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

import pantodyn
from pantodyn.linalg.banded import common_band
from pantodyn.simulation import simulate
from pantodyn.solvers.base import SimulationError, Solver
from pantodyn.solvers.compiled import band, cholesky, fpenv
from pantodyn.solvers.registry import CompiledLoopUnavailable
from tolerances import COMPILED_LOOP_RTOL, EPS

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
    sliced,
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
    "simulation.solver='direct-newmark'",
]
FRICTION = {
    "none": [],
    "opening": ["friction.mu=0.3", "friction.transfer_coefficient=0.12"],
}
#: the cases of the pairwise tests: Newmark without and with friction, and HHT-alpha
CASES = {**FRICTION, "hht-alpha -0.3": hht(-0.3)}
#: the closing direction: see test_closing_friction_agrees_to_the_event_sensitivity
CLOSING = [
    "friction.mu=0.3",
    "friction.transfer_coefficient=0.12",
    "friction.direction='closing'",
]


def _pair(extra):
    return run_pair(BASE, extra)


@pytest.fixture(scope="module", params=list(CASES))
def pair(request):
    return request.param, _pair(CASES[request.param])


def test_the_compiled_loop_ran(pair):
    _, (fast, slow) = pair
    assert fast.solver_settings["time_loop"] == "compiled"
    assert slow.solver_settings["time_loop"] == "python"
    assert fast.solver_settings["basis_size"] == fast.solver_settings["n_free_dof"]


def test_closing_friction_agrees_to_the_event_sensitivity():
    """Closing friction: at t = 1.1265 s (step 4507) the head chatters, losing and regaining
    contact twice within one step, and whether a piece ends in contact is decided by the sign
    of a gap of 9e-14 m and then -6e-15 m (the Python loop's values), i.e. by round-off. There
    the compiled loop takes one piece step more (dropper iterations 5497 against 5496; every
    other counter, and the contact flags, agree), and the records then differ by 2.0e-8 of
    their scale (before it by less than 1e-12), not by round-off alone: the modal loop's
    event sensitivity (test_fastmodal.test_default_basis_agrees_to_the_event_sensitivity).
    1e-6 is the level of a wrong term (COMPILED_LOOP_RTOL's note), so the records must stay
    well below it."""
    fast, slow = _pair(CLOSING)
    assert_agree_to_the_event_sensitivity("closing", fast, slow)
    a, b = fast.solver_settings, slow.solver_settings
    assert a["max_constraint_error_m"] < 1e-12 and b["max_constraint_error_m"] < 1e-12


def test_hht_after_a_short_piece_agrees_to_the_case_sensitivity():
    """HHT-alpha at alpha = -0.05: contact is regained at t = 447.99958 dt, which leaves a piece
    of 4.2e-4 dt; its a0 = 1 / (beta h^2) is 5.8e6 times the regular step's, and Q'' = a0 Q - hM
    (the Python loop's form) carries round-off times that factor into the next steps. Up to
    that step the records agree to 4e-14 of their scale; from it on by 2.4e-9 (the force, at
    that step) and 1.2e-8 (the displacements, later), with every counter and contact flag
    equal. That is the case's own sensitivity, not a wrong term: the Python loop against itself
    with alpha changed by 1e-14 (relative; it moves the records by ~1e-13 before the piece)
    differs by 3.7e-9 and 1.9e-8 from the same step on. Asserted: the records to
    COMPILED_LOOP_RTOL before the piece, every counter exactly, and the whole records within
    the event sensitivity's 1e-7 (a wrong term gives >= 1e-6) and within ten times what the
    perturbed Python run differs by."""
    fast, slow = _pair(hht(-0.05))
    assert fast.solver_settings["time_loop"] == "compiled"
    assert_exercises_events_and_slack_droppers(slow)
    assert fast.counters == slow.counters
    # step 448: in free flight before, contact regained (an impulse) 4.2e-4 dt before its end
    piece = 448
    assert not slow.in_contact[piece - 1] and slow.in_contact[piece]
    assert slow.contact_impulse[piece] > 0.0
    assert_records_agree("hht-alpha -0.05", sliced(fast, piece), sliced(slow, piece))
    assert_records_agree("hht-alpha -0.05", fast, slow, rtol=1e-7)
    cfg = pantodyn.load_config(
        "en50318-2002",
        BASE + hht(-0.05 * (1.0 + 1e-14)) + ["simulation.compiled=false"],
    )
    perturbed = simulate(cfg)
    assert perturbed.counters == slow.counters
    sensitivity = max_record_difference(perturbed, slow)
    assert COMPILED_LOOP_RTOL < sensitivity
    assert max_record_difference(fast, slow) <= 10.0 * sensitivity
    a, b = fast.solver_settings, slow.solver_settings
    assert a["max_constraint_error_m"] < 1e-12 and b["max_constraint_error_m"] < 1e-12
    # the largest drift comes after the piece (2.4e-9 apart, measured)
    assert a["max_constraint_drift_m"] == pytest.approx(b["max_constraint_drift_m"], rel=1e-7)


def test_rayleigh_damping_splits_c_exactly():
    """Structure.rayleigh: C = alpha M + beta K entry by entry (the FE structure with Rayleigh
    damping) to the rounding of the sum itself, so that HHT-alpha's load may take C x as
    alpha M x + beta K x; modal structures carry none (their products are diagonal)."""
    from pantodyn.solvers.structure import fe_structure

    cfg = pantodyn.load_config("en50318-2002", BASE)
    st = fe_structure(pantodyn.build_catenary(cfg), cfg.damping)
    alpha, beta = st.rayleigh
    assert (alpha, beta) == (cfg.damping.alpha, cfg.damping.beta)
    R = st.C - (alpha * st.M + beta * st.K)
    assert abs(R).max() <= 4 * EPS * abs(st.C).max()


def test_hht_load_from_m_and_k_is_cs_own_product(monkeypatch):
    """HHT-alpha's structure load kap M hM + C vC + w K s: with C = alpha M + beta K the compiled
    steps take it as M (kap hM + alpha vC) + K (beta vC + w s) (two band products instead of
    three: integrator._hht_rayleigh); the same run with C's own product (the path of other
    damping, forced here by hiding the coefficients) agrees to round-off, in every record, and
    every counter is equal. alpha -0.3, as the pairwise case: every branch of the loop runs."""
    from pantodyn.solvers.compiled.solver import FastNewmarkSolver

    cfg = pantodyn.load_config("en50318-2002", BASE + hht(-0.3))
    split = simulate(cfg)
    monkeypatch.setattr(FastNewmarkSolver, "_rayleigh_c", property(lambda self: None))
    own = simulate(cfg)
    assert split.solver_settings["time_loop"] == own.solver_settings["time_loop"] == "compiled"
    assert_exercises_events_and_slack_droppers(own)
    assert split.counters == own.counters
    assert_records_agree("hht-alpha -0.3, C from M and K", split, own)


def test_a_runaway_reports_the_same_error():
    out = []
    for compiled in (True, False):
        cfg = pantodyn.load_config(
            "en50318-2002",
            BASE
            + [
                "pantograph.static_uplift_force=1e7",
                f"simulation.compiled={str(compiled).lower()}",
            ],
        )
        with pytest.raises(SimulationError) as info:
            simulate(cfg)
        out.append(str(info.value))
    assert out[0].startswith("runaway at t = ")
    assert out[0] == out[1]


def test_a_non_finite_state_reports_the_same_error(monkeypatch):
    original = Solver.initial_state

    def poisoned(self):
        state = original(self)
        state.sd[0] = np.nan
        return state

    monkeypatch.setattr(Solver, "initial_state", poisoned)
    out = []
    for compiled in (True, False):
        cfg = pantodyn.load_config(
            "en50318-2002", BASE + [f"simulation.compiled={str(compiled).lower()}"]
        )
        with pytest.raises(SimulationError) as info:
            simulate(cfg)
        out.append(str(info.value))
    assert out[0].startswith("numerical blow-up at t = ")
    assert out[0] == out[1]


@pytest.mark.parametrize(
    "extra, refusal",
    [
        (["simulation.compiled=false"], None),
        (["contact.formulation='elimination'"], "contact.formulation = 'elimination'"),
        (["contact.law='penalty'"], "contact.law = 'penalty'"),
    ],
)
def test_unsupported_cases_fall_back_to_the_python_loop(extra, refusal):
    """As test_fastmodal.py's: the Python loop, and a case that asked for the compiled one is
    told why it cannot have it, once."""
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


# -- the banded kernels against LAPACK (scipy) ---------------------------------------------
def _random_band(n: int, u: int, seed: int) -> np.ndarray:
    """Upper band form of a random symmetric, diagonally dominant (so SPD) matrix."""
    rng = np.random.default_rng(seed)
    ab = rng.uniform(-1.0, 1.0, (u + 1, n))
    for d in range(1, u + 1):
        ab[u - d, :d] = 0.0  # outside the matrix
    ab[u] = 2.0 * (u + 1) + rng.uniform(0.0, 1.0, n)
    return ab


def _fe_band_matrices():
    """K + a0 M + a1 C of the two-span FE model at its time step (the matrix the loop
    factorises) in upper band form, and the sparse K and M."""
    from pantodyn.solvers.structure import fe_structure

    cfg = pantodyn.load_config("en50318-2002", BASE)
    st = fe_structure(pantodyn.build_catenary(cfg), cfg.damping)
    abK, abM, abC = common_band(st.K, st.M, st.C)
    dt = cfg.simulation.time_step
    beta, gamma = cfg.simulation.newmark_beta, cfg.simulation.newmark_gamma
    return abK + abM / (beta * dt * dt) + gamma / (beta * dt) * abC, (st.K, st.M)


# (u <= 8: the solve's forward sweep from registers alone, u = 9, 12: its older rows from x
# too; n > 512: the band product's blocks, the last one short)
@pytest.mark.parametrize(
    ("n", "u"), [(40, 1), (57, 3), (200, 5), (64, 6), (5, 6), (90, 8), (70, 9), (1100, 12)]
)
def test_banded_cholesky_is_lapacks(n, u):
    ab = _random_band(n, u, seed=n + u)
    fac = cholesky.banded_cholesky(ab)
    ref = sla.cholesky_banded(ab, lower=False)
    # LAPACK's pbtrf and the loops take the same operations in another order
    assert fac.shape == (3 * n, u + 1)
    assert np.max(np.abs(fac[:n].T - ref)) <= 50 * EPS * np.max(np.abs(ref))
    assert np.allclose(fac[n : 2 * n, u], 1.0 / ref[u], rtol=50 * EPS, atol=0.0)
    rng = np.random.default_rng(1)
    b = rng.standard_normal(n)
    x, x_ref = cholesky.banded_solve(fac, b), sla.cho_solve_banded((ref, False), b)
    assert np.max(np.abs(x - x_ref)) <= 1e3 * EPS * np.max(np.abs(x_ref))
    A = _dense_of_band(ab)
    assert np.max(np.abs(band._band_mv(ab, b) - A @ b)) <= 1e3 * EPS * np.max(np.abs(A @ b))


def _solve_by_columns(fac, b):
    """banded_solve's general sweeps in Python: forward by the factor's columns (oldest row
    first), backward by columns (x[j - u..j - 1] -= U[., j] x_j after each x_j)."""
    u, n = fac.shape[1] - 1, fac.shape[0] // 3
    x = np.empty(n)
    for j in range(n):
        acc = b[j]
        for k in range(max(0, j - u), j):
            acc -= fac[j, u + k - j] * x[k]
        x[j] = acc * fac[n + j, u]
    for j in range(n - 1, -1, -1):
        xj = x[j] * fac[n + j, u]
        x[j] = xj
        for k in range(max(0, j - u), j):
            x[k] -= fac[j, u + k - j] * xj
    return x


def _cholesky_general(ab):
    """banded_cholesky's general loop in Python (LAPACK's pbtrf order, unblocked): U (n, u +
    1) as the factor's first block, and r (n,)."""
    u, n = ab.shape[0] - 1, ab.shape[1]
    fac, r = np.zeros((n, u + 1)), np.zeros(n)
    for j in range(n):
        k0 = max(0, j - u)
        for i in range(k0, j + 1):
            acc = ab[u + i - j, j]
            for k in range(max(k0, i - u), i):
                acc -= fac[i, u + k - i] * fac[j, u + k - j]
            if i < j:
                fac[j, u + i - j] = acc * r[i]
            else:
                fac[j, u] = np.sqrt(acc)
                r[j] = 1.0 / fac[j, u]
    return fac, r


def _solve_scaled(fac, b):
    """banded_solve's sweeps for u = 5 and 3 in Python: the first u rows forward and the last u
    backward by the general loops, the others from the rows scaled by r, x_j = b_j r_j -
    sum_k (U[k, j] r_j) x_k (oldest row first), then x_j = z_j r_j - sum_d (U[j, j + d] r_j)
    x_{j + d} (d = u first)."""
    u, n = fac.shape[1] - 1, fac.shape[0] // 3
    x = np.empty(n)
    for j in range(n):
        if j < u:
            acc = b[j]
            for k in range(j):
                acc -= fac[j, u + k - j] * x[k]
            x[j] = acc * fac[n + j, u]
        else:
            acc = b[j] * fac[n + j, u]
            for k in range(u):
                acc -= fac[n + j, k] * x[j - u + k]
            x[j] = acc
    for j in range(n - 1, -1, -1):
        if j >= n - u:
            acc = x[j]
            for d in range(n - 1 - j, 0, -1):
                acc -= fac[j + d, u - d] * x[j + d]
            x[j] = acc * fac[n + j, u]
        else:
            acc = x[j] * fac[2 * n + j, u]
            for d in range(u, 0, -1):
                acc -= fac[2 * n + j, u - d] * x[j + d]
            x[j] = acc
    return x


# u = 5 and 3 (the whole line's band and the contact wire's alone) take straight-line code
# with constant offsets, the solve's backward sweep by rows from the rows scaled by r; n <= 2u
# (the solve) or n <= u (the factorisation) the general loops
@pytest.mark.parametrize(
    ("n", "u"), [(11, 5), (200, 5), (7, 3), (57, 3), (10, 5), (6, 3), (5, 5), (4, 3)]
)
def test_fixed_bands_are_the_general_loops(n, u):
    """The factor: the same terms subtracted in the same order as the general loop, the same
    bits (exact equality), in float64 arithmetic without fused multiply-adds in both; its
    scaled rows each U entry times its row's r, exactly. The solve: the general loops' bits
    where it takes them (n <= 2u), else _solve_scaled's (the same operations in the same
    order: exact equality too)."""
    ab = _random_band(n, u, seed=3 * n + u)
    fac = cholesky.banded_cholesky(ab)
    assert fac.shape == (3 * n, u + 1)
    U, r = _cholesky_general(ab)
    assert np.array_equal(fac[:n], U)
    forward, backward = fac[n : 2 * n], fac[2 * n :]
    assert np.array_equal(forward[:, u], r) and np.array_equal(backward[:, u], r)
    assert np.array_equal(forward[:, :u], U[:, :u] * r[:, None])
    for d in range(1, u + 1):
        if d < n:
            assert np.array_equal(backward[: n - d, u - d], U[d:, u - d] * r[: n - d])
        assert not backward[max(n - d, 0) :, u - d].any()
    b = np.random.default_rng(n).standard_normal(n)
    expected = _solve_by_columns(fac, b) if n <= 2 * u else _solve_scaled(fac, b)
    assert np.array_equal(cholesky.banded_solve(fac, b), expected)


def _band_mv_by_passes(ab, x):
    """_band_mv's terms in Python, entry by entry in the passes' order: the diagonal, then
    for each d the d-th superdiagonal's term (A[i, i - d] x[i - d]) and subdiagonal's."""
    u = ab.shape[0] - 1
    y = ab[u] * x
    for d in range(1, u + 1):
        y[d:] = y[d:] + ab[u - d, d:] * x[:-d]
        y[:-d] = y[:-d] + ab[u - d, d:] * x[d:]
    return y


# u = 3 and 5 take one expression per entry away from the ends (n > 2u), the general code at
# the ends and for n <= 2u; blocks of 512 entries, the last one short
@pytest.mark.parametrize(
    ("n", "u"), [(6, 3), (7, 3), (9, 3), (10, 5), (11, 5), (13, 5), (520, 3), (1300, 5)]
)
def test_fixed_band_products_are_the_passes(n, u):
    """The same terms summed in the same order: the same bits (exact equality; no fused
    multiply-adds in either)."""
    rng = np.random.default_rng(7 * n + u)
    ab, x = _random_band(n, u, seed=n + 2), rng.standard_normal(n)
    assert np.array_equal(band._band_mv(ab, x), _band_mv_by_passes(ab, x))


@numba.njit
def _band_mv2_called(aa, x, ab, y):
    """:func:`band._band_mv2` (a kernel without a Python wrapper) called from numba."""
    return band._band_mv2(aa, x, ab, y)


# n below, at and above the product's block of 512 entries, and not a multiple of it
@pytest.mark.parametrize(("n", "u"), [(7, 3), (300, 5), (512, 5), (1300, 5), (1100, 3), (40, 0)])
def test_two_band_products_summed_are_the_products_summed(n, u):
    """A x + B y (integrator._hht_rayleigh's load) is the two products summed entry by entry:
    each entry (A x)_i + (B y)_i with each product's terms in _band_mv's order, so the same
    bits (exact equality; no fused multiply-adds in either)."""
    rng = np.random.default_rng(n + u)
    aa, ab = _random_band(n, u, seed=n), _random_band(n, u, seed=n + 1)
    x, y = rng.standard_normal(n), rng.standard_normal(n)
    expected = band._band_mv(aa, x) + band._band_mv(ab, y)
    assert np.array_equal(_band_mv2_called(aa, x, ab, y), expected)


def _dense_of_band(ab):
    """The symmetric matrix of an upper band form (u + 1, n)."""
    u, n = ab.shape[0] - 1, ab.shape[1]
    A = np.zeros((n, n))
    for d in range(min(u, n - 1) + 1):
        A += np.diag(ab[u - d, d:], d)
        if d:
            A += np.diag(ab[u - d, d:], -d)
    return A


def test_banded_kernels_on_the_fe_step_matrix():
    ab, (K, M) = _fe_band_matrices()
    u = ab.shape[0] - 1
    assert 1 <= u <= 8
    fac = cholesky.banded_cholesky(ab)
    ref = sla.cholesky_banded(ab, lower=False)
    assert np.max(np.abs(fac[: ab.shape[1]].T - ref)) <= 50 * EPS * np.max(np.abs(ref))
    b = np.random.default_rng(2).standard_normal(ab.shape[1])
    x, x_ref = cholesky.banded_solve(fac, b), sla.cho_solve_banded((ref, False), b)
    # both backward stable: they differ by the matrix' conditioning times EPS at most (measured
    # 4.5e-16 relative: this matrix is well conditioned, a0 M dominating)
    assert np.max(np.abs(x - x_ref)) <= 1e3 * EPS * np.max(np.abs(x_ref))
    # the symmetric band product is the sparse one
    abK = common_band(K, M, M)[0]
    y = band._band_mv(abK, b)
    y_ref = K @ b
    assert np.max(np.abs(y - y_ref)) <= 1e3 * EPS * np.max(np.abs(K).sum(axis=1)) * np.max(
        np.abs(b)
    )


def test_a_diagonal_band_is_the_elementwise_solve():
    """u = 0 (a diagonal modal matrix): factor and solve are 1/d and b/d to the last bit, as
    the modal loop always computed them."""
    d = np.random.default_rng(3).uniform(1.0, 2.0, 30)
    fac = cholesky.banded_cholesky(d[None, :])
    b = np.random.default_rng(4).standard_normal(30)
    assert np.array_equal(cholesky.banded_solve(fac, b), b * (1.0 / d))
    assert np.array_equal(band._band_mv(d[None, :], b), d * b)
    A = sp.diags(d).tocsr()
    assert np.array_equal(A @ b, band._band_mv(d[None, :], b))


@numba.njit
def _small_kernels(A, x, u):
    """The loop's small dense kernels called from compiled code (they have no Python
    wrapper of their own)."""
    return band._small_inv(A), band._rows_dot(A, x), band._rows_t_dot(A, u)


@pytest.mark.parametrize("k", [1, 2, 3, 5, 8])
def test_small_dense_kernels_are_numpys(k):
    """The slack droppers' Woodbury capacitance and the pantograph block are inverted by
    Gauss-Jordan with partial pivoting: against LAPACK's inverse (both backward stable: they
    differ by cond(A) EPS times a modest factor), on a matrix that needs row exchanges (a
    permutation of a well-conditioned one, zero diagonal first); the row products against
    numpy's."""
    rng = np.random.default_rng(10 + k)
    A = np.eye(k) + 0.3 * rng.standard_normal((k, k))
    A = A[np.roll(np.arange(k), 1)]  # rows rolled: the pivots are off the diagonal
    x, u = rng.standard_normal(k), rng.standard_normal(k)
    inv, Ax, Atu = _small_kernels(A, x, u)
    ref = np.linalg.inv(A)
    cond = np.linalg.cond(A)
    assert np.max(np.abs(inv - ref)) <= 1e2 * cond * EPS * np.max(np.abs(ref))
    assert np.max(np.abs(inv @ A - np.eye(k))) <= 1e2 * cond * EPS
    assert np.allclose(Ax, A @ x, rtol=0.0, atol=1e2 * EPS * np.abs(A).sum(axis=1).max())
    assert np.allclose(Atu, A.T @ u, rtol=0.0, atol=1e2 * EPS * np.abs(A).sum(axis=0).max())


def test_a_singular_small_matrix_gives_non_finite_entries():
    """A singular capacitance is not silently inverted: its entries are inf or NaN, which the
    step's finiteness check reports as a blow-up."""
    inv, _, _ = _small_kernels(np.ones((2, 2)), np.zeros(2), np.zeros(2))
    assert not np.all(np.isfinite(inv))


@pytest.mark.skipif(not fpenv.SUPPORTED, reason="subnormals are flushed on x86-64 only")
def test_subnormals_are_flushed_inside_the_loop_only():
    """The compiled loop runs with subnormal operands and results taken as 0 (their microcode
    assists made its steps slow, docs/performance.md); numpy outside it keeps them."""
    tiny = np.array([1e-300])
    assert (tiny * 1e-10)[0] > 0.0
    with fpenv.flushed_subnormals():
        assert (tiny * 1e-10)[0] == 0.0
    assert (tiny * 1e-10)[0] > 0.0
