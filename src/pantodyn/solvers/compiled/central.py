r"""The explicit central-difference time loop (``direct-explicit``), compiled with numba.

The line is the FE model with a lumped (diagonal) mass (:mod:`pantodyn.fem.lumping`), stored
by DOF kind: entry ``q N + i`` is DOF ``q`` (0 messenger w, 1 messenger slope, 2 contact-wire
w, 3 contact-wire slope) of node i, N nodes. One sub-step of length h (Belytschko, Liu & Moran,
*Nonlinear Finite Elements*, 2000, sec. 6.2; damping with the half-step velocity):

.. math::
    f = K_w (u_n + \beta v_{n-1/2}) + k_g (u_n + \beta v_{n-1/2}) + c\, v_{n-1/2}
        + \sum_d B_d^T f_d, \qquad
    v^* = v_{n-1/2} - h\, M^{-1} f, \qquad u^* = u_n + h v^*,

K_w the wires' bending and tension stiffness (a three-node stencil per wire: ``coef[q, c, j,
i]`` couples row ``q`` of node i to DOF ``c`` of its wire at node ``i + j - 1``), k_g the
supports' and steady arms' springs (diagonal), c the diagonal damping (alpha M, lumped viscous
damping), beta the stiffness-proportional damping, and the droppers by their tension-only law:
``f_d = k(e) e - k e_0 + beta k B_d v``, ``e = e_0 + B_d u`` (k in tension, rho k in
compression). The pantograph's chain is stepped the same way.

Contact (displacement compatibility, one head per pantograph), the forward-increment Lagrange
multiplier (Carpenter, Taylor & Katona 1991): the head is held on the wire at the sub-step's
end. With the predicted gap ``g* = y0* - (z_s + N u*)`` (N the contact wire's Hermite functions
at the head's position at t_{n+1}), a head that would pass above the wire (g* >= 0) gets the
contact force

.. math:: \lambda = g^* / (h^2 (N M^{-1} N^T + (1 - c)/m_0)) \ge 0

on the wire along N^T and -(1 - c) lambda on the head, which closes the gap exactly; a head
predicted below the wire flies free (lambda = 0). Loss and regain are therefore the sign of
the predicted gap at each sub-step (a regain is the inelastic impact: the head and the wire
leave the sub-step together). lambda is the sub-step's mean contact force (its impulse / h).
Under the penalty law (``contact.law = "penalty"``) the force is instead the law's, ``k_p g +
c_p g'`` while positive, of the sub-step's start state, applied like the line's own forces.

The loop records at every ``time_step`` (``n_sub`` sub-steps): time, each head's force and
contact state at the record instant, the pantographs' displacements, the contact wire's
uplift at the supports, each head's force integral. The kernels use no fastmath: the same
operations in the same order give the same results on every run.
"""

from __future__ import annotations

import numpy as np

from .jit import entry, kernel
from .layout import _LOSSES, _MAXSLACK, _NODES, _REGAINS, _STEPS, BLOWUP_STATE, RUNAWAY

#: err[0] an error code of :mod:`.layout` (OK, BLOWUP_STATE, RUNAWAY), err[1] the time [s],
#: err[2] the head's displacement [m]; err[3] the largest gap [m] left between a held head and
#: the wire (round-off). The counters are :data:`.layout.COUNTER_NAMES` (dropper iterations,
#: unsettled active sets and chattering steps do not occur in this loop: 0).


