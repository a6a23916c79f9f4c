"""The checks a run makes before the line is built (``pantodyn.simulation.check_run``, and the
``pantodyn check`` command that makes only them), and inputs that pass them but cannot be
solved: exit 1 with one line, nothing written."""

from __future__ import annotations

import pytest

import pantodyn
from pantodyn import cli
from pantodyn.config import ConfigError
from pantodyn.simulation import (
    LAGRANGE_UNDAMPED_MIN_STEPS,
    MAX_STEPS,
    check_run,
    resolve_run,
)

from .test_cli import COMPRESSION, _assert_one_line_error, run_main

#: a short line, coarse mesh: a run of a few seconds (the blow-up stops it far earlier)
SHORT_RUN = [
    "line.spans=2",
    "analysis.spans=[2]",
    "mesh.element_length=0.25",
    "simulation.time_step=5e-4",
    "simulation.speed_kmh=150",
]


def test_every_preset_passes_the_run_checks(preset):
    check_run(pantodyn.load_config(preset))


def test_the_check_command_builds_nothing_and_says_ok(capsys, preset, monkeypatch):
    def no_build(*args, **kwargs):
        raise AssertionError("check built the line")

    monkeypatch.setattr("pantodyn.simulation.build_catenary", no_build)
    monkeypatch.setattr("pantodyn.fem.build_catenary", no_build)
    rc, out, err = run_main(capsys, "check", preset, "--speed", "250")
    assert (rc, err) == (0, "")
    assert out.startswith(f"ok: {preset} at 250 km/h") and len(out.splitlines()) == 1


# ------------------------------------------------------- known-bad numerics (issue 16 item 2)

#: settings that the strict xfails and the measurements behind LAGRANGE_MIN_DAMPING show to
#: chatter with compatibility contact by a Lagrange multiplier at the presets' 12 steps per
#: element (h = 0.125 m, dt = 0.125 ms, 300 km/h)
CHATTERING = {
    "trapezoidal-hht": ["simulation.hht_alpha=0"],
    "trapezoidal-newmark": ["simulation.integrator=newmark", "simulation.newmark_gamma=0.5"],
    "newmark-gamma-0.52": ["simulation.integrator=newmark", "simulation.newmark_gamma=0.52"],
    "hht-alpha-0.03": ["simulation.hht_alpha=-0.03"],
}


@pytest.mark.parametrize("overrides", CHATTERING.values(), ids=CHATTERING.keys())
def test_a_preset_with_chattering_numerics_is_refused_with_the_measured_reason(preset, overrides):
    cfg = pantodyn.load_config(preset, overrides)
    with pytest.raises(ConfigError) as info:
        check_run(cfg)
    msg = str(info.value)
    assert len(msg.splitlines()) == 1
    field = "simulation.hht_alpha" if "hht" in overrides[0] else "simulation.newmark_gamma"
    assert msg.startswith(field)
    assert "chatter" in msg and "436 times at 10 steps" in msg
    assert "tests/verification/test_dynamics_mass_contact.py" in msg
    assert f"below {LAGRANGE_UNDAMPED_MIN_STEPS} steps per element (here 12;" in msg


@pytest.mark.parametrize(
    "overrides",
    [
        ["simulation.hht_alpha=0", "contact.formulation=elimination"],
        ["simulation.hht_alpha=0", "simulation.time_step=7.5e-5"],  # 20 steps per element
        ["simulation.hht_alpha=0", "contact.law=penalty"],
        ["simulation.hht_alpha=0", "simulation.solver=modal-rk4"],
        ["simulation.hht_alpha=-0.05"],  # the presets' (measured to hold from 10 steps)
        ["simulation.integrator=newmark", "simulation.newmark_gamma=0.55"],
    ],
    ids=["elimination", "20-steps", "penalty", "rk4", "preset-hht", "preset-newmark"],
)
def test_what_was_measured_to_hold_is_accepted(overrides):
    check_run(pantodyn.load_config("en50318-2002", overrides))


# ----------------------------------------------------------- the other checks before the build


