"""Where the compiled kernels find things: the indices of the model tuple (the constant
arrays :meth:`~.solver.FastNewmarkSolver._model` packs), of the work arrays, of the float and
int parameters, the counters (in the order of ``Solver.counters``) and the error codes."""

from __future__ import annotations

#: counters, in the order of Solver.counters
COUNTER_NAMES = (
    "steps",
    "contact_losses",
    "contact_regains",
    "dropper_iterations",
    "max_slack_droppers",
    "active_set_unsettled",
    "chatter_steps",
    "node_crossings",
)


_STEPS, _LOSSES, _REGAINS, _ITER, _MAXSLACK, _UNSETTLED, _CHATTER, _NODES = range(8)


#: floats: max constraint error [m], max constraint drift [m], impulse total [N s], force
#: integral [N s] (Solver.force_integral)
_ERR, _DRIFT, _IMPULSE, _FINT = range(4)


#: error codes (err[0]); err[1] the time, err[2] the head's displacement
OK, BLOWUP_SOLVE, BLOWUP_STATE, RUNAWAY = 0, 1, 2, 3


# the model tuple (FastModalNewmarkSolver._model), in this order
(
    _ABM,
    _ABC,
    _ABK,
    _FAC_M,
    _PM,
    _PC,
    _PK,
    _PF,
    _INVMP,
    _GP,
    _NODE_X,
    _WIRE_ROWS,
    _WIRE_IDX,
    _WIRE_STATIC,
    _B,
    _BP,
    _BJ,
    _BV,
    _E0,
    _KSLACK,
    _SUPPORT_ROWS,
    _SP,
    _SJ,
    _SV,
    _FAC_REG,
    _INVP_REG,
) = range(26)


#: FE: unit-vector solutions kept per factorisation (an element's four DOFs and the next's)
_UNIT_SLOTS = 8

#: the factorisations with a cache of unit-vector solutions (rows of W[13], W[14], W[15]): the
#: regular step's and the mass matrix'
_UNITS_STEP, _UNITS_MASS = 0, 1


# params (float64): v, dt, x_start, t_end, beta, gamma, head share, HHT-alpha's weights
# 1/(1+alpha) (the inertia's) and alpha/(1+alpha) (r_n's): 1 and 0 for Newmark; Rayleigh's
# alpha [1/s] and beta [s] where C = alpha M + beta K (Structure.rayleigh; else 0, 0)
_V, _DT, _X0, _TEND, _BETA, _GAMMA, _SHARE, _KAP, _WGT, _RA, _RB = range(11)


# int params: max dropper iterations, max events per step, HHT-alpha (1) or Newmark (0)
_MAXITER, _MAXEVENTS, _HHT = range(3)
