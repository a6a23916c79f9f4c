r"""The messenger's explicit integration inside the compiled loop's steps (the partitioned
state's side of :mod:`pantodyn.solvers.compiled.state`'s hooks).

The messenger's free DOFs (lumped mass :math:`M_l`, Rayleigh damping
:math:`\alpha M_l + \beta K`) are stepped by Newmark's explicit member (beta = 0, gamma = 1/2)
with the damping on the predicted velocity (Belytschko & Mullen 1978; Hughes & Liu 1978):

.. math::

    d_{n+1} = d_n + h v_n + \tfrac{h^2}{2} a_n, \qquad
    \tilde v_{n+1} = v_n + \tfrac{h}{2} a_n,

    M_l a_{n+1} = -K_{mm}(d_{n+1} + \beta \tilde v_{n+1}) - K_{mc}(s_{n+1} + \beta \dot s_{n+1})
                  - \alpha M_l \tilde v_{n+1} - f_{slack}, \qquad
    v_{n+1} = \tilde v_{n+1} + \tfrac{h}{2} a_{n+1},

where s is the contact wire (the implicit partition), solved between the predictor and the
corrector with the messenger's predicted load :math:`-K_{cm}(d_{n+1} + \beta \tilde v_{n+1})`
and the droppers' elongation offset by :math:`B_m d_{n+1}`. A step longer than the messenger's
sub-step limit (``par[_HSUB]``) is sub-cycled: n equal sub-steps, the first n - 1 complete with
the contact wire extrapolated from the step's start (s + t s' + t^2/2 s''), the last one's
predictor feeding the implicit step.
"""

from __future__ import annotations

import numpy as np

from ..compiled.band import _band_mv, _csr_mv
from ..compiled.droppers import _row_dot
from ..compiled.integrator import _step_length
from ..compiled.jit import kernel
from ..compiled.layout import _B, _BJ, _BP, _BV, _DT, _E0, _HHT, _KSLACK, _RA, _RB, _WGT
from .layout import (
    _ABKMM,
    _BM_J,
    _BM_P,
    _BM_V,
    _HSUB,
    _KCM_J,
    _KCM_P,
    _KCM_V,
    _KMC_J,
    _KMC_P,
    _KMC_V,
    _ML,
)


@kernel
def _predictor(dm, vm, am, h, b):
    """Explicit Newmark (beta 0, gamma 1/2) predictor: d_{n+1}, v~ = v + h/2 a, and
    d_{n+1} + beta_R v~ (what K_mm multiplies: stiffness and Rayleigh beta damping)."""
    n = dm.shape[0]
    dm1, vt, xb = np.empty(n), np.empty(n), np.empty(n)
    hh, h2 = 0.5 * h * h, 0.5 * h
    for i in range(n):
        d = dm[i] + h * vm[i] + hh * am[i]
        v = vm[i] + h2 * am[i]
        dm1[i], vt[i], xb[i] = d, v, d + b * v
    return dm1, vt, xb


@kernel
def e0_at(dm, M):
    """The droppers' static elongation with the messenger's ends moved: e0 + B_m dm."""
    e0 = M[_E0]
    bm = _csr_mv(M[_BM_P], M[_BM_J], M[_BM_V], dm)
    out = np.empty(e0.shape[0])
    for i in range(e0.shape[0]):
        out[i] = e0[i] + bm[i]
    return out


@kernel
def _coupling_sub(out, d, v, b, scale, Kr, Kc, Kv):
    """out -= scale K (d + beta v) in place, over the coupling's COO entries (rows Kr, columns
    Kc, values Kv: the droppers' far ends, a few per dropper)."""
    for q in range(Kr.shape[0]):
        j = Kc[q]
        out[Kr[q]] -= scale * (Kv[q] * (d[j] + b * v[j]))


