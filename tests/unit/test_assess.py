"""``pantodyn assess``: the speeds through the sweep machinery, the limits applied per speed
and pantograph, ``assessment.json`` (its content) and ``report.html``; bad input is one line
and exit code 2 with nothing written. The report's test in a real browser is
tests/unit/test_report_browser.py."""

from __future__ import annotations

import json
import re

import pytest

from pantodyn import cli
from pantodyn.assess import (
    ASSESSMENT_FILE,
    INCOMPLETE,
    REPORT_FILE,
    ROWS_FILE,
    assessment_of,
    pantograph_statistics,
    pantograph_traces,
    parse_speeds,
    plan_assessment,
    run_assessment,
)
from pantodyn.config import ConfigError, load_config
from pantodyn.limits import load_limits
from pantodyn.report.html import build_html
from pantodyn.standards import STATISTIC_LABELS
from pantodyn.version import __version__

PRESET = "en50318-2002"
#: a tiny line, as tests/unit/test_sweep.py: 3 spans, the middle one analysed, coarse mesh
FAST = (
    "line.spans=3",
    "analysis.spans=[2]",
    "mesh.element_length=2.0",
    "simulation.time_step=2e-3",
)
FAST_SET = [arg for item in FAST for arg in ("--set", item)]
SPEEDS = [250, 300]


def _main(args: list[str]) -> int:
    """``pantodyn ARGS``' exit code (argparse's own errors exit through SystemExit)."""
    try:
        return cli.main(args)
    except SystemExit as exc:
        return exc.code


def _one_line(text: str) -> str:
    lines = [line for line in text.splitlines() if line.strip()]
    assert len(lines) == 1, text
    return lines[0]


@pytest.fixture(scope="module")
def assessed(tmp_path_factory):
    """One small assessment at two speeds on a local cluster (about 15 s)."""
    out = tmp_path_factory.mktemp("assess") / "run"
    assessment = run_assessment(PRESET, SPEEDS, out, overrides=FAST, n_workers=2)
    return out, assessment


# --- speeds ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("spec", "values"),
    [("200:320:7", [200, 220, 240, 260, 280, 300, 320]), ("250,300", [250, 300]), ("275", [275])],
)
def test_speeds_take_the_sweeps_syntax(spec, values):
    assert parse_speeds(spec) == values


@pytest.mark.parametrize(
    ("spec", "needle"),
    [
        ("abc", "'abc' is not a speed"),
        ("0", "0 is not a speed"),
        ("-250,300", "-250 is not a speed"),
        ("250,250", "250 km/h is given more than once"),
        ("200:300", "a range is start:stop:count"),
        ("200:300:0", "a range is start:stop:count"),
        ("250,,300", "empty item"),
        ("true", "True is not a speed"),
        ("nan", "nan is not a speed"),
    ],
)
def test_bad_speeds_are_one_line_naming_the_option(spec, needle):
    with pytest.raises(ConfigError) as info:
        parse_speeds(spec)
    message = str(info.value)
    assert message.startswith(f"--speeds {spec}: ") and needle in message and "\n" not in message


# --- the command line: bad input ------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--speeds", "fast"], "--speeds fast: 'fast' is not a speed"),
        (["--speeds", "250", "--limits", "nope.toml"], "--limits nope.toml: no such file"),
        (["--speeds", "250", "--set", "line.spans=abc"], "line.spans"),
        (["--speeds", "250", "--set", "simulation.speed_kmh=300"], "--set simulation.speed_kmh"),
        (["--speeds", "500"], "--speeds: at 500 km/h:"),
        (["--speeds", "250", "--workers", "0"], "--workers = 0"),
        (["--speeds", "250", "--solver", "euler"], "--solver"),
    ],
)
def test_the_cli_rejects_bad_input_with_one_line_and_exit_2(capsys, tmp_path, args, needle):
    out = tmp_path / "assess"
    rc = _main(["assess", PRESET, *FAST_SET, "-o", str(out), *args])
    assert rc == cli.EXIT_BAD_INPUT
    assert needle in _one_line(capsys.readouterr().err)
    assert not out.exists()


def test_a_bad_limits_file_stops_the_cli_before_anything_runs(capsys, tmp_path):
    limits = tmp_path / "limits.toml"
    limits.write_text("[meta]\nname = 'x'\n", encoding="utf-8")
    out = tmp_path / "assess"
    rc = cli.main(["assess", PRESET, *FAST_SET, "--speeds", "250", "--limits", str(limits)])
    assert rc == cli.EXIT_BAD_INPUT
    assert f"--limits {limits}: meta.title" in _one_line(capsys.readouterr().err)
    assert not out.exists()


def test_the_speeds_run_as_a_sweep_over_the_speed(tmp_path):
    plan = plan_assessment(PRESET, SPEEDS, tmp_path / "a", overrides=FAST)
    assert list(plan.params) == ["simulation.speed_kmh"]
    assert [c.params["simulation.speed_kmh"] for c in plan.cases] == SPEEDS
    assert plan.overrides == FAST and len(plan.to_run) == 2
    assert not (tmp_path / "a").exists()  # planning writes nothing


