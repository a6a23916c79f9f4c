"""Parameter sweeps (pantodyn.sweep, ``pantodyn sweep``): parsing, case ids, a real local Dask
cluster, a failing case, and kill-and-resume of the command as a subprocess.

The cases are tiny (3 spans, 2 m elements, 2 ms steps: about 2 s each on a shared core), so a
whole sweep takes seconds; the cluster tests each start their own cluster (about 3 s).
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import pantodyn
from pantodyn import cli
from pantodyn.config import ConfigError, parse_overrides, to_toml
from pantodyn.results import load_result
from pantodyn.simulation import simulate
from pantodyn.sweep import (
    STATISTICS,
    parse_param,
    parse_values,
    plan_sweep,
    read_case,
    run_sweep,
    toml_value,
)

PRESET = "en50318-2002"
#: a tiny line: 3 spans, the middle one analysed, coarse mesh and step (10 steps per element
#: at 300 km/h, the compatibility contact's minimum)
FAST = (
    "line.spans=3",
    "analysis.spans=[2]",
    "mesh.element_length=2.0",
    "simulation.time_step=2e-3",
)
FAST_SET = [arg for item in FAST for arg in ("--set", item)]
UPLIFT = "pantograph.static_uplift_force"
SPEED = "simulation.speed_kmh"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _one_line(err: str) -> str:
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    return lines[0]


def _case_files(out: Path) -> dict[str, dict]:
    return {d.name: read_case(d) for d in sorted((out / "cases").iterdir()) if read_case(d)}


# --- parsing --------------------------------------------------------------------------------


def test_a_range_is_linspace_with_both_ends_and_clean_values():
    values = parse_values("friction.mu", "0.1:0.8:8")
    assert values == [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8]
    np.testing.assert_allclose(values, np.linspace(0.1, 0.8, 8), rtol=1e-12)
    assert parse_values("line.spans", "2:6:3") == [2, 4, 6]
    assert all(isinstance(v, int) for v in parse_values("line.spans", "2:6:3"))
    assert parse_values("line.spans", "2:5:3") == [2.0, 3.5, 5.0]
    assert parse_values("friction.mu", "0.3:0.9:1") == [0.3]


def test_a_list_takes_toml_values_and_bare_strings():
    assert parse_values(SPEED, "250,300") == [250, 300]
    assert parse_values(SPEED, " 250.5 , 3e2 ") == [250.5, 300.0]
    assert parse_values("friction.direction", "opening,closing") == ["opening", "closing"]
    assert parse_values("friction.direction", '"opening"') == ["opening"]
    assert parse_values("analysis.spans", "[2],[2,3]") == [[2], [2, 3]]


@pytest.mark.parametrize(
    "text, needle",
    [
        ("friction.muu=0.1,0.2", "friction has no field 'muu'"),
        ("frictio.mu=0.1", "the config has no field 'frictio'"),
        ("friction=0.1", "is a section"),
        ("friction.mu", "not of the form KEY=SPEC"),
        ("=0.1", "no key"),
        ("friction.mu=", "no values"),
        ("friction.mu=0.1:0.8:0", "count >= 1"),
        ("friction.mu=0.1:0.8:2.5", "count >= 1"),
        ("friction.mu=a:b:3", "a range is start:stop:count"),
        ("friction.mu=0.1:0.8", "a range is start:stop:count"),
        ("friction.mu=0.1,,0.2", "empty item"),
    ],
)
def test_bad_params_are_one_line_config_errors(text, needle):
    with pytest.raises(ConfigError) as info:
        parse_param(text)
    message = str(info.value)
    assert needle in message
    assert "\n" not in message


def test_speed_kmh_is_short_for_simulation_speed_kmh():
    assert parse_param("speed_kmh=250,300") == (SPEED, [250, 300])


@pytest.mark.parametrize(
    "value", [0.1, 0.30000000000000004, 1e-5, 1e20, 3, -2, True, "knuckle-leading", [2, 3], []]
)
def test_a_value_is_written_as_toml_that_reads_back_the_same(value):
    read = parse_overrides([f"k={toml_value(value)}"])["k"]
    assert read == value and type(read) is type(value)


def test_every_case_config_is_validated_before_anything_runs(tmp_path):
    out = tmp_path / "sweep"
    cases = [
        ({UPLIFT: [100, -1]}, {}, f"{UPLIFT} = -1"),
        ({"friction.muu": [0.1]}, {}, "no field 'muu'"),
        ({SPEED: [250, 300], "line.spans": [3, 4, 5]}, {"zip": True}, "equal length"),
        ({SPEED: [250, 250]}, {}, "more than once"),
        ({SPEED: [250], "speed_kmh": [300]}, {}, "given twice"),
        ({SPEED: 250}, {}, "a list of values"),
        ({SPEED: [250]}, {"overrides": ["simulation.speed_kmh=200"]}, "also fixed by --set"),
        ({}, {}, "no parameter"),
    ]
    for params, kwargs, needle in cases:
        with pytest.raises(ConfigError, match=needle):
            plan_sweep(PRESET, params, out, **kwargs)
    with pytest.raises(ConfigError, match="no field 'spanz'"):
        plan_sweep(PRESET, {SPEED: [250]}, out, overrides=["line.spanz=3"])
    assert not out.exists()


def test_case_ids_are_readable_and_do_not_depend_on_the_grid(tmp_path):
    small = plan_sweep(PRESET, {UPLIFT: [100, 140], SPEED: [250]}, tmp_path, overrides=FAST)
    grown = plan_sweep(
        PRESET, {UPLIFT: [100, 120, 140], SPEED: [250, 300]}, tmp_path, overrides=FAST
    )
    ids = [c.case_id for c in small.cases]
    assert ids[0].startswith("static_uplift_force100_speed_kmh250-")
    assert set(ids) <= {c.case_id for c in grown.cases}
    assert len({c.case_id for c in grown.cases}) == 6
    # another model (a changed --set) is another case, never a reused result
    other = plan_sweep(PRESET, {UPLIFT: [100, 140], SPEED: [250]}, tmp_path, overrides=FAST[:-1])
    assert not set(ids) & {c.case_id for c in other.cases}
    assert grown.to_run == grown.cases and grown.n_skipped == 0


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--param", "friction.muu=0.1,0.2"], "friction has no field 'muu'"),
        (["--param", f"{UPLIFT}=100,-5"], f"{UPLIFT} = -5"),
        (["--param", "speed_kmh=250,300", "--param", f"{UPLIFT}=100:140:3", "--zip"], "--zip"),
        (["--param", "speed_kmh=250", "--param", "simulation.speed_kmh=300"], "given twice"),
        (["--param", "speed_kmh=250", "--workers", "0"], "--workers"),
        (["--param", "speed_kmh=250", "--workers", "2", "--scheduler", "tcp://x:1"], "--workers"),
    ],
)
def test_the_cli_rejects_a_bad_sweep_with_one_line_and_exit_2(capsys, tmp_path, args, needle):
    out = tmp_path / "sweep"
    rc = cli.main(["sweep", PRESET, *FAST_SET, "-o", str(out), *args])
    captured = capsys.readouterr()
    assert rc == cli.EXIT_BAD_INPUT
    assert needle in _one_line(captured.err)
    assert not out.exists()


# --- running --------------------------------------------------------------------------------


def test_a_2x2_sweep_on_a_local_cluster(tmp_path):
    out = tmp_path / "sweep"
    calls = []
    table = run_sweep(
        PRESET,
        {UPLIFT: [100, 140], "speed_kmh": [250, 300]},
        out,
        n_workers=2,
        overrides=FAST,
        progress=lambda done, total, record: calls.append((done, total, record["status"])),
    )
    assert calls == [(1, 4, "ok"), (2, 4, "ok"), (3, 4, "ok"), (4, 4, "ok")]
    columns = ["case_id", "status", UPLIFT, SPEED, *STATISTICS, "error", "wall_s"]
    for read in (table, pd.read_csv(out / "results.csv"), pd.read_parquet(out / "results.parquet")):
        assert list(read.columns) == columns
        assert len(read) == 4
        assert list(read["status"]) == ["ok"] * 4
        assert sorted(zip(read[UPLIFT], read[SPEED], strict=True)) == [
            (100, 250),
            (100, 300),
            (140, 250),
            (140, 300),
        ]
        assert np.isfinite(read[list(STATISTICS)].to_numpy(dtype=float)).all()
        assert (read["wall_s"] > 0).all()
    # more uplift, more mean force
    by = table.set_index([UPLIFT, SPEED])
    assert by.loc[(140, 250), "mean"] > by.loc[(100, 250), "mean"]

    definition = json.loads((out / "sweep.json").read_text())
    assert definition["params"] == {UPLIFT: [100, 140], SPEED: [250, 300]}
    assert definition["overrides"] == list(FAST)
    assert [c["case_id"] for c in definition["cases"]] == list(table["case_id"])

    row = table.iloc[1]
    record = json.loads((out / "cases" / row["case_id"] / "case.json").read_text())
    assert record["status"] == "ok" and record["error"] is None
    assert record["params"] == {UPLIFT: 100, SPEED: 300}
    assert record["pantodyn_version"] == pantodyn.__version__
    assert record["statistics"] == {k: row[k] for k in STATISTICS}
    # the same code path as a direct run: identical, not just close
    direct = simulate(pantodyn.load_config(PRESET, record["overrides"]))
    stored = load_result(out / "cases" / row["case_id"] / "result.nc")
    assert direct.statistics == stored.statistics == record["statistics"]
    np.testing.assert_array_equal(direct.contact_force, stored.contact_force)
    np.testing.assert_array_equal(direct.support_uplift, stored.support_uplift)
    assert stored.config == direct.config

    plots = sorted((out / "plots").glob("*.png"))
    assert [p.name for p in plots] == [f"{UPLIFT}.png", f"{SPEED}.png"]
    assert all(p.read_bytes()[:8] == PNG_MAGIC for p in plots)
    assert not list(out.rglob(".*tmp"))


def test_a_modal_sweep_builds_each_lines_basis_once(tmp_path, monkeypatch):
    """The cases of one line share its basis: one task builds it (and the on-disk cache keeps
    it) before the cases run, which load it; a case on another line gets its own."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("PANTODYN_CACHE", "on")  # the workers inherit the environment
    monkeypatch.setenv("PANTODYN_CACHE_DIR", str(cache))
    out = tmp_path / "sweep"
    table = run_sweep(
        PRESET,
        {"speed_kmh": [250, 300], "line.spans": [3, 4]},
        out,
        n_workers=2,
        overrides=[*FAST[1:], "simulation.solver=modal-newmark", "modal.basis=global"]
        + ["modal.max_freq=40"],
        plot=False,
    )
    assert list(table["status"]) == ["ok"] * 4
    # two lines (3 and 4 spans): two bases in the cache, and every case loaded its line's
    assert len(list(cache.glob("modal-basis-*.npz"))) == 2
    for case_id in table["case_id"]:
        settings = load_result(out / "cases" / case_id / "result.nc").solver_settings
        assert settings["basis_from_cache"] is True, case_id