@kernel
def _acceleration(xb, vt, s, sd, slack, e0, h, M, par):
    """The messenger's acceleration from the forces at t_{n+1} (the module's equation: M[_ML]
    holds the inverse lumped mass; the slack droppers' change with the contact wire's s and
    the slack set the implicit step settled) and the corrected velocity v~ + h/2 a.
    Returns (a, v)."""
    n = xb.shape[0]
    b, a = par[_RB], par[_RA]
    f = _band_mv(M[_ABKMM], xb)
    _coupling_sub(f, s, sd, b, -1.0, M[_KMC_P], M[_KMC_J], M[_KMC_V])  # f += K_mc (s + b s')
    iml = M[_ML]
    B, Bp, Bj, Bv = M[_B], M[_BP], M[_BJ], M[_BV]
    Mp, Mj, Mv = M[_BM_P], M[_BM_J], M[_BM_V]
    kslack = M[_KSLACK]
    for i in range(slack.shape[0]):
        if slack[i]:
            c = kslack[i] * (_row_dot(i, s, 1.0, B, Bp, Bj, Bv) + e0[i])
            for q in range(Mp[i], Mp[i + 1]):
                f[Mj[q]] += c * Mv[q]
    am, vm = np.empty(n), np.empty(n)
    h2 = 0.5 * h
    for i in range(n):
        acc = -f[i] * iml[i] - a * vt[i]
        am[i] = acc
        vm[i] = vt[i] + h2 * acc
    return am, vm


@kernel
def _subcycle(dm, vm, am, s, sd, sdd, slack, h, M, par):
    """The messenger over a step h in n = ceil(h / par[_HSUB]) sub-steps tau = h / n (n = 1
    where h is within the limit): the first n - 1 complete, the contact wire extrapolated from
    the step's start and the start's slack set; the last one's predictor.
    Returns (d_{n+1}, v~_{n+1}, d_{n+1} + beta v~_{n+1}, tau)."""
    b = par[_RB]
    nsub = max(1, int(np.ceil(h / par[_HSUB] - 1e-9)))
    tau = h / nsub
    mc = s.shape[0]
    for k in range(nsub - 1):
        dm, vt, xb = _predictor(dm, vm, am, tau, b)
        t = (k + 1) * tau
        sc, sdc = np.empty(mc), np.empty(mc)
        for i in range(mc):
            sc[i] = s[i] + t * sd[i] + 0.5 * t * t * sdd[i]
            sdc[i] = sd[i] + t * sdd[i]
        am, vm = _acceleration(xb, vt, sc, sdc, slack, e0_at(dm, M), tau, M, par)
    dm1, vt, xb = _predictor(dm, vm, am, tau, b)
    return dm1, vt, xb, tau


@kernel
def predict(st, h, M, par, ipar):
    """The hook ``messenger_predict`` for a step h from the state ``st``: ((e0 at t_{n+1},
    e0 at t_n, K_cm's rows, the load's values), (d_{n+1}, v~, d + beta v~, tau)). The load's
    values are K_cm (d + beta v) at t_{n+1} (predicted) less, with HHT-alpha, alpha / (1 +
    alpha) of it at t_n (the previous-step forces' weight), over K_cm's entries."""
    s, sd, sdd, slack, dm, vm, am = st[3], st[4], st[5], st[9], st[10], st[11], st[12]
    h = _step_length(h, par[_DT])
    mess = _subcycle(dm, vm, am, s, sd, sdd, slack, h, M, par)
    dm1, vt = mess[0], mess[1]
    b, Kr, Kc, Kv = par[_RB], M[_KCM_P], M[_KCM_J], M[_KCM_V]
    w_prev = par[_WGT] if ipar[_HHT] != 0 else 0.0
    values = np.empty(Kr.shape[0])
    for q in range(Kr.shape[0]):
        j = Kc[q]
        values[q] = Kv[q] * (dm1[j] + b * vt[j]) - w_prev * (Kv[q] * (dm[j] + b * vm[j]))
    return (e0_at(dm1, M), e0_at(dm, M), Kr, values), mess


@kernel
def load_at(rhs, dm, vm, M, par):
    """The load of the hook ``messenger_at``: rhs -= K_cm (d + beta v) at the state."""
    _coupling_sub(rhs, dm, vm, par[_RB], 1.0, M[_KCM_P], M[_KCM_J], M[_KCM_V])


@kernel
def correct(s, sd, slack, mess, e0, M, par):
    """The hook ``messenger_correct``: the messenger's (a_{n+1}, v_{n+1}) from the contact
    wire's new displacement and velocity and slack set."""
    return _acceleration(mess[2], mess[1], s, sd, slack, e0, mess[3], M, par)
