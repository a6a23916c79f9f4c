"""The command-line interface, in-process through ``pantodyn.cli.main`` and as the installed
``pantodyn`` entry point (a few subprocess runs: each costs about a second)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import pantodyn
from pantodyn import cli
from pantodyn.config import load_config, preset_names

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: a short line: fast to build (the presets' analysis spans do not exist on it, hence reset)
SHORT = ["--set", "line.spans=3", "--set", "analysis.spans=[]"]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
STATICS_KEYS = {
    "droppers",
    "supports",
    "messenger_sag",
    "max_height_error_m",
    "residual",
    "iterations",
    "model",
}
#: a pre-sag the droppers could hold only by pushing: statics fails (StaticsError)
COMPRESSION = [
    "--set",
    "line.presag.midspan=2.0",
    "--set",
    "line.presag.between=supports",
]


def _entry_point() -> str:
    exe = Path(sys.executable).with_name("pantodyn")
    if exe.exists():
        return str(exe)
    found = shutil.which("pantodyn")
    assert found, "the pantodyn entry point is not installed next to the test interpreter"
    return found


def run_cli(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run(
        [_entry_point(), *args], capture_output=True, text=True, timeout=timeout, check=False
    )


def run_main(capsys, *args: str) -> tuple[int, str, str]:
    rc = cli.main(list(args))
    out, err = capsys.readouterr()
    return rc, out, err


def _assert_one_line_error(err: str) -> str:
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].strip()
    return lines[0]


def _check_statics(data: dict, n_spans: int = 3) -> None:
    assert STATICS_KEYS <= set(data)
    assert data["model"]["n_spans"] == n_spans
    assert len(data["supports"]) == n_spans + 1
    assert len(data["messenger_sag"]) == n_spans
    assert len(data["droppers"]) == data["model"]["n_droppers"] > 0
    assert all(d["tension_n"] > 0 for d in data["droppers"])
    assert all(0 < d["unstretched_length_m"] < d["length_m"] for d in data["droppers"])
    assert all(s["support_force_n"] > 0 for s in data["supports"])
    assert all(0 < s["messenger_sag_m"] < 2.0 for s in data["messenger_sag"])
    assert 0 <= data["max_height_error_m"] < 1e-9
    assert 0 <= data["residual"] < 1e-6
    assert isinstance(data["iterations"], int) and data["iterations"] >= 0


def _check_png(path: Path) -> None:
    assert path.is_file()
    assert path.read_bytes()[:8] == PNG_MAGIC
    assert path.stat().st_size > 1000


# ============================================================ the installed entry point


def test_entry_point_presets():
    proc = run_cli("presets", "--json")
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)
    assert [r["name"] for r in rows] == preset_names()
    assert all(r["description"] and r["source"] for r in rows)


def test_entry_point_show_is_toml_that_loads_back(tmp_path):
    proc = run_cli("show", "en50318-2002", *SHORT)
    assert proc.returncode == 0, proc.stderr
    tomllib.loads(proc.stdout)
    path = tmp_path / "shown.toml"
    path.write_text(proc.stdout, encoding="utf-8")
    expected = load_config("en50318-2002", ["line.spans=3", "analysis.spans=[]"])
    assert load_config(path).model_dump() == expected.model_dump()


def test_entry_point_statics_json_and_plot(tmp_path):
    png = tmp_path / "statics.png"
    proc = run_cli("statics", "en50318-2002", *SHORT, "--json", "--plot", str(png))
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    _check_statics(data)
    assert data["config"] == "en50318-2002"
    assert Path(data["plot"]) == png
    _check_png(png)


def test_entry_point_modes_json():
    proc = run_cli("modes", "en50318-2002", *SHORT, "--json", "--max-freq", "5")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    f = data["frequencies_hz"]
    assert f and f == sorted(f)
    assert all(0 < x < 5 for x in f)
    assert data["n_modes"] == len(f)
    assert data["max_freq_hz"] == 5.0


@pytest.mark.parametrize(
    "args, code",
    [
        (["statics", "no-such-preset"], 2),
        (["statics", "en50318-2002", *SHORT, "--set", "messenger.tension=-5"], 2),
        (["statics", "en50318-2002", *SHORT, *COMPRESSION], 1),
    ],
    ids=["unknown-preset", "bad-value", "compression"],
)
def test_entry_point_errors_are_one_line(args, code):
    proc = run_cli(*args)
    assert proc.returncode == code, proc.stderr
    _assert_one_line_error(proc.stderr)
    assert proc.stdout == ""


# ================================================================= in-process: main([...])


def test_version(capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.strip() == f"pantodyn {pantodyn.__version__}"


def test_presets(capsys):
    rc, out, err = run_main(capsys, "presets")
    assert rc == 0 and err == ""
    for name in preset_names():
        assert name in out
    rc, out, _ = run_main(capsys, "presets", "--json")
    assert rc == 0
    rows = json.loads(out)
    assert [r["name"] for r in rows] == preset_names()
    assert all(set(r) == {"name", "description", "source"} for r in rows)
    for r in rows:
        assert r["description"] == load_config(r["name"]).meta.description


def test_show_every_preset_loads_back(capsys, preset, tmp_path):
    rc, out, err = run_main(capsys, "show", preset)
    assert rc == 0 and err == ""
    path = tmp_path / f"{preset}.toml"
    path.write_text(out, encoding="utf-8")
    assert load_config(path).model_dump() == load_config(preset).model_dump()


def test_show_applies_overrides(capsys):
    rc, out, _ = run_main(
        capsys,
        "show",
        "chen2017",
        *SHORT,
        "--set",
        "line.presag.kind=parabolic",
        "--set",
        "line.presag.midspan=0.03",
    )
    assert rc == 0
    data = tomllib.loads(out)
    assert data["line"]["spans"] == 3
    assert data["line"]["presag"] == {"kind": "parabolic", "midspan": 0.03, "between": "supports"}
    assert data["analysis"]["spans"] == []


def test_show_reads_a_toml_file(capsys, tmp_path):
    rc, out, _ = run_main(capsys, "show", "benchmark-2015", *SHORT)
    path = tmp_path / "mine.toml"
    path.write_text(out, encoding="utf-8")
    rc, again, err = run_main(capsys, "show", str(path))
    assert rc == 0 and err == ""
    assert again == out


def test_statics_json(capsys, preset):
    rc, out, err = run_main(capsys, "statics", preset, *SHORT, "--json")
    assert rc == 0 and err == ""
    data = json.loads(out)
    _check_statics(data)
    assert data["config"] == preset
    assert data["time_s"] >= 0
    assert data["total_dropper_tension_n"] == pytest.approx(
        sum(d["tension_n"] for d in data["droppers"])
    )


def test_statics_table(capsys):
    rc, out, err = run_main(capsys, "statics", "en50318-2002", *SHORT)
    assert rc == 0 and err == ""
    for text in ("Droppers", "Supports (masts)", "Messenger sag per span [m]", "3 spans"):
        assert text in out
    assert "Largest contact-wire height error" in out
    # units in brackets are printed, not taken for rich markup
    for header in ("x [m]", "tension [N]", "design z [mm]", "messenger z [m]"):
        assert header in out


def test_text_output_prints_names_with_brackets_verbatim(capsys):
    name = "[/]odd [m] name"
    args = ["--set", "line.spans=1", "--set", "analysis.spans=[]", "--set", f"meta.name={name!r}"]
    rc, out, err = run_main(capsys, "modes", "en50318-2002", *args, "--n-modes", "1")
    assert rc == 0 and err == ""
    assert out.startswith(f"{name}: 1 modes")


def test_statics_plot(capsys, tmp_path):
    png = tmp_path / "sub" / "statics.png"  # the folder is created
    rc, out, err = run_main(capsys, "statics", "en50318-2002", *SHORT, "--plot", str(png))
    assert rc == 0 and err == ""
    _check_png(png)
    assert f"plot written to {png}" in out.replace("\n", "")
    assert [p.name for p in png.parent.iterdir()] == ["statics.png"]  # no temporary left


def test_modes_below_a_frequency(capsys):
    rc, out, err = run_main(capsys, "modes", "en50318-2002", *SHORT, "--json", "--max-freq", "5")
    assert rc == 0 and err == ""
    data = json.loads(out)
    f = data["frequencies_hz"]
    assert f == sorted(f) and len(f) == data["n_modes"] > 0
    assert all(0 < x < 5 for x in f)
    assert data["max_freq_hz"] == 5.0
    assert data["n_free_dof"] < data["n_dof"]


def test_modes_default_is_below_20_hz(capsys):
    rc, out, _ = run_main(
        capsys,
        "modes",
        "en50318-2002",
        "--set",
        "line.spans=1",
        "--set",
        "analysis.spans=[]",
        "--json",
    )
    assert rc == 0
    data = json.loads(out)
    assert data["max_freq_hz"] == 20.0
    assert data["frequencies_hz"] and max(data["frequencies_hz"]) < 20.0


def test_modes_n_modes(capsys):
    rc, out, _ = run_main(capsys, "modes", "en50318-2002", *SHORT, "--json", "--n-modes", "6")
    assert rc == 0
    data = json.loads(out)
    assert data["n_modes"] == 6 == len(data["frequencies_hz"])
    assert data["frequencies_hz"] == sorted(data["frequencies_hz"])
    assert data["max_freq_hz"] is None
    # the lowest six are the first six of a wider request
    rc, out, _ = run_main(capsys, "modes", "en50318-2002", *SHORT, "--json", "--max-freq", "5")
    wider = json.loads(out)["frequencies_hz"]
    assert data["frequencies_hz"] == pytest.approx(wider[:6], rel=1e-8)


def test_modes_table_and_plot(capsys, tmp_path):
    png = tmp_path / "modes.png"
    rc, out, err = run_main(
        capsys,
        "modes",
        "chen2017",
        *SHORT,
        "--n-modes",
        "3",
        "--plot",
        str(png),
        "--plot-count",
        "2",
    )
    assert rc == 0 and err == ""
    assert "3 modes lowest 3" in out
    assert "f [Hz]" in out
    _check_png(png)


# --------------------------------------------------------------------------------- bad input

BAD_INPUT = {
    "unknown-preset": (["statics", "no-such-preset"], "no-such-preset"),
    "unknown-file": (["show", "missing/config.toml"], "missing/config.toml"),
    "bad-set-value": (["statics", "en50318-2002", "--set", "line.spans=abc"], "line.spans"),
    "negative-tension": (
        ["show", "en50318-2002", "--set", "messenger.tension=-1"],
        "messenger.tension = -1",
    ),
    "unknown-key": (["statics", "en50318-2002", "--set", "line.foo=1"], "line.foo"),
    "unknown-section": (["show", "en50318-2002", "--set", "wires.tension=1"], "wires"),
    "malformed-set": (["statics", "en50318-2002", "--set", "line.spans"], "line.spans"),
    "negative-max-freq": (["modes", "en50318-2002", *SHORT, "--max-freq", "-1"], "--max-freq"),
    "zero-max-freq": (["modes", "en50318-2002", *SHORT, "--max-freq", "0"], "--max-freq"),
    "nan-max-freq": (["modes", "en50318-2002", *SHORT, "--max-freq", "nan"], "--max-freq"),
    "inf-max-freq": (["modes", "en50318-2002", *SHORT, "--max-freq", "inf"], "--max-freq"),
    "n-modes-0": (["modes", "en50318-2002", *SHORT, "--n-modes", "0"], "--n-modes"),
    "n-modes-negative": (["modes", "en50318-2002", *SHORT, "--n-modes", "-3"], "--n-modes"),
    "n-modes-too-many": (["modes", "en50318-2002", *SHORT, "--n-modes", "100000"], "100000"),
    "plot-count-0": (
        ["modes", "en50318-2002", *SHORT, "--plot", "m.png", "--plot-count", "0"],
        "--plot-count",
    ),
    "plot-no-modes": (
        ["modes", "en50318-2002", *SHORT, "--max-freq", "0.05", "--plot", "m.png"],
        "--plot",
    ),
    "plot-unwritable": (
        ["statics", "en50318-2002", *SHORT, "--plot", "/proc/no/such/dir/x.png"],
        "/proc/no/such/dir/x.png",
    ),
    "no-droppers": (
        ["statics", "en50318-2002", "--set", "line.dropper_positions=[]"],
        "line.dropper_positions",
    ),
}


@pytest.mark.parametrize("args, needle", BAD_INPUT.values(), ids=BAD_INPUT.keys())
def test_bad_input_exits_2_with_one_line(capsys, tmp_path, monkeypatch, args, needle):
    monkeypatch.chdir(tmp_path)
    rc, out, err = run_main(capsys, *args)
    assert rc == cli.EXIT_BAD_INPUT == 2
    line = _assert_one_line_error(err)
    assert needle in line
    assert out == ""
    assert not (tmp_path / "m.png").exists()


@pytest.mark.parametrize(
    "extra, needle",
    [
        (COMPRESSION, "compression"),
        (["--set", "line.system_height=0.01"], "system height"),
    ],
    ids=["dropper-in-compression", "system-height-too-small"],
)
@pytest.mark.parametrize("command", ["statics", "modes"])
def test_a_line_that_cannot_hang_exits_1_with_one_line(capsys, command, extra, needle):
    rc, out, err = run_main(capsys, command, "en50318-2002", *SHORT, *extra)
    assert rc == cli.EXIT_FAILED == 1
    line = _assert_one_line_error(err)
    assert line.startswith("error: statics: ")
    assert needle in line
    assert out == ""


@pytest.mark.parametrize(
    "args",
    [
        [],
        ["simulate", "en50318-2002"],
        ["statics"],
        ["modes", "en50318-2002", "--max-freq", "5", "--n-modes", "3"],
        ["modes", "en50318-2002", "--n-modes", "three"],
        ["show", "en50318-2002", "--json"],
    ],
    ids=["no-command", "unknown-command", "no-config", "exclusive", "not-int", "show-json"],
)
def test_usage_errors_exit_2(capsys, args):
    with pytest.raises(SystemExit) as info:
        cli.main(args)
    assert info.value.code == 2
    _, err = capsys.readouterr()
    # one line, as every bad input: the error, and where the allowed options are listed
    line = _assert_one_line_error(err)
    assert line.startswith("pantodyn") and ": error: " in line and "--help" in line


def test_an_internal_error_is_one_line_unless_debugging(capsys, monkeypatch):
    def broken(args):
        raise RuntimeError("something broke")

    monkeypatch.setitem(cli.COMMANDS, "presets", broken)
    monkeypatch.delenv("PANTODYN_DEBUG", raising=False)
    rc, out, err = run_main(capsys, "presets")
    assert rc == cli.EXIT_INTERNAL == 3
    line = _assert_one_line_error(err)
    assert line.startswith("internal error: RuntimeError: something broke")
    assert "PANTODYN_DEBUG=1" in line and out == ""
    monkeypatch.setenv("PANTODYN_DEBUG", "1")
    with pytest.raises(RuntimeError, match="something broke"):
        cli.main(["presets"])


def test_a_broken_pipe_is_quiet(capsys, monkeypatch):
    def piped(args):
        raise BrokenPipeError

    monkeypatch.setitem(cli.COMMANDS, "presets", piped)
    rc, out, err = run_main(capsys, "presets")
    assert (rc, out, err) == (0, "", "")
