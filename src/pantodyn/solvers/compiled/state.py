"""The state tuple of the compiled loop, and the messenger's hooks in it.

Two solvers run :func:`~.loop.run_chunk` and its steps, told apart by the state's length:

- ``direct-newmark`` / ``modal-newmark``: ``(t, force, in_contact, s, sd, sdd, y, yd, ydd,
  slack)``, the whole structure implicit;
- ``direct-imex`` (:mod:`pantodyn.solvers.imex`): the same ten entries on the contact wire's
  DOFs, then ``(dm, vm, am)``, the messenger's displacement, velocity and acceleration,
  integrated explicitly.

``run_chunk`` calls :func:`messenger_predict` before each step and :func:`messenger_correct`
after it, the consistent accelerations :func:`messenger_at`; the steps take what the
prediction gives as data (the droppers' elongations, the messenger's load by its entries) and
carry ``st[MONOLITHIC:]`` through. Each hook is a Python stub with a numba overload, inlined,
chosen at compile time on the state's type: for the ten-entry state they do nothing (the
model's elongations, no load, nothing appended), so the monolithic steps compute what they
did, to the last bit; for the thirteen-entry state they call the messenger's kernels
(:mod:`pantodyn.solvers.imex.messenger`, imported only when a thirteen-entry state is
compiled). ``run_chunk`` is therefore compiled once per solver, each with only its own steps.
The hooks are few and outside the steps on purpose: each inlined overload in ``run_chunk``
costs about 0.3 s of the first run's compile.
"""

from __future__ import annotations

import numpy as np
from numba.core import types
from numba.extending import overload

from .layout import _E0

#: entries of the monolithic state; the partitioned one has three more (the messenger), which
#: the steps carry over as ``st[MONOLITHIC:]`` (an empty tuple for the monolithic state)
MONOLITHIC = 10


def _imex(st) -> bool:
    """Whether a state's numba type is the partitioned one."""
    return len(st) > MONOLITHIC


def messenger_predict(st, h, M, par, ipar):
    """What a step of length h from ``st`` needs from the messenger, and its prediction:
    ``((e0 at t_{n+1}, e0 at t_n, load rows, load values), mess)``. e0 is the droppers' static
    elongation, the model's (monolithic) or with the messenger's ends where the explicit
    predictor puts them (IMEX); the load is the messenger's on the contact wire, given by its
    entries, which the steps subtract from their right-hand side (none for the monolithic
    state); ``mess`` is what :func:`messenger_correct` needs."""


def messenger_correct(s, sd, slack, mess, e0, M, par):
    """The messenger's part of the step's new state from the contact wire's (s, sd, slack):
    IMEX, (d, v, a) at t_{n+1} (its acceleration and corrected velocity); monolithic, ()."""


def messenger_at(rhs, st, M, par):
    """The droppers' static elongation at the state (IMEX: the messenger's ends moved, and
    -K_cm (d + beta v) added to ``rhs`` in place; monolithic: the model's, nothing added)."""


@overload(messenger_predict, inline="always")
def _ov_messenger_predict(st, h, M, par, ipar):
    if not _imex(st):

        def monolithic(st, h, M, par, ipar):
            return (M[_E0], M[_E0], np.empty(0, dtype=np.int64), np.empty(0)), 0.0

        return monolithic
    from ..imex.messenger import predict

    def partitioned(st, h, M, par, ipar):
        return predict(st, h, M, par, ipar)

    return partitioned


@overload(messenger_correct, inline="always")
def _ov_messenger_correct(s, sd, slack, mess, e0, M, par):
    if isinstance(mess, types.Float):  # the monolithic prediction: 0.0

        def monolithic(s, sd, slack, mess, e0, M, par):
            return ()

        return monolithic
    from ..imex.messenger import correct

    def partitioned(s, sd, slack, mess, e0, M, par):
        am, vm = correct(s, sd, slack, mess, e0, M, par)
        return (mess[0], vm, am)

    return partitioned


@overload(messenger_at, inline="always")
def _ov_messenger_at(rhs, st, M, par):
    if not _imex(st):

        def monolithic(rhs, st, M, par):
            return M[_E0]

        return monolithic
    from ..imex.messenger import e0_at, load_at

    def partitioned(rhs, st, M, par):
        load_at(rhs, st[10], st[11], M, par)
        return e0_at(st[10], M)

    return partitioned
