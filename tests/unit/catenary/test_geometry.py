"""Line geometry: masts, droppers, anchors and the design profile of the contact wire."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from pantodyn.catenary import LineGeometry, line_geometry
from pantodyn.config import load_config

DROPPERS = [4.5 + 5.75 * k for k in range(9)]


def _geom(*overrides):
    """Config and geometry of the EN 50318 preset with overrides."""
    cfg = load_config("en50318-2002", [*overrides, "analysis.spans=[]"])
    return cfg, line_geometry(cfg)


def test_supports_and_droppers_of_a_uniform_line():
    cfg, g = _geom("line.spans=3")
    assert isinstance(g, LineGeometry)
    assert g.n_spans == 3
    assert_allclose(g.support_x, [0.0, 55.0, 110.0, 165.0])
    expected = np.concatenate([j * 55.0 + np.array(DROPPERS) for j in range(3)])
    assert_allclose(g.dropper_x, expected)
    assert_array_equal(g.dropper_span, np.repeat([0, 1, 2], 9))
    assert g.dropper_span.dtype.kind == "i"
    assert g.x_start == 0.0 and g.x_end == 165.0 and g.length == 165.0
    assert g.system_height == cfg.line.system_height == 1.2


def test_variable_span_lengths():
    _, g = _geom(
        "line.spans=3", "line.span_length=[55, 60, 52.5]", "line.dropper_positions=[5, 50]"
    )
    assert_allclose(g.support_x, [0.0, 55.0, 115.0, 167.5])
    assert_allclose(g.dropper_x, [5.0, 50.0, 60.0, 105.0, 120.0, 165.0])
    assert_array_equal(g.dropper_span, [0, 0, 1, 1, 2, 2])
    assert g.length == pytest.approx(167.5)
    # every dropper lies inside its own span
    for x, j in zip(g.dropper_x, g.dropper_span, strict=True):
        assert g.support_x[j] < x < g.support_x[j + 1]


def test_anchor_extension_moves_only_the_ends():
    _, g = _geom("line.spans=2", "ends.extension=12.5")
    assert g.x_start == -12.5 and g.x_end == 122.5
    assert g.length == pytest.approx(135.0)
    assert_allclose(g.support_x, [0.0, 55.0, 110.0])


@pytest.mark.parametrize("sag", [0.055, 0.1, 0.0275])
def test_parabola_between_supports(sag):
    _, g = _geom(
        "line.spans=2",
        f"line.presag.midspan={sag}",
        "line.presag.between='supports'",
    )
    z = g.design_contact_wire_z
    # zero at both ends of each span, the pre-sag below z = 0 at mid-span
    assert_allclose(z(g.support_x), 0.0, atol=1e-15)
    assert_allclose(z([27.5, 82.5]), [-sag, -sag], rtol=1e-14)
    # a parabola: -4 sag s (1 - s)
    s = np.linspace(0.0, 1.0, 41)
    assert_allclose(z(55.0 + 55.0 * s), -4 * sag * s * (1 - s), atol=1e-15)
    assert_allclose(z(13.75), -0.75 * sag)
    # symmetric about mid-span, never above z = 0
    x = np.linspace(0.0, 110.0, 1001)
    assert np.all(z(x) <= 0.0)
    assert_allclose(z(x), z(110.0 - x), atol=1e-15)


def test_parabola_between_end_droppers_is_flat_outside():
    cfg, g = _geom("line.spans=2")  # preset: 55 mm between the first and last dropper
    assert cfg.line.presag.between == "end-droppers"
    sag = cfg.line.presag.midspan
    z = g.design_contact_wire_z
    a, b = DROPPERS[0], DROPPERS[-1]
    for x0 in (0.0, 55.0):
        assert_allclose(z([x0 + a, x0 + b]), 0.0, atol=1e-15)
        assert_allclose(z(x0 + 0.5 * (a + b)), -sag, rtol=1e-14)
        outside = np.concatenate([np.linspace(x0, x0 + a, 20), np.linspace(x0 + b, x0 + 55, 20)])
        assert_array_equal(z(outside), 0.0)
        s = np.linspace(0.0, 1.0, 11)
        assert_allclose(z(x0 + a + (b - a) * s), -4 * sag * s * (1 - s), atol=1e-15)


def test_no_presag_is_flat():
    for overrides in (["line.presag.kind=none"], ["line.presag.midspan=0.0"]):
        _, g = _geom("line.spans=2", *overrides)
        assert g.span_presag == ()
        x = np.linspace(-5.0, 115.0, 301)
        assert_array_equal(g.design_contact_wire_z(x), 0.0)
        assert_array_equal(g.dropper_design_z, 0.0)


def test_presag_is_per_span_for_variable_spans():
    _, g = _geom(
        "line.spans=3",
        "line.span_length=[50, 60, 40]",
        "line.dropper_positions=[5, 35]",
        "line.presag.midspan=0.04",
        "line.presag.between=supports",
    )
    assert g.span_presag == ((0.0, 50.0, 0.04), (50.0, 110.0, 0.04), (110.0, 150.0, 0.04))
    mids = 0.5 * (g.support_x[:-1] + g.support_x[1:])
    assert_allclose(g.design_contact_wire_z(mids), -0.04, rtol=1e-14)
    # 'end-droppers' on the same line: pieces start at each span's own first dropper
    _, g = _geom(
        "line.spans=3",
        "line.span_length=[50, 60, 40]",
        "line.dropper_positions=[5, 35]",
        "line.presag.midspan=0.04",
    )
    assert g.span_presag == ((5.0, 35.0, 0.04), (55.0, 85.0, 0.04), (115.0, 145.0, 0.04))


def test_dropper_design_heights_sample_the_profile():
    _, g = _geom("line.spans=3")
    assert_array_equal(g.dropper_design_z, g.design_contact_wire_z(g.dropper_x))
    # first and last dropper of each span sit on z = 0, the middle one at -midspan
    per_span = g.dropper_design_z.reshape(3, 9)
    assert_allclose(per_span[:, [0, -1]], 0.0, atol=1e-15)
    assert_allclose(per_span[:, 4], -0.055, rtol=1e-14)
    assert np.all(per_span[:, 1:-1] < 0.0)


def test_profile_accepts_scalars_lists_and_2d_arrays():
    _, g = _geom("line.spans=2")
    assert float(g.design_contact_wire_z(27.5)) == pytest.approx(-0.055)
    assert g.design_contact_wire_z([27.5, 0.0]).shape == (2,)
    grid = np.array([[0.0, 27.5], [82.5, 110.0]])
    assert_allclose(g.design_contact_wire_z(grid), [[0.0, -0.055], [-0.055, 0.0]], atol=1e-15)
    # outside the line: flat
    assert_array_equal(g.design_contact_wire_z([-10.0, 500.0]), 0.0)


def test_geometry_is_frozen():
    _, g = _geom("line.spans=2")
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.system_height = 2.0  # type: ignore[misc]
