"""Tolerances of the test suite, in one place, each with the reason for its value.

A tolerance here is derived before the test is run, from the discretisation order, the
round-off of the solver, or the truncation of a series; the values measured against them are
listed in docs/verification.md. Do not widen one to make a test pass: find out why it fails.

Round-off estimates use EPS = 2.2e-16 (double precision).
"""

from __future__ import annotations

import numpy as np

EPS = float(np.finfo(float).eps)

# --------------------------------------------------------------------------------------------
# Eigenvalues of a single wire
# --------------------------------------------------------------------------------------------

#: Factor on the round-off bound of the dense generalised eigensolver (LAPACK via
#: scipy.linalg.eigh). It is backward stable: an eigenvalue carries an absolute error of
#: p(n) * EPS * lambda_max, p(n) a modest constant, so the relative error of f_n is about
#: EPS * lambda_max / (2 lambda_n) (tests/verification/single_wire.dense_frequencies, which
#: bounds lambda_max by the largest element eigenvalue, itself ~3.5 times the true one).
#: Measured: at most 0.12 of that bound on the meshes used, so a factor 1 has 8x margin.
EIGH_ROUNDOFF_FACTOR = 1.0

#: Relative round-off of closed_forms.discrete_pinned_frequencies (the exact spectrum of the
#: discrete model): about 20 operations on positive terms, no cancellation (the 1 - cos x of
#: the element matrices is written 2 sin^2(x/2)); 1e-14 = 45 EPS.
DISCRETE_FORMULA_RTOL = 1e-14

#: Margin on a leading-order discretisation error estimate (frequencies:
#: closed_forms.hermite_frequency_error; statics: F h^4 / (2880 EI l)). The next terms of the
#: series are negative for both the beam (-x^6/25200) and the string (-5 x^8/423360) parts, so
#: the estimate is an upper bound asymptotically; cross terms of a beam with tension were
#: measured up to +0.3 % above it (contact wire, mode 4, h = 0.5 m). 10 % covers that and
#: still fails any error of a lower order (a wrong matrix entry gives O(h^2), i.e. a thousand
#: times larger at these meshes).
ESTIMATE_MARGIN = 1.1

# --------------------------------------------------------------------------------------------
# Convergence orders
# --------------------------------------------------------------------------------------------

#: |fitted log-log slope - predicted slope|. The prediction is the slope of the leading-order
#: error model; the next term of the series shifts the local slope by -2 (c_next / c_lead) x^2
#: with x = k h: -0.057 x^2 for a beam, -0.71 x^2 for a string. The meshes are chosen with
#: x <= pi/10 on the coarsest (ten elements per half-wave), where the shift is <= 0.07.
RATE_ATOL = 0.1

#: |measured error / leading-order model - 1| on the finest mesh of a convergence study
#: (x = k h = pi/40): the next-order terms give (5/14) x^2 = 2.2e-3 for a string, 0.0286 x^2
#: for a beam, and the beam/tension cross terms <= 0.3 % (measured); round-off is below 1e-3 of
#: the error at those meshes. 1 % bounds the sum.
ERROR_MODEL_RTOL = 0.01

#: |fitted order - 1| of the first-order nodal error of the C1 element at a string's kinks
#: (EI = 0). The error is (sqrt(2)/24) J h plus an O(h/L_span) relative feedback term
#: (h / L_span = 0.0045 at h = 0.25 m), which moves a two-mesh order by < 0.005.
KINK_ORDER_ATOL = 0.01

# --------------------------------------------------------------------------------------------
# Statics of a single wire
# --------------------------------------------------------------------------------------------

#: Relative (to max |w|) round-off of the string (EI = 0) statics: a sparse LU of a stiffness
#: whose condition number grows like n^2, EPS * 110^2 = 2.7e-12 for the 110 elements used.
STRING_STATIC_RTOL = 1e-11

#: Relative round-off of the pure-beam (T = 0) statics, where the Hermite element is exact:
#: condition number ~ n^4, EPS * 20^4 = 3.6e-11 for the 20 elements used (measured 1e-12).
BEAM_STATIC_RTOL = 1e-10

