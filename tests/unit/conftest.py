"""Shared fixtures of the unit tests: presets, short lines, one small built catenary."""

from __future__ import annotations

import pytest

import pantodyn
from pantodyn.config import preset_names

#: Overrides that make any preset a short line, fast to build. ``analysis.spans = []``
#: (the central spans) because the presets' analysis sections name spans of the full line.
SHORT = ("line.spans=2", "analysis.spans=[]")


@pytest.fixture(params=preset_names())
def preset(request) -> str:
    """Each built-in preset name in turn."""
    return request.param


@pytest.fixture
def short_overrides() -> list[str]:
    return list(SHORT)


@pytest.fixture(scope="session")
def small_catenary():
    """The EN 50318 preset cut to two spans, built (statics solved) once per session."""
    cfg = pantodyn.load_config("en50318-2002", list(SHORT))
    return cfg, pantodyn.build_catenary(cfg)