@pytest.mark.parametrize(
    "overrides, words",
    [
        (["analysis.cutoff_hz=5000"], ["analysis.cutoff_hz = 5000", "Nyquist", "2500 Hz"]),
        (["simulation.time_step=1e-9"], ["simulation.time_step = 1e-09", f"{MAX_STEPS:.0e}"]),
        (["simulation.speed_kmh=1e-9"], ["simulation.speed_kmh = 1e-09", "steps; at most"]),
        (
            ["simulation.start_x=300", "simulation.end_x=200"],
            ["simulation.end_x = 200", "beyond simulation.start_x = 300"],
        ),
        (["analysis.spans=[4, 6]"], ["analysis.spans = [4, 6]", "not contiguous", "1..10"]),
        (["analysis.spans=[5, 5]"], ["analysis.spans = [5, 5]", "repeats"]),
        (["line.spans=3"], ["analysis.spans = [5, 6]", "1..3", "line.spans = 3"]),
        (
            ["pantograph.aerodynamic=[0, 0, -500]"],
            ["pantograph.aerodynamic = [0.0, 0.0, -500.0]", "never touch"],
        ),
    ],
    ids=["cutoff", "steps", "crawl", "reversed", "gap", "repeat", "short-line", "no-uplift"],
)
def test_runs_that_cannot_be_meaningful_are_refused_in_one_line(overrides, words):
    with pytest.raises(ConfigError) as info:
        resolve_run(
            "en50318-2002" if not overrides else pantodyn.load_config("en50318-2002", overrides)
        )
    msg = str(info.value)
    assert len(msg.splitlines()) == 1
    for w in words:
        assert w in msg, msg


def test_a_gap_in_the_analysis_spans_was_an_internal_error_after_the_build(capsys, tmp_path):
    # before: the build ran (seconds to minutes), then "internal error: ValueError: analysis
    # spans [1, 3] are not contiguous", exit 3; now refused before the build, exit 2
    out = tmp_path / "out"
    rc, stdout, err = run_main(
        capsys,
        "run",
        "en50318-2002",
        "--set",
        "line.spans=3",
        "--set",
        "analysis.spans=[1, 3]",
        "--quiet",
        "-o",
        str(out),
    )
    assert rc == 2 and stdout == ""
    assert "analysis.spans = [1, 3]" in _assert_one_line_error(err)
    assert not out.exists()


def test_validate_with_a_speed_that_is_not_a_number_is_one_line(capsys):
    # before: "internal error: ValueError: cannot convert float NaN to integer", exit 3
    for speeds in ("nan", "inf", "250,nan"):
        rc, _, err = run_main(capsys, "validate", "en50318-2002", "--speeds", speeds, "--quiet")
        assert rc == 2
        assert f"--speeds = '{speeds}'" in _assert_one_line_error(err)


# -------------------------------------------- inputs that pass the checks but cannot be solved


def _run(capsys, tmp_path, *extra):
    out = tmp_path / "out"
    args = ["run", "en50318-2002", "--quiet", "-o", str(out)]
    for item in SHORT_RUN:
        args += ["--set", item]
    rc, stdout, err = run_main(capsys, *args, *extra)
    return rc, stdout, err, out


def test_a_dropper_that_would_need_compression_exits_1_and_writes_nothing(capsys, tmp_path):
    rc, stdout, err, out = _run(capsys, tmp_path, *COMPRESSION)
    assert rc == cli.EXIT_FAILED and stdout == ""
    line = _assert_one_line_error(err)
    assert line.startswith("error: statics: ") and "compression" in line
    assert not out.exists()


def test_a_blow_up_exits_1_and_writes_nothing(capsys, tmp_path):
    """Newmark with beta = 1e-6 (nearly the explicit central difference, stable only for
    omega dt < 2) at 0.5 ms on 0.25 m elements: the top bending modes (omega ~ 5e3 1/s) grow
    and the head runs away within 0.02 s. compiled = false: the Python loop as asked, so no
    note about the compiled one."""
    rc, stdout, err, out = _run(
        capsys,
        tmp_path,
        "--set",
        "simulation.integrator=newmark",
        "--set",
        "simulation.newmark_beta=1e-6",
        "--set",
        "simulation.newmark_gamma=0.5",
        "--set",
        "contact.formulation=elimination",
        "--set",
        "simulation.compiled=false",
    )
    assert rc == cli.EXIT_FAILED and stdout == ""
    line = _assert_one_line_error(err)
    assert line.startswith("error: ") and ("runaway" in line or "blow-up" in line), line
    assert not out.exists()


@pytest.mark.parametrize(
    "extra, needle",
    [
        (["--set", "simulation.time_step=0.002"], "too coarse"),
        (["--speed", "450"], "wave speed"),
        (["--set", "simulation.hht_alpha=0"], "chatter"),
    ],
    ids=["step-too-coarse", "wave-speed", "undamped-lagrange"],
)
def test_run_settings_no_run_can_meet_exit_2_before_the_build(
    capsys, tmp_path, monkeypatch, extra, needle
):
    def no_build(*args, **kwargs):
        raise AssertionError("the line was built")

    monkeypatch.setattr("pantodyn.simulation.build_catenary", no_build)
    rc, stdout, err, out = _run(capsys, tmp_path, *extra)
    assert rc == cli.EXIT_BAD_INPUT and stdout == ""
    assert needle in _assert_one_line_error(err)
    assert not out.exists()
