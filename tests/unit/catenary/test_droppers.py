"""The dropper law: stiff in tension, ``compression_ratio`` times as stiff in compression."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from pantodyn.catenary import dropper_force, dropper_stiffness

KT = 2.0e5


def test_force_in_tension_and_compression():
    e = np.array([-2e-3, -1e-6, 0.0, 1e-6, 3e-3])
    f = dropper_force(e, KT, 0.1)
    assert_allclose(f, [0.1 * KT * -2e-3, 0.1 * KT * -1e-6, 0.0, KT * 1e-6, KT * 3e-3])
    assert f.shape == e.shape


def test_stiffness_in_tension_and_compression():
    e = np.array([-2e-3, -1e-9, 0.0, 1e-9, 3e-3])
    k = dropper_stiffness(e, KT, 0.1)
    assert_allclose(k, [0.1 * KT, 0.1 * KT, KT, KT, KT])
    assert k.shape == e.shape


def test_slack_dropper_carries_no_compression():
    e = np.linspace(-0.01, 0.01, 21)
    f = dropper_force(e, KT, 0.0)
    assert_array_equal(f[e < 0], 0.0)
    assert_allclose(f[e >= 0], KT * e[e >= 0])
    assert_array_equal(dropper_stiffness(e, KT, 0.0)[e < 0], 0.0)


def test_ratio_one_is_a_linear_spring():
    e = np.linspace(-0.01, 0.01, 21)
    assert_allclose(dropper_force(e, KT, 1.0), KT * e)
    assert_array_equal(dropper_stiffness(e, KT, 1.0), KT)


def test_per_dropper_stiffness_arrays():
    e = np.array([1e-3, -1e-3, 2e-3, -2e-3])
    kt = np.array([1e5, 2e5, 3e5, 4e5])
    assert_allclose(dropper_force(e, kt, 0.01), [100.0, -2.0, 600.0, -8.0])
    assert_allclose(dropper_stiffness(e, kt, 0.01), [1e5, 2e3, 3e5, 4e3])


def test_two_dimensional_elongations_keep_their_shape():
    e = np.array([[1e-3, -1e-3], [0.0, 2e-3]])
    assert dropper_force(e, KT, 0.5).shape == (2, 2)
    assert_allclose(dropper_stiffness(e, KT, 0.5), [[KT, 0.5 * KT], [KT, KT]])


def test_scalars_and_lists_are_accepted():
    assert float(dropper_force(1e-3, KT, 0.0)) == pytest.approx(200.0)
    assert float(dropper_force(-1e-3, KT, 0.5)) == pytest.approx(-100.0)
    assert float(dropper_stiffness(-1e-3, KT, 0.5)) == pytest.approx(0.5 * KT)
    assert_allclose(dropper_force([1e-3, -1e-3], KT, 0.5), [200.0, -100.0])
    f = dropper_force([1, -1], 10, 0)  # ints in, floats out
    assert f.dtype == np.float64
    assert_array_equal(f, [10.0, 0.0])


@pytest.mark.parametrize("ratio", [0.0, 0.01, 0.3, 1.0])
def test_stiffness_is_the_slope_of_the_force(ratio):
    """Away from e = 0 the tangent stiffness is the derivative of the force law."""
    e = np.concatenate([np.linspace(-5e-3, -1e-4, 7), np.linspace(1e-4, 5e-3, 7)])
    h = 1e-7
    slope = (dropper_force(e + h, KT, ratio) - dropper_force(e - h, KT, ratio)) / (2 * h)
    assert_allclose(slope, dropper_stiffness(e, KT, ratio), rtol=1e-6, atol=1e-6)


def test_force_is_continuous_and_monotone_through_zero():
    e = np.linspace(-1e-3, 1e-3, 2001)
    f = dropper_force(e, KT, 0.05)
    assert np.all(np.diff(f) >= 0.0)
    assert abs(float(dropper_force(1e-12, KT, 0.05))) < 1e-6
    assert abs(float(dropper_force(-1e-12, KT, 0.05))) < 1e-6