#: Absolute truncation of the Fourier series of the tensioned-beam deflection [m]: terms
#: decay like n^-4; the tail bound is summed below this. Four orders below the FE error being
#: checked (~3e-7 m), so the series is exact for the test.
FOURIER_TAIL_ATOL = 1e-11

# --------------------------------------------------------------------------------------------
# Catenary statics
# --------------------------------------------------------------------------------------------

#: |sum of vertical reactions - total weight| / total weight. Exact in exact arithmetic
#: (the force rows of every element stiffness sum to zero); what remains is the residual of
#: the coupled solve (reported ~1e-13 relative) and the cancellation in K u at the anchors
#: (internal forces ~100 times the nodal weights). Measured <= 1.7e-13; 1e-11 is 60 times that.
REACTION_BALANCE_RTOL = 1e-11

#: Largest contact-wire height error [m] after the coupled static check. The check solves the
#: same linear system as the design (all droppers taut, linear law) from straight wires, so the
#: two agree up to the round-off of two sparse LU solves, EPS * cond * |u|; measured <= 2e-13 m.
#: 1e-10 m is 500 times that and 1e4 times below a physically visible error (1 micrometre).
HEIGHT_ERROR_ATOL = 1e-10

#: |FE messenger sag - (string closed form + C1-kink correction)| [m] at the droppers.
#: The correction is exact up to kink-to-kink interaction terms ~ A (3 - 2 sqrt 2)^m with m >= 18
#: elements between kinks (< 1e-16 m); what is left is solver round-off, measured <= 3e-13 m
#: on a 0.51 m sag. 1e-11 m is 30 times that.
MESSENGER_STRING_ATOL = 1e-11

# --------------------------------------------------------------------------------------------
# Modes
# --------------------------------------------------------------------------------------------

#: max |Phi^T M Phi - I| and max |Phi^T K Phi - diag(omega^2)| / omega_max^2: the shift-invert
#: Lanczos (ARPACK) M-orthonormalises its basis; round-off ~ n_modes * sqrt(n_dof) * EPS
#: = 40 * 37 * 2.2e-16 = 3.3e-13 for the 3-span lines used (1372 DOFs; measured 9e-15).
MODE_ORTHONORMALITY_ATOL = 1e-12

#: Factor on the round-off estimate of a central difference of the Hermite interpolant,
#: EPS * (max|w| + |x| max|w'|) / delta: the values carry EPS * max|w|, and x +- delta is rounded
#: to EPS * |x| (x up to 165 m). The interpolant is a cubic in each element, so the central
#: difference of w has a truncation error exactly delta^2 w''' / 6, removed by one Richardson
#: step, and those of w' (a quadratic) and the second difference of w (a cubic) have none.
#: 10 covers the few operations per evaluation and the Richardson weights (4/3 + 1/3).
FINITE_DIFFERENCE_ROUNDOFF_FACTOR = 10.0

# --------------------------------------------------------------------------------------------
# Friction through the frame
# --------------------------------------------------------------------------------------------

#: Largest difference (relative to the largest force) between a run with the vertical friction
#: factor c and the frictionless run of the equivalent pantograph (one mass; mass, damping,
#: stiffness and uplift divided by 1 - c): the same equations, assembled in another order, so
#: the difference is round-off amplified by the step matrices' conditioning (~1e6) and by the
#: located contact-loss time. Measured <= 5e-10 on the four solver/law paths; a friction force
#: lagged by one step, or a projection that ignores the head's share, gives >= 1e-4.
FRICTION_EQUIVALENCE_RTOL = 1e-8

# --------------------------------------------------------------------------------------------
# Pantograph frame kinematics (pantodyn.pantograph.frame)
# --------------------------------------------------------------------------------------------

#: |distance between two joints - bar length| / bar length over the rising angle. The joints
#: are O(2 m) coordinates from a few dozen operations (a circle intersection, a rotation), so
#: each carries ~10 EPS * 2 m; relative to the shortest bar (the 0.3 m lever) and through the
#: intersection's 1/sin(link, lever) <= 5 in the range tested, that is ~100 EPS. Measured
#: <= 25 EPS; 1e-13 (450 EPS) still fails any wrong formula by ten orders of magnitude.
FRAME_LENGTH_RTOL = 1e-13

