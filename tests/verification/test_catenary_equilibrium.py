r"""Static equilibrium of whole catenaries (pantodyn.build_catenary).

1. Vertical force balance: the reactions add up to the line's weight,
   :math:`\sum R = -\sum_{w\ DOFs} f_{gravity}`, to round-off. The reactions are, without
   double counting (fem/model.py):

   - ``static.anchor_force`` at the displacement DOFs among ``cat.fixed`` (anchors, and the
     messenger at fixed supports; slope DOFs carry moments, not forces);
   - ``static.support_force`` of the supports whose messenger DOF is *not* constrained (the
     constrained ones, fixed supports and end supports sitting on the anchors, already are
     in ``anchor_force``: ``support_force`` copies them);
   - ``static.steady_arm_force`` (preloaded steady arms; zero for free ones).

   These reported forces are what the springs exert at the static state, preload - k u
   (asserted too: a free steady arm's preload k u_static cancels -k u, and preloaded lines come
   back to their design heights at the masts).
2. The coupled check restores the design contact-wire profile (``max_height_error``) with
   every dropper in tension.
3. A messenger with EI = 0 on fixed supports, loaded by its weight and the dropper forces
   (tension + clamp + half the dropper's weight) is a string: between supports, piecewise
   linear between the droppers plus the parabola of its weight. The C1 element adds its
   known first-order kink error (sqrt 2/24) J h at each kink, which is predicted in closed
   form here too (docs/fem.md).
"""

from __future__ import annotations

import numpy as np
import pytest

import pantodyn
from pantodyn.constants import GRAVITY
from tolerances import (
    HEIGHT_ERROR_ATOL,
    KINK_ORDER_ATOL,
    MESSENGER_STRING_ATOL,
    REACTION_BALANCE_RTOL,
)

from .closed_forms import KINK_DECAY, KINK_ERROR, string_span_sag

#: the presets' analysis sections name spans of their full line; [] (the central spans) also
#: fits the shortened lines used here
CENTRAL_SPANS = ("analysis.spans=[]",)

LINES = {
    "en50318-2002": ("en50318-2002", ()),
    "chen2017": ("chen2017", ()),
    "en50318-2002 fixed supports": ("en50318-2002", ("supports.kind=fixed",)),
    "en50318-2002 ends extended 5 m": ("en50318-2002", ("ends.extension=5",)),
    "en50318-2002 free steady arms": ("en50318-2002", ("steady_arms.mode=free",)),
    # a free steady arm with a spring: its preload k u_static cancels -k u at the static state
    "en50318-2002 free sprung steady arms": (
        "en50318-2002",
        ("steady_arms.mode=free", "steady_arms.stiffness=2000"),
    ),
    "en50318-2002 clamped ends": ("en50318-2002", ("ends.condition=clamped",)),
    "chen2017 fixed supports": ("chen2017", ("supports.kind=fixed",)),
    "chen2017 ends extended 5 m": ("chen2017", ("ends.extension=5",)),
}


def build(preset: str, overrides=()):
    cfg = pantodyn.load_config(preset, overrides=[*CENTRAL_SPANS, *overrides])
    return cfg, pantodyn.build_catenary(cfg)


@pytest.fixture(scope="module", params=list(LINES), ids=list(LINES))
def line(request):
    preset, overrides = LINES[request.param]
    return build(preset, overrides)


def reaction_balance(cat):
    """Total weight [N], sum of vertical reactions [N] and the largest |u| at supports [m]."""
    mesh, static = cat.mesh, cat.static
    nodes = np.arange(mesh.n_nodes)
    w_dofs = np.concatenate([mesh.dof(w, nodes) for w in ("messenger", "contact_wire")])
    weight = -cat.f_gravity[w_dofs].sum()
    fixed_is_w = np.isin(cat.fixed, w_dofs)
    anchors = static.anchor_force[fixed_is_w].sum()
    support_dofs = mesh.dof("messenger", mesh.support_nodes)
    free_support = ~np.isin(support_dofs, cat.fixed)
    supports = static.support_force[free_support].sum()
    steady_arms = static.steady_arm_force.sum()
    arm_dofs = mesh.dof("contact_wire", mesh.support_nodes)
    support_motion = np.abs(static.u[np.concatenate([support_dofs, arm_dofs])]).max()
    return float(weight), float(anchors + supports + steady_arms), float(support_motion)


def test_reactions_carry_the_weight(line):
    _, cat = line
    weight, reactions, _ = reaction_balance(cat)
    assert abs(reactions - weight) <= REACTION_BALANCE_RTOL * weight, (reactions, weight)


def test_reported_support_forces_are_the_spring_forces(line):
    """What the springs exert at the static state, preload - k u, is what static reports:
    support_force at the supports that are not constrained, steady_arm_force at the masts."""
    cfg, cat = line
    mesh, static = cat.mesh, cat.static
    weight, _, support_motion = reaction_balance(cat)
    spring = cat.f_preload - cat.K_ground @ static.u
    support_dofs = mesh.dof("messenger", mesh.support_nodes)
    free_support = ~np.isin(support_dofs, cat.fixed)
    arm_dofs = mesh.dof("contact_wire", mesh.support_nodes)
    atol = REACTION_BALANCE_RTOL * weight
    support_gap = spring[support_dofs][free_support] - static.support_force[free_support]
    assert np.max(np.abs(support_gap), initial=0.0) <= atol  # none free: fixed supports
    assert np.abs(spring[arm_dofs] - static.steady_arm_force).max() <= atol
    if cfg.steady_arms.mode == "preloaded":
        # messenger supports and contact wire back at their design heights at every mast
        assert support_motion <= HEIGHT_ERROR_ATOL