# --- what an assessment writes --------------------------------------------------------------


def test_assessment_json_holds_every_case_value_limit_and_verdict(assessed):
    out, assessment = assessed
    on_disk = json.loads((out / ASSESSMENT_FILE).read_text("utf-8"))
    assert on_disk["cases"] == assessment["cases"]
    assert on_disk["format"] == "pantodyn-assessment-1"
    assert on_disk["pantodyn_version"] == __version__
    cfg = load_config(PRESET, FAST)
    assert on_disk["config"]["resolved"] == json.loads(cfg.model_dump_json())
    assert re.fullmatch(r"[0-9a-f]{64}", on_disk["config"]["hash"])
    assert on_disk["config"]["overrides"] == list(FAST)
    assert on_disk["solver"]["solver"] == "direct-imex"  # the preset's 'auto', as it ran
    assert on_disk["solver"]["settings"]["time_step_s"] == 2e-3
    assert on_disk["speeds_kmh"] == SPEEDS
    limits = load_limits()
    assert [c["id"] for c in on_disk["limits"]["criteria"]] == [c.id for c in limits.active]
    verdicts = []
    for case, speed in zip(on_disk["cases"], SPEEDS, strict=True):
        assert case["speed_kmh"] == speed and case["status"] == "ok"
        assert (out / case["result"]).is_file()
        assert case["solver_settings"]["speed_m_s"] == pytest.approx(speed / 3.6)
        assert case["case_id"].endswith(case["config_hash"])
        (p,) = case["pantographs"]  # one pantograph until the config has several
        assert p["index"] == 0 and p["offset_m"] == 0.0
        assert set(p["statistics"]) == set(STATISTIC_LABELS)
        assert [r["id"] for r in p["criteria"]] == [c.id for c in limits.active]
        for row in p["criteria"]:
            assert row["verdict"] in ("PASS", "FAIL", "N/A")
            assert row["source"] and row["confidence"]
            if row["verdict"] != "N/A":
                assert row["value"] == p["statistics"][row["statistic"]]
                assert row["lower"] is not None or row["upper"] is not None
        mean = next(r for r in p["criteria"] if r["id"] == "mean-ac-high-speed")
        assert mean["upper"] == pytest.approx(0.00097 * speed**2 + 70)
        verdicts.append(case["verdict"])
    assert on_disk["verdict"] == ("FAIL" if "FAIL" in verdicts else "PASS")
    summary = on_disk["summary"]
    assert summary["n_cases"] == summary["n_run"] == 2 and summary["n_not_run"] == 0
    assert summary["n_pass"] + summary["n_fail"] + summary["n_na"] == 2 * len(limits.active)
    assert (out / REPORT_FILE).is_file() and (out / "results.csv").is_file()
    assert not list(out.glob(".*.tmp"))  # atomic writes leave no temporary file


def test_the_rows_table_has_a_row_per_speed_pantograph_and_criterion(assessed):
    import pandas as pd

    out, assessment = assessed
    table = pd.read_csv(out / ROWS_FILE)
    n = len(load_limits().active)
    assert len(table) == len(SPEEDS) * n
    assert list(table["speed_kmh"]) == [s for s in SPEEDS for _ in range(n)]
    assert set(table["pantograph"]) == {0} and set(table["offset_m"]) == {0.0}
    first = assessment["cases"][0]["pantographs"][0]["criteria"][0]
    row = table.iloc[0]
    assert row["criterion"] == first["id"] and row["verdict"] == first["verdict"]
    assert row["value"] == pytest.approx(first["value"])


def test_a_speed_that_did_not_run_makes_the_assessment_incomplete(assessed):
    out, _ = assessed
    plan = plan_assessment(PRESET, SPEEDS, out, overrides=FAST)
    failed = plan.cases[1].case_id
    plan.records[failed] = {"status": "failed", "error": "the run blew up", "wall_s": 1.0}
    assessment, results = assessment_of(plan, load_limits(), "built-in")
    assert failed not in results
    case = assessment["cases"][1]
    assert case["verdict"] == "NOT RUN" and case["pantographs"] == []
    assert case["error"] == "the run blew up"
    assert assessment["summary"]["n_not_run"] == 1
    # a FAIL stays a FAIL; without one, a speed that did not run leaves the verdict open
    assert assessment["verdict"] == (
        "FAIL" if assessment["cases"][0]["verdict"] == "FAIL" else INCOMPLETE
    )
    plan.records[plan.cases[0].case_id] = {"status": "failed", "error": "again", "wall_s": 1.0}
    assert assessment_of(plan, load_limits(), "built-in")[0]["verdict"] == INCOMPLETE
    text = build_html(assessment, [])
    assert "NOT RUN" in text and "the run blew up" in text


def test_running_again_resumes_and_skips_the_finished_speeds(assessed):
    out, _ = assessed
    plan = plan_assessment(PRESET, [*SPEEDS, 275], out, overrides=FAST)
    assert plan.n_skipped == 2 and [c.params["simulation.speed_kmh"] for c in plan.to_run] == [275]