#: |A/M by equilibrium - A/M by virtual work| / max(1, |A/M|). Two independent round-off
#: paths to the same number: a backward-stable 3x3 LU solve (condition number 12-19 over
#: theta = 10-60 deg for the three frames tested) against the analytic head velocity; both
#: are ~cond * EPS <= 5e-15. The scale max(1, |A/M|) because A/M passes through zero (near
#: 25 deg), where a relative difference means nothing: what is compared is the equivalent
#: vertical force per unit friction force. Measured <= 5 EPS. 1e-10 leaves room for frames
#: nearer a toggle (the condition number grows like 1/sin(link, lever)) and is still seven
#: orders below the >= 1e-3 by which a wrong sign or a missing term of the closed form moves A/M.
TRANSFER_COEFFICIENT_RTOL = 1e-10

#: |fitted log-log slope - 2| of a central difference of the head position against the
#: analytic head velocity, steps h = 1e-2 / 2^k rad. The next term of the error,
#: h^4 x^(5) / 120 against h^2 x''' / 6, shifts the slope by ~(x^(5) / x''') h^2 / 10, below
#: 1e-3 for derivatives of order ten at h <= 1e-2; round-off, EPS * 2 m / h ~ 1e-12, is five
#: orders below the smallest error fitted (~1e-7). Measured |slope - 2| <= 4e-4. A wrong
#: analytic velocity leaves an error that does not shrink (slope 0).
FRAME_FD_ORDER_ATOL = 0.01

# --------------------------------------------------------------------------------------------
# The compiled modal time loop
# --------------------------------------------------------------------------------------------

#: Largest difference (relative to the array's largest entry) between a record of the compiled
#: modal-newmark or direct-newmark loop (solvers.fastmodal) and of the Python loop: the same
#: operations, with the dot products and sums summed in another order (vectorised reductions
#: against BLAS; band products and substitution loops against CSR and LAPACK for the FE
#: structure), so each step differs by a few EPS, amplified like FRICTION_EQUIVALENCE_RTOL by
#: the step matrices' conditioning and the located contact events. Measured ~2e-11 on the
#: short runs of tests/verification/test_fastmodal.py, ~1e-10 on those of test_fastdirect.py
#: (and 3.4e-10 on the full EN 50318 preset); a wrong term of the algorithm gives >= 1e-6, a
#: missed event or slack dropper changes the counters.
COMPILED_LOOP_RTOL = 1e-9

# --------------------------------------------------------------------------------------------
# Momentum balance of the pantograph (test_dynamics_momentum.py)
# --------------------------------------------------------------------------------------------

#: Largest |g(dt/2)| / |g(dt)| of the balance gap g taken from the step means: first order
#: gives 0.5, second 0.25; measured 0.34 and 0.39 (dt 0.25 -> 0.125 -> 0.0625 ms, 3 spans; the
#: integrator's gamma-weighting of the force jumps at events is first order with a small
#: coefficient). 0.6 at two successive halvings fails a gap with a non-zero limit, which
#: would give ratios towards 1.
MOMENTUM_HALVING_RATIO = 0.6

#: Largest |gap of the step means| / |gap of the sampled force with the impulses|: measured
#: 0.39, 0.29, 0.23 at dt 0.25, 0.125, 0.0625 ms; 0.5 fails a step record that misses the
#: pieces of the steps cut by events (then the two gaps are equal).
MOMENTUM_STEP_MEAN_SHARE = 0.5

#: Share of the change of the impulses' contribution to the mean (h 0.5 -> 0.25 m) that may
#: show in the mean: the balance fixes the mean up to the first-order event gap and the
#: end-state terms, both below the impulses' share. Measured on the 3-span line at dt
#: 0.0625 ms: the share falls 0.32 N, the mean moves 0.061 N (0.19 of it; 0.006 N from h 0.25
#: to 0.125 m), the mean without the impulses 0.38 N. 0.3 fails a record that leaves even a
#: third of the impulses out.
MESH_MEAN_SHARE = 0.3
