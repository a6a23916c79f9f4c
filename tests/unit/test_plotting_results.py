"""plot_result writes the three result figures (pantodyn.plotting)."""

import pytest

import pantodyn
from pantodyn.plotting import plot_result

from .test_results import synthetic_result

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def result():
    """A short synthetic record on the EN 50318 line (2 ms samples)."""
    return synthetic_result(2e-3)


def test_plot_result_writes_three_pngs(result, tmp_path):
    paths = plot_result(result, tmp_path / "figs", prefix="run1_")
    names = [p.name for p in paths]
    assert names == [
        "run1_contact_force.png",
        "run1_head_displacement.png",
        "run1_support_uplift.png",
    ]
    for path in paths:
        assert path.stat().st_size > 10_000
        assert path.read_bytes()[:8] == PNG_SIGNATURE
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == sorted(names)  # no temp files


def test_plot_result_other_section_without_statistics(result, tmp_path):
    cfg = pantodyn.load_config("en50318-2002", overrides=["analysis.spans=[3]"])
    bare = result.replace(config=cfg, statistics={})
    paths = plot_result(bare, tmp_path)
    assert [p.name for p in paths][0] == "contact_force.png"
    assert all(p.stat().st_size > 0 for p in paths)