def test_the_report_is_self_contained(assessed):
    out, assessment = assessed
    text = (out / REPORT_FILE).read_text("utf-8")
    assert "Verdict: " + assessment["verdict"] in text
    assert not re.search(r"""(src|href)\s*=\s*["'](?!data:)""", text)  # nothing to fetch
    assert "<script" not in text
    assert text.count("data:image/png;base64,") == len(SPEEDS) + 2
    assert assessment["config"]["hash"] in text and __version__ in text


def test_the_cli_prints_the_verdicts_and_exits_1_on_a_fail(capsys, assessed):
    out, assessment = assessed
    rc = cli.main(["assess", PRESET, *FAST_SET, "--speeds", "250,300", "-o", str(out), "--json"])
    data = json.loads(capsys.readouterr().out)
    assert data["verdict"] == assessment["verdict"]
    assert rc == (0 if data["verdict"] == "PASS" else cli.EXIT_FAILED)
    assert [c["speed_kmh"] for c in data["cases"]] == SPEEDS
    assert data["summary"]["n_run"] == 2


# --- several pantographs ------------------------------------------------------------------


def test_a_train_is_assessed_per_pantograph(tmp_path, capsys):
    # two pantographs 20 m apart on the tiny line (section 55..110 m; the leading one starts at
    # 20 m, the trailing one at the first support): one verdict table and one force trace each
    out = tmp_path / "train"
    rc = _main(
        ["assess", PRESET, *FAST_SET, "--set", "train.pantograph_offsets=[0.0, 20.0]"]
        + ["--speeds", "250,300", "-o", str(out), "--json", "--workers", "2"]
    )
    printed = capsys.readouterr()
    assert printed.out.startswith("{"), (rc, printed.out[-500:], printed.err[-2000:])
    data = json.loads(printed.out)
    # the workers' notes, each one line, once for the two cases: a train runs the Python loop,
    # and its leading pantograph starts 35 m before the section (alone: 55 m)
    notes = [line for line in printed.err.splitlines() if line.startswith("note:")]
    assert len(notes) == 2, printed.err
    assert sum("single-contact" in n for n in notes) == 1, printed.err
    assert sum("starts 35 m before the analysis section" in n for n in notes) == 1, printed.err
    assert "Warning" not in printed.err, printed.err
    assert rc in (0, cli.EXIT_FAILED)
    case = data["cases"][0]
    assert [p["offset_m"] for p in case["pantographs"]] == [0.0, 20.0]
    values = [[r["value"] for r in p["criteria"]] for p in case["pantographs"]]
    assert values[0] != values[1]  # each its own statistics, not a copy
    saved = json.loads((out / "assessment.json").read_text())["cases"][1]["pantographs"]
    assert [p["offset_m"] for p in saved] == [0.0, 20.0]
    text = (out / "report.html").read_text()
    assert "pantograph 2 (offset 20 m)" in text
    from pantodyn.results import load_result

    result_file = sorted((out / "cases").glob("*/result.nc"))[0]
    result = load_result(result_file)
    traces = pantograph_traces(result)
    assert [t[0] for t in traces] == [0.0, 20.0]
    # each trace runs along its own pantograph's positions: the trailing one 20 m behind
    assert traces[0][1][0] - traces[1][1][0] == pytest.approx(20.0)
    assert pantograph_statistics(result)[1][1] == result.pantographs[1].statistics


def test_the_report_shows_every_pantograph(assessed):
    _, assessment = assessed
    case = assessment["cases"][0]
    second = json.loads(json.dumps(case["pantographs"][0]))
    second.update(index=1, offset_m=40.0)
    case = {**case, "pantographs": [case["pantographs"][0], second]}
    text = build_html({**assessment, "cases": [case]}, [])
    assert "pantograph 2 (offset 40 m)" in text


def test_a_users_limits_file_replaces_the_built_in_one(capsys, tmp_path, assessed):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(assessed[0], out)  # the runs are there: this only re-assesses them
    limits = tmp_path / "mine.toml"
    limits.write_text(
        """
[meta]
name = "mine"
title = "my limits"
system = "AC"

[inputs]
steady_arm_clearance_mm = 1000.0

[[criterion]]
id = "uplift"
statistic = "uplift_max_mm"
label = "uplift at most half the clearance"
systems = ["AC"]
upper = { factor = 0.5, of = "input.steady_arm_clearance_mm" }
source = "my standard"
confidence = "agreed"
""",
        encoding="utf-8",
    )
    args = ["assess", PRESET, *FAST_SET, "--speeds", "250,300", "--limits", str(limits)]
    rc = cli.main([*args, "-o", str(out), "--json"])
    printed = json.loads(capsys.readouterr().out)
    assert rc == 0 and printed["verdict"] == "PASS" and printed["summary"]["n_run"] == 2
    saved = json.loads((out / ASSESSMENT_FILE).read_text("utf-8"))
    assert saved["limits"]["name"] == "mine" and saved["limits"]["label"] == str(limits)
    for case in saved["cases"]:
        (row,) = case["pantographs"][0]["criteria"]
        assert row["id"] == "uplift" and row["upper"] == 500.0 and row["verdict"] == "PASS"
