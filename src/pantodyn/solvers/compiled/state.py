"""The state tuple of the compiled loop, and the messenger's hooks in the steps.

Two solvers run :func:`~.loop.run_chunk` and its steps, told apart by the state's length:

- ``direct-newmark`` / ``modal-newmark``: ``(t, force, in_contact, s, sd, sdd, y, yd, ydd,
  slack)``, the whole structure implicit;
- ``direct-imex`` (:mod:`pantodyn.solvers.imex`): the same ten entries on the contact wire's
  DOFs, then ``(dm, vm, am)``, the messenger's displacement, velocity and acceleration,
  integrated explicitly.

The steps call the hooks below where the partitioned step differs from the monolithic one.
Each is a Python stub with a numba overload chosen at compile time on the state's type: for
the ten-entry state they do nothing (return the model's own arrays, or their arguments), so
the monolithic steps compute what they did, to the last bit; for the thirteen-entry state they
call the messenger's kernels (:mod:`pantodyn.solvers.imex.messenger`, imported only when a
thirteen-entry state is compiled). ``run_chunk`` is therefore compiled once per solver, each
with only its own steps.
"""

from __future__ import annotations

from numba.core import types
from numba.extending import overload

from .layout import _E0

#: entries of the monolithic state; the partitioned one has three more (the messenger), which
#: the steps carry over as ``st[MONOLITHIC:]`` (an empty tuple for the monolithic state)
MONOLITHIC = 10


def _imex(st) -> bool:
    """Whether a state's numba type is the partitioned one."""
    return len(st) > MONOLITHIC


def messenger_predict(st, h, M, par):
    """(e0 at t_{n+1}, e0 at t_n, the messenger's prediction) for a step h from ``st``: the
    droppers' static elongation with the messenger's ends where the explicit predictor puts
    them (IMEX) or the model's (monolithic), and what :func:`messenger_load` and
    :func:`messenger_correct` need."""


def messenger_load(rhs, st, mess, w_prev, M, par):
    """IMEX: the messenger's load on the contact wire added to a step's right-hand side, in
    place, -K_cm (d + beta v) at t_{n+1} and, with HHT-alpha, ``w_prev`` (alpha / (1 + alpha))
    of it at t_n; monolithic: nothing."""


def messenger_correct(s, sd, slack, mess, e0, M, par):
    """The messenger's part of the step's new state from the contact wire's (s, sd, slack):
    IMEX, (d, v, a) at t_{n+1} (its acceleration and corrected velocity); monolithic, ()."""


def messenger_at(rhs, st, M, par):
    """The droppers' static elongation at the state (IMEX: the messenger's ends moved, and
    -K_cm (d + beta v) added to ``rhs`` in place; monolithic: the model's, nothing added)."""


@overload(messenger_predict, inline="always")
def _ov_messenger_predict(st, h, M, par):
    if not _imex(st):

        def monolithic(st, h, M, par):
            return M[_E0], M[_E0], 0.0

        return monolithic
    from ..imex.messenger import predict

    def partitioned(st, h, M, par):
        return predict(st, h, M, par)

    return partitioned


@overload(messenger_load, inline="always")
def _ov_messenger_load(rhs, st, mess, w_prev, M, par):
    if not _imex(st):

        def monolithic(rhs, st, mess, w_prev, M, par):
            return None

        return monolithic
    from ..imex.messenger import load

    def partitioned(rhs, st, mess, w_prev, M, par):
        load(rhs, st, mess, w_prev, M, par)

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
