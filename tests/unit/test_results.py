"""Result: dataset layout, netCDF round trip, atomic write (pantodyn.results)."""

import json
import os

import numpy as np
import pytest
import xarray as xr

import pantodyn
from pantodyn.analysis import (
    STATISTICS_KEYS,
    analysis_window,
    contact_statistics,
    lowpass,
)
from pantodyn.results import Result, load_result

ARRAYS = (
    "time",
    "position",
    "contact_force",
    "contact_force_filtered",
    "contact_impulse",
    "contact_force_step_mean",
    "head_displacement",
    "in_contact",
    "pantograph_displacement",
    "support_uplift",
    "support_x",
)


def synthetic_result(dt: float = 1e-3) -> Result:
    """A run-like record on the EN 50318 line: a smooth force with ripple and a few losses."""
    cfg = pantodyn.load_config("en50318-2002")
    support_x = np.concatenate([[0.0], np.cumsum(cfg.line.span_lengths)])
    speed = cfg.simulation.speed_kmh / 3.6
    time = np.arange(0.0, support_x[-1] / speed, dt)
    position = speed * time
    span = cfg.line.span_lengths[0]
    raw = 115.0 + 30.0 * np.sin(2 * np.pi * position / span) + 15.0 * np.sin(2 * np.pi * 80 * time)
    raw[(position > 300.0) & (position < 300.5)] = 0.0
    in_contact = raw > 0.0
    impulse = np.zeros_like(raw)
    impulse[np.argmax(position >= 300.5)] = 0.05  # the regain's impact [N s]
    step_mean = raw + impulse / dt
    filtered = lowpass(time, step_mean, cfg.analysis.cutoff_hz, cfg.analysis.filter_order)
    head = 0.04 * np.sin(2 * np.pi * position / span) ** 2
    n_masses = len(cfg.pantograph.masses)
    pantograph = np.column_stack([head * 0.5**k for k in range(n_masses)])
    uplift = 0.05 * np.exp(-(((position[:, None] - support_x[None, :]) / 15.0) ** 2))
    window = analysis_window(support_x, cfg.analysis.spans)
    stats = contact_statistics(
        position, raw, filtered, in_contact, uplift, support_x, window, cfg.analysis.loss_threshold
    )
    return Result(
        time=time,
        position=position,
        contact_force=raw,
        contact_force_filtered=filtered,
        contact_impulse=impulse,
        contact_force_step_mean=step_mean,
        head_displacement=head,
        in_contact=in_contact,
        pantograph_displacement=pantograph,
        support_uplift=uplift,
        support_x=support_x,
        statistics=stats,
        config=cfg,
        solver_settings={"name": "synthetic", "time_step": dt, "tolerances": [1e-8, 1e-10]},
        status="ok",
        message="synthetic record for tests",
        counters={"steps": int(time.size - 1), "contact_losses": 1},
    )


@pytest.fixture(scope="module")
def result():
    return synthetic_result()


def test_result_is_frozen_with_readonly_arrays(result):
    with pytest.raises(AttributeError):
        result.status = "changed"
    with pytest.raises(ValueError, match="read-only"):
        result.contact_force[0] = 0.0
    assert result.in_contact.dtype == bool
    assert set(result.statistics) == set(STATISTICS_KEYS)
    assert 0.0 < result.statistics["loss_pct"] < 5.0


def test_result_copies_its_inputs(result):
    force = np.array(result.contact_force)
    copy = result.replace(contact_force=force)
    force[0] = -1.0
    assert copy.contact_force[0] == result.contact_force[0]
    assert force.flags.writeable


def test_result_rejects_bad_shapes(result):
    with pytest.raises(ValueError, match="contact_force"):
        result.replace(contact_force=result.contact_force[:-1])
    with pytest.raises(ValueError, match="support_uplift"):
        result.replace(support_uplift=result.support_uplift[:, :-1])
    with pytest.raises(ValueError, match="in_contact"):
        result.replace(in_contact=np.full(result.time.size, 0.5))
    with pytest.raises(TypeError, match="ModelConfig"):
        result.replace(config={"meta": {}})