@pytest.fixture
def cluster():
    """A running local Dask cluster, to reach through --scheduler like a remote one."""
    from distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as local:
        yield local


def test_a_failed_case_is_recorded_and_the_others_complete(capsys, tmp_path, cluster):
    out = tmp_path / "sweep"
    # a TOML file as the base: the workers read its copy in the sweep's folder
    line = tmp_path / "line.toml"
    line.write_text(to_toml(pantodyn.load_config(PRESET, FAST)), encoding="utf-8")
    # 500 km/h is above the contact wire's wave speed (438 km/h): the run refuses it
    args = ["sweep", str(line), "--param", "speed_kmh=250,500", "-o", str(out)]
    args += ["--scheduler", cluster.scheduler_address, "--quiet", "--no-plots"]
    rc = cli.main(args)
    stdout = capsys.readouterr().out
    assert rc == cli.EXIT_FAILED
    assert "1 ok, 1 failed" in stdout
    table = pd.read_parquet(out / "results.parquet")
    failed = table[table["status"] == "failed"].iloc[0]
    assert failed[SPEED] == 500
    assert "wave speed" in failed["error"]
    assert np.isnan(failed[list(STATISTICS)].to_numpy(dtype=float)).all()
    record = read_case(out / "cases" / failed["case_id"])
    assert record["status"] == "failed" and "wave speed" in record["error"]
    assert not (out / "cases" / failed["case_id"] / "result.nc").exists()
    ok = table[table["status"] == "ok"].iloc[0]
    assert ok[SPEED] == 250 and math.isfinite(ok["std"])
    assert (out / "base.toml").read_bytes() == line.read_bytes()
    assert json.loads((out / "sweep.json").read_text())["config"] == str(line)

    # again: both skipped (failed too); with --retry-failed only the failed one runs
    assert cli.main(args) == cli.EXIT_FAILED
    assert "skipped 2 cases finished earlier (1 of them failed" in capsys.readouterr().out
    ok_mtime = (out / "cases" / ok["case_id"] / "case.json").stat().st_mtime_ns
    assert cli.main([*args, "--retry-failed"]) == cli.EXIT_FAILED
    stdout = capsys.readouterr().out
    assert "skipped 1 cases finished earlier; 1 to run" in stdout
    assert (out / "cases" / ok["case_id"] / "case.json").stat().st_mtime_ns == ok_mtime


