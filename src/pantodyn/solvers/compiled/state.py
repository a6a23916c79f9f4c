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

#: entries of the monolithic state; the partitioned one has three more (the messenger)
MONOLITHIC = 10


def _imex(st) -> bool:
    """Whether a state's numba type is the partitioned one."""
    return len(st) > MONOLITHIC


def messenger_predict(st, h, M, par):
    """(e0 at t_{n+1}, e0 at t_n, the messenger's prediction): the droppers' static
    elongation with the messenger's ends where the explicit predictor puts them (IMEX) or the
    model's (monolithic), and what :func:`messenger_load` and :func:`messenger_correct` need."""


def messenger_load(rhs, st, mess, w_prev, M, par):
    """IMEX: the messenger's load on the contact wire added to a step's right-hand side, in
    place, -K_cm (d + beta v) at t_{n+1} and, with HHT-alpha, ``w_prev`` (alpha / (1 + alpha))
    of it at t_n; monolithic: nothing."""


def messenger_correct(new, mess, e0, M, par):
    """The step's new state: IMEX, with the messenger's acceleration and corrected velocity
    from the contact wire's new state appended; monolithic, ``new`` itself."""


def state_e0(st, M):
    """The droppers' static elongation at the state (IMEX: the messenger's ends moved)."""


def messenger_load_at(rhs, st, M, par):
    """IMEX: -K_cm (d + beta v) at the state added to ``rhs`` in place; monolithic: nothing."""


def with_accelerations(st, force, contact, sdd, ydd):
    """The state with the force, contact flag and accelerations replaced."""


def with_velocities(st, sd, yd):
    """The state with the structure's (contact wire's) and pantograph's velocities replaced."""


def messenger_finite(st):
    """Whether the messenger's displacement is finite (monolithic: True)."""


@overload(messenger_predict)
def _ov_messenger_predict(st, h, M, par):
    if not _imex(st):

        def monolithic(st, h, M, par):
            return M[_E0], M[_E0], 0.0

        return monolithic
    from ..imex.messenger import predict

    def partitioned(st, h, M, par):
        return predict(st, h, M, par)

    return partitioned


@overload(messenger_load)
def _ov_messenger_load(rhs, st, mess, w_prev, M, par):
    if not _imex(st):

        def monolithic(rhs, st, mess, w_prev, M, par):
            return None

        return monolithic
    from ..imex.messenger import load

    def partitioned(rhs, st, mess, w_prev, M, par):
        load(rhs, st, mess, w_prev, M, par)

    return partitioned


@overload(messenger_correct)
def _ov_messenger_correct(new, mess, e0, M, par):
    if isinstance(mess, types.Float):  # the monolithic prediction: 0.0

        def monolithic(new, mess, e0, M, par):
            return new

        return monolithic
    from ..imex.messenger import correct

    def partitioned(new, mess, e0, M, par):
        am, vm = correct(new[3], new[4], new[9], mess, e0, M, par)
        return new + (mess[0], vm, am)

    return partitioned


@overload(state_e0)
def _ov_state_e0(st, M):
    if not _imex(st):

        def monolithic(st, M):
            return M[_E0]

        return monolithic
    from ..imex.messenger import e0_at

    def partitioned(st, M):
        return e0_at(st[10], M)

    return partitioned


@overload(messenger_load_at)
def _ov_messenger_load_at(rhs, st, M, par):
    if not _imex(st):

        def monolithic(rhs, st, M, par):
            return None

        return monolithic
    from ..imex.messenger import load_at

    def partitioned(rhs, st, M, par):
        load_at(rhs, st[10], st[11], M, par)

    return partitioned


@overload(with_accelerations)
def _ov_with_accelerations(st, force, contact, sdd, ydd):
    if not _imex(st):

        def monolithic(st, force, contact, sdd, ydd):
            return (st[0], force, contact, st[3], st[4], sdd, st[6], st[7], ydd, st[9])

        return monolithic

    def partitioned(st, force, contact, sdd, ydd):
        return (
            st[0], force, contact, st[3], st[4], sdd, st[6], st[7], ydd, st[9],
            st[10], st[11], st[12],
        )  # fmt: skip

    return partitioned


@overload(with_velocities)
def _ov_with_velocities(st, sd, yd):
    if not _imex(st):

        def monolithic(st, sd, yd):
            return (st[0], st[1], st[2], st[3], sd, st[5], st[6], yd, st[8], st[9])

        return monolithic

    def partitioned(st, sd, yd):
        return (
            st[0], st[1], st[2], st[3], sd, st[5], st[6], yd, st[8], st[9],
            st[10], st[11], st[12],
        )  # fmt: skip

    return partitioned


@overload(messenger_finite)
def _ov_messenger_finite(st):
    if not _imex(st):

        def monolithic(st):
            return True

        return monolithic
    from .band import _is_finite

    def partitioned(st):
        return _is_finite(st[10])

    return partitioned