def test_dataset_layout(result):
    ds = result.to_dataset()
    assert set(ds.dims) == {"time", "support", "mass"}
    assert ds.sizes["support"] == result.support_x.size
    assert ds.sizes["mass"] == result.pantograph_displacement.shape[1]
    assert ds["position"].dims == ("time",)
    assert ds["support_uplift"].dims == ("time", "support")
    assert ds["pantograph_displacement"].dims == ("time", "mass")
    for name in list(ds.data_vars) + list(ds.coords):
        assert "units" in ds[name].attrs, name
    assert ds["time"].attrs["units"] == "s"
    assert ds["contact_force"].attrs["units"] == "N"
    assert ds["in_contact"].dtype == np.int8
    for key in ("solver_settings", "statistics", "counters", "config_json"):
        json.loads(ds.attrs[key])
    assert ds.attrs["pantodyn_version"] == pantodyn.__version__
    assert ds.attrs["status"] == "ok"
    assert "[line]" in ds.attrs["config_toml"]
    assert ds.attrs["created_utc"].endswith("+00:00")


def test_netcdf_round_trip(result, tmp_path):
    path = result.write_netcdf(tmp_path / "sub" / "run.nc")
    assert path.is_file()
    back = load_result(path)
    for name in ARRAYS:
        a, b = getattr(result, name), getattr(back, name)
        assert a.dtype == b.dtype, name
        np.testing.assert_array_equal(a, b, err_msg=name)
    assert back.config == result.config
    assert back.statistics == result.statistics
    assert back.solver_settings == result.solver_settings
    assert back.counters == result.counters
    assert (back.status, back.message) == (result.status, result.message)
    with xr.open_dataset(path, engine="netcdf4", decode_timedelta=False) as ds:
        assert ds["in_contact"].dtype == np.int8
        assert ds.attrs["config_toml"] == result.to_dataset().attrs["config_toml"]
        assert ds.attrs["pantodyn_version"] == pantodyn.__version__
    assert os.listdir(path.parent) == ["run.nc"]


def test_round_trip_keeps_nan_statistic_and_empty_message(result, tmp_path):
    stats = dict(result.statistics, uplift_max_mm=float("nan"))
    run = result.replace(statistics=stats, message="", status="diverged", counters={})
    back = load_result(run.write_netcdf(tmp_path / "run.nc"))
    assert np.isnan(back.statistics["uplift_max_mm"])
    assert (back.status, back.message, back.counters) == ("diverged", "", {})


def test_load_revalidates_config(result, tmp_path):
    path = tmp_path / "run.nc"
    ds = result.to_dataset()
    data = json.loads(ds.attrs["config_json"])
    data["line"]["spans"] = 0
    ds.attrs["config_json"] = json.dumps(data)
    ds.to_netcdf(path, engine="netcdf4")
    with pytest.raises(pantodyn.ConfigError, match="spans"):
        load_result(path)


def test_failed_write_leaves_old_file_and_no_partial(result, tmp_path, monkeypatch):
    path = tmp_path / "run.nc"
    path.write_bytes(b"previous result")

    real_to_netcdf = xr.Dataset.to_netcdf

    def write_then_fail(self, target, *args, **kwargs):
        real_to_netcdf(self, target, *args, **kwargs)  # the temporary file is written ...
        with open(target, "r+b") as fh:  # ... and truncated, as by a crash mid-write
            fh.truncate(100)
        raise OSError("disk full")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", write_then_fail)
    with pytest.raises(OSError, match="disk full"):
        result.write_netcdf(path)
    assert path.read_bytes() == b"previous result"
    assert os.listdir(tmp_path) == ["run.nc"]


def test_failed_first_write_leaves_nothing(result, tmp_path, monkeypatch):
    def fail(self, *args, **kwargs):
        raise RuntimeError("boom")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", fail)
    with pytest.raises(RuntimeError, match="boom"):
        result.write_netcdf(tmp_path / "run.nc")
    assert os.listdir(tmp_path) == []


def test_file_without_impulses_loads_with_zeros(result, tmp_path):
    """Files written before contact_impulse and contact_force_step_mean existed still load."""
    ds = result.to_dataset().drop_vars(["contact_impulse", "contact_force_step_mean"])
    path = tmp_path / "old.nc"
    ds.to_netcdf(path, engine="netcdf4")
    back = load_result(path)
    assert not np.any(back.contact_impulse)
    np.testing.assert_array_equal(back.contact_force_step_mean, back.contact_force)
    np.testing.assert_array_equal(back.contact_force_filtered, result.contact_force_filtered)
