"""Plain-data summaries of statics and modes (the CLI's ``--json`` payload)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import pantodyn
from pantodyn.fem.modes import compute_modes
from pantodyn.summary import modes_summary, statics_summary

STATICS_KEYS = {
    "model",
    "droppers",
    "supports",
    "messenger_sag",
    "max_height_error_m",
    "residual",
    "iterations",
    "total_dropper_tension_n",
}
DROPPER_KEYS = {
    "index",
    "span",
    "x_m",
    "unstretched_length_m",
    "length_m",
    "tension_n",
    "contact_wire_z_m",
    "design_z_m",
    "messenger_z_m",
}
SUPPORT_KEYS = {
    "index",
    "x_m",
    "contact_wire_z_m",
    "messenger_z_m",
    "support_force_n",
    "steady_arm_force_n",
}


def _plain(obj) -> bool:
    """Only JSON's own types (no numpy scalars) all the way down."""
    if isinstance(obj, dict):
        return all(isinstance(k, str) and _plain(v) for k, v in obj.items())
    if isinstance(obj, list):
        return all(_plain(v) for v in obj)
    return obj is None or type(obj) in (bool, int, float, str)


@pytest.fixture(scope="module")
def statics(small_catenary):
    cfg, cat = small_catenary
    return cfg, cat, statics_summary(cat)


def test_statics_summary_keys_and_plain_types(statics):
    _, _, s = statics
    assert set(s) == STATICS_KEYS
    assert _plain(s)
    assert json.loads(json.dumps(s)) == s
    assert all(set(d) == DROPPER_KEYS for d in s["droppers"])
    assert all(set(x) == SUPPORT_KEYS for x in s["supports"])


def test_statics_summary_counts(statics):
    cfg, cat, s = statics
    m = s["model"]
    n_per_span = len(cfg.line.dropper_positions)
    assert m["n_spans"] == cfg.line.spans == 2
    assert m["n_droppers"] == len(s["droppers"]) == 2 * n_per_span
    assert len(s["supports"]) == 3
    assert len(s["messenger_sag"]) == 2
    assert m["length_m"] == pytest.approx(110.0)
    assert m["n_dof"] == cat.n_dof and 0 < m["n_free_dof"] < m["n_dof"]
    assert [d["index"] for d in s["droppers"]] == list(range(2 * n_per_span))
    assert [d["span"] for d in s["droppers"]] == [0] * n_per_span + [1] * n_per_span


def test_droppers_follow_the_geometry(statics):
    cfg, cat, s = statics
    g = cat.geometry
    x = np.array([d["x_m"] for d in s["droppers"]])
    np.testing.assert_allclose(x, g.dropper_x)
    design = np.array([d["design_z_m"] for d in s["droppers"]])
    np.testing.assert_allclose(design, g.design_contact_wire_z(x))
    cw = np.array([d["contact_wire_z_m"] for d in s["droppers"]])
    assert np.max(np.abs(cw - design)) <= s["max_height_error_m"] + 1e-15
    assert s["max_height_error_m"] < 1e-9
    xs = np.array([sup["x_m"] for sup in s["supports"]])
    np.testing.assert_allclose(xs, g.support_x)


def test_dropper_lengths_and_tensions_are_consistent(statics):
    cfg, _, s = statics
    d = s["droppers"]
    tension = np.array([r["tension_n"] for r in d])
    length = np.array([r["length_m"] for r in d])
    cut = np.array([r["unstretched_length_m"] for r in d])
    zm = np.array([r["messenger_z_m"] for r in d])
    zc = np.array([r["contact_wire_z_m"] for r in d])
    assert np.all(tension > 0)
    assert np.all(cut > 0) and np.all(cut < length)
    np.testing.assert_allclose(length, zm - zc, atol=1e-12)
    ea = cfg.droppers.axial_rigidity
    np.testing.assert_allclose(tension, ea * (length - cut) / cut, rtol=1e-9)
    assert s["total_dropper_tension_n"] == pytest.approx(tension.sum(), rel=1e-12)
    # a uniform line, symmetric about its middle mast
    np.testing.assert_allclose(tension, tension[::-1], rtol=1e-8)
    np.testing.assert_allclose(length, length[::-1], rtol=1e-9)


def test_messenger_sag_and_supports(statics):
    cfg, _, s = statics
    H = cfg.line.system_height
    for sag, (a, b) in zip(s["messenger_sag"], [(0.0, 55.0), (55.0, 110.0)], strict=True):
        assert 0.0 < sag["messenger_sag_m"] < H
        assert a < sag["x_lowest_m"] < b
    sags = [x["messenger_sag_m"] for x in s["messenger_sag"]]
    assert sags[0] == pytest.approx(sags[1], rel=1e-9)
    for sup in s["supports"]:
        assert sup["messenger_z_m"] == pytest.approx(H, abs=1e-9)
        assert sup["contact_wire_z_m"] == pytest.approx(0.0, abs=1e-9)
        assert sup["support_force_n"] > 0
    # the middle mast carries both spans
    forces = [sup["support_force_n"] for sup in s["supports"]]
    assert forces[1] > forces[0] and forces[0] == pytest.approx(forces[2], rel=1e-9)


def test_statics_summary_with_a_linear_dropper_law():
    cfg = pantodyn.load_config("chen2017", ["line.spans=2", "analysis.spans=[]"])
    s = statics_summary(pantodyn.build_catenary(cfg))
    d = s["droppers"]
    k = cfg.droppers.tension_stiffness
    for r in d:
        assert r["tension_n"] > 0
        assert r["tension_n"] == pytest.approx(k * (r["length_m"] - r["unstretched_length_m"]))


def test_modes_summary(small_catenary):
    _, cat = small_catenary
    modes = compute_modes(cat, n_modes=5)
    s = modes_summary(cat, modes)
    assert set(s) == {"frequencies_hz", "n_modes", "n_dof", "n_free_dof"}
    assert _plain(s)
    f = s["frequencies_hz"]
    assert s["n_modes"] == len(f) == 5
    assert f == sorted(f) and f[0] > 0
    np.testing.assert_allclose(f, modes.frequencies_hz)
    assert s["n_dof"] == cat.n_dof


def test_modes_summary_below_a_frequency(small_catenary):
    _, cat = small_catenary
    s = modes_summary(cat, compute_modes(cat, max_freq=3.0))
    assert 0 < s["n_modes"] == len(s["frequencies_hz"])
    assert max(s["frequencies_hz"]) < 3.0
