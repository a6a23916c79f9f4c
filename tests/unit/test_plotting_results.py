"""plot_result writes the three result figures (pantodyn.plotting)."""

import numpy as np
import pytest

import pantodyn
from pantodyn.analysis import analysis_window, contact_statistics, lowpass
from pantodyn.plotting import plot_result
from pantodyn.results import Result

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def result():
    """A short synthetic record on the EN 50318 line (2 ms samples)."""
    cfg = pantodyn.load_config("en50318-2002")
    support_x = np.concatenate([[0.0], np.cumsum(cfg.line.span_lengths)])
    speed = cfg.simulation.speed_kmh / 3.6
    time = np.arange(0.0, support_x[-1] / speed, 2e-3)
    position = speed * time
    raw = 115.0 + 30.0 * np.sin(2 * np.pi * position / 55.0) + 10.0 * np.sin(2 * np.pi * 60 * time)
    filtered = lowpass(time, raw, cfg.analysis.cutoff_hz, cfg.analysis.filter_order)
    head = 0.04 * np.sin(np.pi * position / 55.0) ** 2
    uplift = 0.05 * np.exp(-(((position[:, None] - support_x[None, :]) / 15.0) ** 2))
    in_contact = np.ones(time.size, dtype=bool)
    window = analysis_window(support_x, cfg.analysis.spans)
    stats = contact_statistics(position, raw, filtered, in_contact, uplift, support_x, window)
    return Result(
        time=time,
        position=position,
        contact_force=raw,
        contact_force_filtered=filtered,
        head_displacement=head,
        in_contact=in_contact,
        pantograph_displacement=np.column_stack([head, 0.5 * head]),
        support_uplift=uplift,
        support_x=support_x,
        statistics=stats,
        config=cfg,
    )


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
