"""The time-stepping loop shared by the solvers: contact events, recording, blow-up checks.

A solver subclass implements one step of fixed contact mode, ``_step(state, h, in_contact)``,
and the consistent accelerations of a state, ``_accelerations(state, in_contact)``; the base
class does the rest:

- contact loss (compatibility law): when the contact force would turn negative within a step,
  the crossing is located by linear interpolation of the force, the step is redone in contact
  up to it, the head is released and the rest of the step is taken in free flight;
- contact regain: when the gap ``y_0 - z_w`` closes within a step, the crossing is located by
  linear interpolation of the gap, the head hits the wire (inelastic, momentum-conserving
  impact) and the rest of the step is taken in contact;
- droppers slacken and tighten inside each step by the subclass' active-set iteration;
- every step end is recorded (uniform time grid); non-finite or runaway states stop the run
  with a clear message.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp

from ..contact.base import ContactPoint
from ..contact.compatibility import impact_impulse
from ..pantograph.lumped import LumpedPantograph
from .structure import Structure, matvec


class SimulationError(RuntimeError):
    """A run that cannot go on (numerical blow-up, bad settings)."""


@dataclass
class State:
    """The coupled system at one instant; pantograph arrays are full (head first)."""

    t: float
    s: np.ndarray
    sd: np.ndarray
    sdd: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    ydd: np.ndarray
    force: float
    in_contact: bool
    slack: np.ndarray


class Solver:
    """Base of the time integrators; see the module docstring."""

    name = "base"

    def __init__(
        self,
        structure: Structure,
        pantograph: LumpedPantograph,
        contact,
        *,
        speed: float,
        time_step: float,
        x_start: float,
        x_end: float,
        max_dropper_iterations: int = 8,
        max_events_per_step: int = 6,
    ):
        if x_end <= x_start:
            raise SimulationError(f"end_x = {x_end} m must lie beyond start_x = {x_start} m")
        self.structure = structure
        self.pan = pantograph
        self.law = contact
        self.v = float(speed)
        self.dt = float(time_step)
        self.x_start = float(x_start)
        self.t_end = (x_end - x_start) / self.v
        self.max_dropper_iterations = max_dropper_iterations
        self.max_events_per_step = max_events_per_step
        self.counters = {
            "steps": 0,
            "contact_losses": 0,
            "contact_regains": 0,
            "dropper_iterations": 0,
            "max_slack_droppers": 0,
            "active_set_unsettled": 0,
            "chatter_steps": 0,
            "node_crossings": 0,
        }
        self.max_constraint_error = 0.0
        self.impulse_total = 0.0  # [N*s] sum of the impact impulses at contact regains
        #: [N*s] integral of the contact force, by the trapezoidal rule over every piece a step
        #: is cut into (events, node crossings): the momentum the wire received, impulses apart
        self.force_integral = 0.0
        #: the head held on the wire in contact (compatibility), not a force law (penalty)
        self._constrained = bool(contact.constrained)
        # the dropper rows, read in the time loop whenever droppers are slack: (columns,
        # values) per dropper, two entries for the FE structure, dense for a modal one
        B = structure.B
        if sp.issparse(B):
            B = sp.csr_matrix(B)
            self.dropper_rows = [
                (B.indices[B.indptr[i] : B.indptr[i + 1]], B.data[B.indptr[i] : B.indptr[i + 1]])
                for i in range(B.shape[0])
            ]
        else:
            B = np.asarray(B)
            every = np.arange(B.shape[1])
            self.dropper_rows = [(every, B[i]) for i in range(B.shape[0])]
        self._B = B
        self._B_times = matvec(B)
        self._node_x = structure.cat.mesh.x.tolist()  # for bisect: the fast scalar lookup
        #: dropper i slack: its stiffness change k_i (rho - 1) and static elongation e_i
        st = structure
        self._slack_stiffness = st.dropper_tension_stiffness * (st.compression_ratio - 1.0)
        self._static_elongation = np.asarray(st.dropper_static_elongation)

    # -- helpers shared by the integrators -------------------------------------------------
    def contact_point(self, t: float, element: int | None = None) -> ContactPoint:
        x = self.x_start + self.v * t
        n, n1, n2, zs, zs1, zs2 = self.structure.contact_data(x, element)
        return ContactPoint(x=x, v=self.v, n=n, n1=n1, n2=n2, zs=zs, zs1=zs1, zs2=zs2)

    def wire_point(self, t: float, element: int | None = None):
        """The contact wire under the head at t in sparse form (:class:`WirePoint`)."""
        return self.structure.wire_point(self.x_start + self.v * t, element)

    def slack_terms(self, lr, slack: np.ndarray) -> None:
        """Add the stiffness change of the slack droppers (correction to the taut line)."""
        idx = np.flatnonzero(slack)
        if idx.size == 0:
            return
        k = self._slack_stiffness[idx]
        e0 = self._static_elongation[idx]
        for j in range(idx.size):
            left = np.zeros(lr.n)
            cols, vals = self.dropper_rows[idx[j]]
            left[cols] = vals
            lr.add(("dropper", int(idx[j])), left, rK=k[j] * left)
            lr.R -= k[j] * e0[j] * left

    def dropper_slack(self, s: np.ndarray) -> np.ndarray:
        return (self._static_elongation + self._B_times(s)) < 0.0

    def gap(self, state: State, element: int | None = None) -> float:
        """Head height minus wire height under it [m] (< 0: separated)."""
        wp = self.wire_point(state.t, element)
        return float(state.y[0] - (wp.zs + wp.weights[0] @ state.s[wp.rows]))

    # -- to be implemented -----------------------------------------------------------------
    def _step(
        self, state: State, h: float, in_contact: bool, element: int | None = None
    ) -> State:  # pragma: no cover
        raise NotImplementedError

    def _accelerations(
        self, state: State, in_contact: bool, element: int | None = None
    ) -> State:  # pragma: no cover
        raise NotImplementedError

    def _structure_mass_solve(self, b: np.ndarray) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    # -- the loop ----------------------------------------------------------------------------
    def initial_state(self) -> State:
        st, pan = self.structure, self.pan
        cp = self.contact_point(0.0)
        y, _ = pan.static_position(cp.zs)
        zeros = np.zeros(st.n)
        state = State(
            t=0.0,
            s=zeros.copy(),
            sd=zeros.copy(),
            sdd=zeros.copy(),
            y=y,
            yd=np.zeros(pan.n),
            ydd=np.zeros(pan.n),
            force=0.0,
            in_contact=True,
            slack=self.dropper_slack(zeros),
        )
        if self._constrained:
            state.yd[0] = self.v * cp.zs1
        return self._accelerations(state, True)

    def release(self, state: State, element: int | None = None) -> State:
        """Contact lost: the head flies free from here."""
        self.counters["contact_losses"] += 1
        return self._accelerations(replace(state, in_contact=False, force=0.0), False, element)

    def impact(self, state: State, element: int | None = None) -> State:
        """Contact regained: inelastic impact of head on wire, then in contact."""
        self.counters["contact_regains"] += 1
        cp = self.contact_point(state.t, element)
        _, zd = cp.wire(state.s, state.sd)
        Minv_n = self._structure_mass_solve(cp.n)
        # a head found at the wire while already separating gets no (pulling) impulse
        share = self.law.head_share
        P = impact_impulse(
            max(state.yd[0] - zd, 0.0), self.pan.mass[0], float(cp.n @ Minv_n), share
        )
        self.impulse_total += P
        sd = state.sd + Minv_n * P
        yd = state.yd.copy()
        yd[0] -= share * P / self.pan.mass[0]
        return self._accelerations(replace(state, sd=sd, yd=yd, in_contact=True), True, element)

    def pieces(self, t0: float, t1: float):
        """Split (t0, t1] where the head passes mesh nodes.

        Yields ``(t_end, element, ends_on_node)`` per piece: the piece's end time, the element
        the head runs on, and whether the piece ends on a node (then the next element starts).
        Nodes within a thousandth of a step of t0 count as passed, of t1 as reached at t1.
        """
        xs = self._node_x
        x0, x1 = self.x_start + self.v * t0, self.x_start + self.v * t1
        margin = 1e-3 * (x1 - x0)
        # the nodes in (x0 + margin, x1 + margin), xs ascending
        lo = bisect.bisect_right(xs, x0 + margin)
        hi = bisect.bisect_left(xs, x1 + margin)
        ends = [(xn - self.x_start) / self.v for xn in xs[lo:hi]]
        on_node = [True] * len(ends)
        if ends and abs(ends[-1] - t1) <= 1e-3 * (t1 - t0):
            ends[-1] = t1
        else:
            ends.append(t1)
            on_node.append(False)
        ta = t0
        for tb, at_node in zip(ends, on_node, strict=True):
            xm = self.x_start + self.v * 0.5 * (ta + tb)
            e = bisect.bisect_right(xs, xm) - 1
            yield tb, min(max(e, 0), len(xs) - 2), at_node
            ta = tb

    def advance(self, state: State, h: float) -> State:
        """One recorded step of length h.

        With the compatibility law the head's acceleration involves the wire's curvature
        under it, which jumps at the nodes of Hermite elements (and at the static profile's
        kinks, which are nodes too). The step is therefore cut where the head passes a node:
        each piece runs, and ends, on its own element, and the next starts on the next element
        with its accelerations recomputed. Otherwise the jump falls inside Newmark's
        trapezoidal rule (or RK4's stages) and biases the head's momentum balance, by several
        newtons of mean contact force at 300 km/h.
        """
        t_end = state.t + h
        if not self._constrained:
            return self._piece(state, self._step(state, h, state.in_contact))
        for tb, element, at_node in self.pieces(state.t, t_end):
            state = self._advance_to(state, tb, element)
            if at_node:
                self.counters["node_crossings"] += 1
                state = self._accelerations(state, state.in_contact, element + 1)
                if state.in_contact and state.force < 0.0:
                    # the next element's curvature asks for a pull: the head leaves here
                    state = self.release(state, element + 1)
        return state

    def _advance_to(self, state: State, t_end: float, element: int) -> State:
        """Advance to t_end on one element, with contact events located inside.

        The interval is walked through in pieces: each piece ends at t_end or at the next
        event (loss or regain), located by linear interpolation of the contact force or of
        the gap between the piece's ends. At most ``max_events_per_step`` events are resolved
        in one interval; a contact that chatters faster than that is counted and accepted.
        """
        tiny = 1e-9 * self.dt
        for _ in range(self.max_events_per_step):
            rest = t_end - state.t
            if rest <= tiny:
                return state
            new = self._step(state, rest, state.in_contact, element)
            if state.in_contact and new.force < 0.0:
                theta = state.force / (state.force - new.force) if state.force > 0 else 0.0
                if theta * rest > tiny:
                    state = self._piece(state, self._step(state, theta * rest, True, element))
                state = self.release(state, element)
                continue
            if not state.in_contact:
                g1 = self.gap(new, element)
                if g1 >= 0.0:
                    g0 = self.gap(state, element)
                    theta = g0 / (g0 - g1) if g0 < 0 else 0.0
                    if theta * rest > tiny:
                        state = self._piece(state, self._step(state, theta * rest, False, element))
                    state = self.impact(state, element)
                    continue
            return self._piece(state, new)
        self.counters["chatter_steps"] += 1
        return self._piece(state, self._step(state, t_end - state.t, state.in_contact, element))

    def _piece(self, a: State, b: State) -> State:
        """Accept the piece from a to b: add its share of the force integral; return b."""
        self.force_integral += 0.5 * (b.t - a.t) * (a.force + b.force)
        return b

    def run(self, observer=None, progress=None):
        """Integrate from start_x to end_x; ``observer(state)`` is called at every step end."""
        state = self.initial_state()
        n_steps = int(np.ceil(self.t_end / self.dt - 1e-9))
        if observer is not None:
            observer(state)
        scale = 1.0
        for k in range(1, n_steps + 1):
            h = min(self.dt, self.t_end - state.t)
            if h <= 1e-12:
                break
            state = self.advance(state, h)
            self.counters["steps"] += 1
            self.counters["max_slack_droppers"] = max(
                self.counters["max_slack_droppers"], int(state.slack.sum())
            )
            if self._constrained and state.in_contact:
                self.max_constraint_error = max(self.max_constraint_error, abs(self.gap(state)))
            self._check(state, scale)
            if observer is not None:
                observer(state)
            if progress is not None:
                progress(k, n_steps)
        return state

    def _check(self, state: State, scale: float) -> None:
        # a non-finite entry makes the sum non-finite: one pass, no temporary
        if not (
            np.isfinite(state.s.sum()) and np.isfinite(state.y.sum()) and np.isfinite(state.force)
        ):
            raise SimulationError(
                f"numerical blow-up at t = {state.t:.4f} s (x = "
                f"{self.x_start + self.v * state.t:.2f} m): non-finite state; "
                "reduce simulation.time_step"
            )
        if abs(state.y[0]) > 10.0 * scale:
            raise SimulationError(
                f"runaway at t = {state.t:.4f} s: pantograph head {state.y[0]:.2f} m from its "
                "working height; the run is unstable (reduce simulation.time_step)"
            )