def test_design_profile_restored_with_taut_droppers(line):
    _, cat = line
    assert cat.static.max_height_error <= HEIGHT_ERROR_ATOL
    assert np.all(cat.static.dropper_tension > 0.0)


# --------------------------------------------------------------------------------------------
# The messenger as a string
# --------------------------------------------------------------------------------------------

#: element lengths that divide every dropper interval, so that the mesh is uniform and the
#: closed-form kink correction (derived for a uniform mesh) applies; >= 18 elements between
#: kinks, so their boundary layers do not interact (3 - 2 sqrt 2)^18 = 6e-14
STRING_MESSENGER = {"en50318-2002": 0.25, "chen2017": 0.1875}


def string_messenger(preset: str, element_length: float, spans: int | None = None):
    overrides = [
        "messenger.bending_stiffness=0",
        "supports.kind=fixed",
        f"mesh.element_length={element_length}",
    ]
    if spans is not None:
        overrides.append(f"line.spans={spans}")
    return build(preset, overrides)


def messenger_string_errors(cfg, cat):
    """At the droppers: FE messenger height minus the string closed form (raw), and minus the
    string closed form plus the C1 element's kink error (corrected) [m]; the largest sag [m]."""
    mesh, geom, static = cat.mesh, cat.geometry, cat.static
    h = float(mesh.element_lengths[0])
    assert np.ptp(mesh.element_lengths) < 1e-9, "the kink correction needs a uniform mesh"
    T = cfg.messenger.tension
    q = cfg.messenger.linear_mass * GRAVITY
    d = cfg.droppers
    # downward point forces on the messenger at each dropper
    pull = static.dropper_tension + GRAVITY * (
        d.clamp_mass_messenger + 0.5 * d.linear_mass * static.dropper_length
    )
    xs, xd = geom.support_x, geom.dropper_x
    n_sup = len(xs)
    sag = np.zeros(len(xd))
    slope_start, slope_end = np.zeros(n_sup), np.zeros(n_sup)  # w' just right / left of a mast
    span_of = geom.dropper_span
    for k in range(geom.n_spans):
        inside = span_of == k
        sag[inside], slope_start[k], slope_end[k + 1] = string_span_sag(
            xd[inside], xs[k], xs[k + 1], T, q, xd[inside], -pull[inside]
        )
    # kinks: at each dropper J = pull / T; at each inner (fixed) mast the slope jump; the end
    # masts sit on the anchors (extension 0), where the string's slope is free: no kink
    kink_dropper = KINK_ERROR * h * pull / T
    jump = slope_start - slope_end
    jump[[0, -1]] = 0.0
    offset = _mast_offsets(jump, np.diff(xs), h)
    predicted = np.zeros(len(xd))
    for k in range(geom.n_spans):
        inside = span_of == k
        s = (xd[inside] - xs[k]) / (xs[k + 1] - xs[k])
        predicted[inside] = offset[k] * (1 - s) + offset[k + 1] * s
    # the boundary layers of the kinks, decaying by 3 - 2 sqrt 2 per element
    jd, js = mesh.dropper_nodes, mesh.support_nodes
    predicted += (kink_dropper[None, :] * KINK_DECAY ** np.abs(jd[:, None] - jd[None, :])).sum(1)
    predicted += (-offset[None, :] * KINK_DECAY ** np.abs(jd[:, None] - js[None, :])).sum(1)
    fe = static.u[mesh.dof("messenger", jd)]
    return fe - sag, fe - sag - predicted, float(np.abs(sag).max())


def _mast_offsets(jump, span_lengths, h):
    """Far-field offset of the FE messenger at each mast (0 at the anchors).

    At a constrained node with a slope jump J the C1 element's far field is shifted by
    -(sqrt 2/24) J h; J includes the error field's own slope jump (the offsets of neighbouring
    masts tilt it), hence a small tridiagonal system.
    """
    n = len(jump)
    A = np.eye(n)
    rhs = np.zeros(n)
    c = KINK_ERROR * h
    for s in range(1, n - 1):
        left, right = span_lengths[s - 1], span_lengths[s]
        A[s, s] -= c * (1 / left + 1 / right)
        A[s, s + 1] += c / right
        A[s, s - 1] += c / left
        rhs[s] = -c * jump[s]
    return np.linalg.solve(A, rhs)


@pytest.mark.parametrize("preset", list(STRING_MESSENGER))
def test_messenger_with_no_bending_stiffness_is_a_string(preset):
    cfg, cat = string_messenger(preset, STRING_MESSENGER[preset])
    raw, corrected, largest_sag = messenger_string_errors(cfg, cat)
    assert np.all(cat.static.dropper_tension > 0.0)
    assert np.abs(corrected).max() <= MESSENGER_STRING_ATOL, np.abs(corrected).max()
    # the correction is real: the raw difference is the element's first-order error (mm)
    assert np.abs(raw).max() > 1e3 * MESSENGER_STRING_ATOL


def messenger_kink_order(h=(0.25, 0.125)):
    """Fitted order of max |FE - string| at the droppers (en50318, 3 spans) between two meshes."""
    raw = [
        np.abs(messenger_string_errors(*string_messenger("en50318-2002", hi, spans=3))[0]).max()
        for hi in h
    ]
    return float(np.log(raw[0] / raw[1]) / np.log(h[0] / h[1])), raw


def test_messenger_string_error_is_first_order():
    order, _ = messenger_kink_order()
    assert abs(order - 1.0) <= KINK_ORDER_ATOL, order