def test_a_killed_sweep_resumes_without_recomputing(tmp_path):
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "pantodyn.cli", "sweep", PRESET, *FAST_SET]
    cmd += ["--param", f"{UPLIFT}=100:130:4", "--param", "speed_kmh=250"]
    cmd += ["--workers", "1", "--quiet", "--no-plots", "-o", str(out)]
    with open(tmp_path / "first.log", "w") as log:
        first = subprocess.Popen(cmd, stdout=log, stderr=log, start_new_session=True)
        try:
            deadline = time.monotonic() + 180
            while not (out / "cases").is_dir() or not any(
                r["status"] == "ok" for r in _case_files(out).values()
            ):
                assert first.poll() is None, (tmp_path / "first.log").read_text()
                assert time.monotonic() < deadline, "no case finished in time"
                time.sleep(0.1)
        finally:
            os.killpg(first.pid, signal.SIGKILL)  # the client, its nanny and its worker
            first.wait()
    finished = _case_files(out)
    assert 1 <= len(finished) < 4
    stamps = {
        case_id: [
            (out / "cases" / case_id / f).stat().st_mtime_ns for f in ("case.json", "result.nc")
        ]
        for case_id in finished
    }
    texts = {case_id: (out / "cases" / case_id / "case.json").read_text() for case_id in finished}

    second = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    assert second.returncode == 0, second.stdout + second.stderr
    assert f"skipped {len(finished)} cases finished earlier; {4 - len(finished)} to run" in (
        second.stdout
    )
    assert "4 cases: 4 ok, 0 failed" in second.stdout
    for case_id, before in stamps.items():
        after = [
            (out / "cases" / case_id / f).stat().st_mtime_ns for f in ("case.json", "result.nc")
        ]
        assert after == before
        assert (out / "cases" / case_id / "case.json").read_text() == texts[case_id]
    table = pd.read_csv(out / "results.csv")
    assert len(table) == 4 and set(table["status"]) == {"ok"}
    assert sorted(table[UPLIFT]) == [100, 110, 120, 130]


def test_sweep_plots_take_categories_zipped_lists_and_skip_failed_cases(tmp_path):
    from pantodyn.plotting import plot_sweep

    rows = [
        {"status": "ok", "contact.law": law, SPEED: speed, **dict.fromkeys(STATISTICS, speed / 3)}
        for law in ("compatibility", "penalty")
        for speed in (250, 300)
    ]
    rows.append({"status": "failed", "contact.law": "penalty", SPEED: 350})
    table = pd.DataFrame(rows)
    paths = plot_sweep(table, ["contact.law", SPEED], tmp_path / "grid", title="t")
    assert [p.name for p in paths] == ["contact.law.png", f"{SPEED}.png"]
    assert all(p.read_bytes()[:8] == PNG_MAGIC for p in paths)
    zipped = plot_sweep(table, [SPEED], tmp_path / "zip", grouped=False)
    assert [p.name for p in zipped] == [f"{SPEED}.png"]
    assert plot_sweep(table[table["status"] == "failed"], [SPEED], tmp_path / "none") == []
    assert not (tmp_path / "none").exists()