@kernel
def internal_forces(X, V, W, F, coef, kg, cd, beta, N, Bp, Bi, Bd, k_t, e0, rho):
    """F (4N,) = the line's internal and damping forces at (X, V) (module docstring); W is
    work (4N,). Returns the number of slack droppers.

    Each row kind is one pass that writes F once (the two DOFs of its wire at three nodes,
    the ground spring and the diagonal damping), on contiguous slices: numba vectorises it
    (3.1x faster than adding the stencil's eight terms pass by pass, measured)."""
    n4 = 4 * N
    for j in range(n4):
        W[j] = X[j] + beta * V[j]
    last = N - 1
    for q in range(4):
        row = q * N
        ca = (q // 2) * 2 * N  # the wire's displacements, then its slopes
        am, a0, ap = coef[q, 0, 0], coef[q, 0, 1], coef[q, 0, 2]
        bm, b0, bp = coef[q, 1, 0], coef[q, 1, 1], coef[q, 1, 2]
        Wa, Wb = W[ca : ca + N], W[ca + N : ca + 2 * N]
        Fr, Wr, Vr = F[row : row + N], W[row : row + N], V[row : row + N]
        kr, cr = kg[row : row + N], cd[row : row + N]
        for i in range(1, last):
            Fr[i] = (
                kr[i] * Wr[i]
                + cr[i] * Vr[i]
                + am[i] * Wa[i - 1]
                + a0[i] * Wa[i]
                + ap[i] * Wa[i + 1]
                + bm[i] * Wb[i - 1]
                + b0[i] * Wb[i]
                + bp[i] * Wb[i + 1]
            )
        Fr[0] = kr[0] * Wr[0] + cr[0] * Vr[0] + a0[0] * Wa[0] + ap[0] * Wa[1]
        Fr[0] += b0[0] * Wb[0] + bp[0] * Wb[1]
        Fr[last] = kr[last] * Wr[last] + cr[last] * Vr[last]
        Fr[last] += am[last] * Wa[last - 1] + a0[last] * Wa[last]
        Fr[last] += bm[last] * Wb[last - 1] + b0[last] * Wb[last]
    slack = 0
    for d in range(k_t.shape[0]):
        e = e0[d]
        ev = 0.0
        for p in range(Bp[d], Bp[d + 1]):
            e += Bd[p] * X[Bi[p]]
            ev += Bd[p] * V[Bi[p]]
        k = k_t[d]
        if e < 0.0:
            slack += 1
            k = rho * k_t[d]
        f = k * e - k_t[d] * e0[d] + beta * k_t[d] * ev
        for p in range(Bp[d], Bp[d + 1]):
            F[Bi[p]] += Bd[p] * f
    return slack


@kernel
def _element(xs, x, e, counters):
    """The element under x [m], searched forward from element e (the heads move forward);
    each node passed is counted."""
    N = xs.shape[0]
    while e < N - 2 and xs[e + 1] <= x:
        e += 1
        counters[_NODES] += 1
    return e


@kernel
def _head_at(xs, x, elem, j, counters, N):
    """Head j at x [m]: its element (searched forward from its last one, and kept), the
    contact wire's displacement DOFs there in kind-major order (i0: w_e, i1: w'_e) and the
    Hermite weights (:func:`_hermite`)."""
    e = _element(xs, x, elem[j], counters)
    elem[j] = e
    return e, 2 * N + e, 3 * N + e, _hermite(xs, x, e)


@kernel
def _account(j, force, contact, lam, fint, counters, h):
    """Head j's sub-step ends with the contact force ``force`` [N] (0: in flight): its force,
    its contact state, a loss or regain counted, its force integral [N s]."""
    held = force > 0.0
    if held and not contact[j]:
        counters[_REGAINS] += 1
    elif contact[j] and not held:
        counters[_LOSSES] += 1
    contact[j] = held
    lam[j] = force
    fint[j] += h * force


@kernel
def _hermite(xs, x, e):
    """The contact wire's cubic Hermite functions at x on element e: the weights of (w_e,
    w'_e, w_e+1, w'_e+1) for the height, and for the slope [1/m]."""
    L = xs[e + 1] - xs[e]
    xi = (x - xs[e]) / L
    xi2 = xi * xi
    xi3 = xi2 * xi
    n0 = 1.0 - 3.0 * xi2 + 2.0 * xi3
    n1 = L * (xi - 2.0 * xi2 + xi3)
    n2 = 3.0 * xi2 - 2.0 * xi3
    n3 = L * (xi3 - xi2)
    d0 = (-6.0 * xi + 6.0 * xi2) / L
    d1 = 1.0 - 4.0 * xi + 3.0 * xi2
    d2 = (6.0 * xi - 6.0 * xi2) / L
    d3 = 3.0 * xi2 - 2.0 * xi
    return n0, n1, n2, n3, d0, d1, d2, d3


@entry
def run_chunk(state, k0, k1, model, par, counters, err, rec_t, rec_f, rec_c, rec_y, rec_u, rec_i):
    """Record steps k0 .. k1-1 (each ``n_sub`` sub-steps) from ``state``, in place.

    state : (X (4N,), V (4N,), y (n_p,), yd (n_p,), lam (k,), elem (k,) int, tk (1,) [t],
        fint (k,) [N s], contact (k,) bool)
    model : (coef (4, 2, 3, N), kg, cd, inv_m (4N,), Bp, Bi, Bd, k_t, e0, xs (N,), wst (N, 2),
        mp (n_p,), Kp, Cp (n_p, n_p), Fp (n_p,), heads (k,) int, share (k,), offsets (k,),
        sup (n_sup,) int, kp (k,) [N/m], cp (k,) [N s/m])
    par : (beta, rho, v, dt, h, x_start, n_sub, penalty)
    Returns the index of the last record step taken (k1 - 1, or earlier on an error).

    With ``penalty`` the heads meet the wire through the penalty law instead (``F_c = k_p g
    + c_p g'`` while positive, g = y_0 - z_w, z_w' = v (z_s' + w') + w_t), a force of the
    sub-step's start state like the line's own.
    """
    X, V, y, yd, lam, elem, tk, fint, contact = state
    coef, kg, cd, inv_m, Bp, Bi, Bd, k_t, e0, xs, wst, mp, Kp, Cp, Fp = model[:15]
    heads, share, offs, sup, kp, cpd = model[15:]
    beta, rho, v, h, x_start = par[0], par[1], par[2], par[4], par[5]
    n_sub = int(par[6])
    penalty = par[7] != 0.0
    N = xs.shape[0]
    n4 = 4 * N
    n_p = mp.shape[0]
    n_h = heads.shape[0]
    W = np.empty(n4)
    F = np.empty(n4)
    fp = np.empty(n_p)
    h2 = h * h
    for k in range(k0, k1):
        for _ in range(n_sub):
            slack = internal_forces(X, V, W, F, coef, kg, cd, beta, N, Bp, Bi, Bd, k_t, e0, rho)
            if slack > counters[_MAXSLACK]:
                counters[_MAXSLACK] = slack
            for a in range(n_p):
                f = Fp[a]
                for b in range(n_p):
                    f -= Kp[a, b] * y[b] + Cp[a, b] * yd[b]
                fp[a] = f
            if penalty:
                for j in range(n_h):
                    x = x_start + v * tk[0] - offs[j]
                    e, i0, i1, wts = _head_at(xs, x, elem, j, counters, N)
                    n0, n1, n2, n3, d0, d1, d2, d3 = wts
                    z = n0 * (wst[e, 0] + X[i0]) + n1 * (wst[e, 1] + X[i1])
                    z += n2 * (wst[e + 1, 0] + X[i0 + 1]) + n3 * (wst[e + 1, 1] + X[i1 + 1])
                    slope = d0 * (wst[e, 0] + X[i0]) + d1 * (wst[e, 1] + X[i1])
                    slope += d2 * (wst[e + 1, 0] + X[i0 + 1]) + d3 * (wst[e + 1, 1] + X[i1 + 1])
                    zd = v * slope + n0 * V[i0] + n1 * V[i1] + n2 * V[i0 + 1] + n3 * V[i1 + 1]
                    hd = heads[j]
                    fc = kp[j] * (y[hd] - z) + cpd[j] * (yd[hd] - zd)
                    if fc > 0.0:
                        F[i0] -= fc * n0
                        F[i1] -= fc * n1
                        F[i0 + 1] -= fc * n2
                        F[i1 + 1] -= fc * n3
                        fp[hd] -= share[j] * fc
                    _account(j, max(fc, 0.0), contact, lam, fint, counters, h)
            for j in range(n4):
                V[j] -= h * F[j] * inv_m[j]
                X[j] += h * V[j]
            for a in range(n_p):
                yd[a] += h * fp[a] / mp[a]
                y[a] += h * yd[a]
            tk[0] += h
            if penalty:
                continue
            for j in range(n_h):
                x = x_start + v * tk[0] - offs[j]
                e, i0, i1, wts = _head_at(xs, x, elem, j, counters, N)
                n0, n1, n2, n3 = wts[0], wts[1], wts[2], wts[3]
                zs = n0 * wst[e, 0] + n1 * wst[e, 1] + n2 * wst[e + 1, 0] + n3 * wst[e + 1, 1]
                wz = n0 * X[i0] + n1 * X[i1] + n2 * X[i0 + 1] + n3 * X[i1 + 1]
                hd = heads[j]
                g = y[hd] - zs - wz
                force = 0.0
                if g >= 0.0:
                    m0 = share[j] / mp[hd]
                    S = (
                        n0 * n0 * inv_m[i0]
                        + n1 * n1 * inv_m[i1]
                        + n2 * n2 * inv_m[i0 + 1]
                        + n3 * n3 * inv_m[i1 + 1]
                        + m0
                    )
                    force = g / (h2 * S)
                    p = h * force
                    V[i0] += p * n0 * inv_m[i0]
                    V[i1] += p * n1 * inv_m[i1]
                    V[i0 + 1] += p * n2 * inv_m[i0 + 1]
                    V[i1 + 1] += p * n3 * inv_m[i1 + 1]
                    X[i0] += h * p * n0 * inv_m[i0]
                    X[i1] += h * p * n1 * inv_m[i1]
                    X[i0 + 1] += h * p * n2 * inv_m[i0 + 1]
                    X[i1 + 1] += h * p * n3 * inv_m[i1 + 1]
                    yd[hd] -= p * m0
                    y[hd] -= h * p * m0
                    # what the correction left of the gap: round-off (Solver's constraint error)
                    wz = n0 * X[i0] + n1 * X[i1] + n2 * X[i0 + 1] + n3 * X[i1 + 1]
                    err[3] = max(err[3], abs(y[hd] - zs - wz))
                _account(j, force, contact, lam, fint, counters, h)
        counters[_STEPS] += 1
        rec_t[k] = tk[0]
        for j in range(n_h):
            rec_f[k, j] = lam[j]
            rec_c[k, j] = contact[j]
            rec_i[k, j] = fint[j]
        for a in range(n_p):
            rec_y[k, a] = y[a]
        for a in range(sup.shape[0]):
            rec_u[k, a] = X[2 * N + sup[a]]
        for j in range(n_h):
            y0 = y[heads[j]]
            if not (np.isfinite(y0) and np.isfinite(lam[j])):
                err[0], err[1], err[2] = BLOWUP_STATE, tk[0], y0
                return k
            if abs(y0) > 10.0:
                err[0], err[1], err[2] = RUNAWAY, tk[0], y0
                return k
    total = 0.0
    for j in range(n4):
        total += X[j]
    if not np.isfinite(total):
        err[0], err[1], err[2] = BLOWUP_STATE, tk[0], y[0]
    return k1 - 1
