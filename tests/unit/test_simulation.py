"""The simulate() pipeline and the run/validate/plot commands: inputs, outputs, failures."""

from __future__ import annotations

import json

import numpy as np
import pytest

import pantodyn
from pantodyn.cli import main
from pantodyn.config import ConfigError
from pantodyn.results import load_result
from pantodyn.simulation import simulate

#: one short span, coarse mesh: a run of about a second
TINY = [
    "line.spans=2",
    "analysis.spans=[2]",
    "mesh.element_length=1.0",
    "simulation.time_step=5e-4",
    "simulation.speed_kmh=150",
]


@pytest.fixture(scope="module")
def tiny_result():
    return simulate(pantodyn.load_config("en50318-2002", TINY))


def test_result_carries_config_settings_and_version(tiny_result):
    ds = tiny_result.to_dataset()
    assert "time" in ds.coords and ds["time"].attrs["units"] == "s"
    assert json.loads(ds.attrs["config_json"])["line"]["spans"] == 2
    settings = json.loads(ds.attrs["solver_settings"])
    # the preset's solver is 'auto': the result's config and settings name the one that ran
    assert settings["solver"] == "direct-imex"
    assert json.loads(ds.attrs["config_json"])["simulation"]["solver"] == "direct-imex"
    assert settings["contact_law"] == "compatibility"
    assert ds.attrs["pantodyn_version"] == pantodyn.__version__
    assert set(tiny_result.statistics) == {
        "mean",
        "std",
        "stat_max",
        "stat_min",
        "max",
        "min",
        "uplift_max_mm",
        "loss_pct",
    }


def test_constraint_holds_while_in_contact(tiny_result):
    # after the projection the head sits on the wire to round-off; the drift the projection
    # removed per step is small against the wire's motion (millimetres)
    s = tiny_result.solver_settings
    assert s["max_constraint_error_m"] < 1e-12
    assert s["max_constraint_drift_m"] < 1e-4


def test_settings_record_the_integrator_used(tiny_result):
    s = tiny_result.solver_settings
    assert (s["integrator"], s["hht_alpha"]) == ("hht-alpha", -0.05)  # the preset's
    # derived from alpha: (1 - alpha)^2 / 4 and 1/2 - alpha
    assert s["newmark_beta"] == pytest.approx(1.05**2 / 4, rel=1e-15)
    assert s["newmark_gamma"] == pytest.approx(0.55, rel=1e-15)


def test_hht_alpha_run_records_the_derived_beta_and_gamma(tiny_result):
    cfg = pantodyn.load_config(
        "en50318-2002", TINY + ["simulation.integrator=hht-alpha", "simulation.hht_alpha=-0.1"]
    )
    result = simulate(cfg)
    s = result.solver_settings
    assert (s["integrator"], s["hht_alpha"]) == ("hht-alpha", -0.1)
    # beta = (1 - alpha)^2 / 4, gamma = 1/2 - alpha; the config's newmark_beta/gamma unused
    assert s["newmark_beta"] == pytest.approx(1.1**2 / 4, rel=1e-15)
    assert s["newmark_gamma"] == pytest.approx(0.6, rel=1e-15)
    # the same physics: the mean force within 1 % of the Newmark run's
    assert result.statistics["mean"] == pytest.approx(tiny_result.statistics["mean"], rel=0.01)


def test_rk4_run_records_its_substeps(tiny_result):
    """modal-rk4's settings say how many RK4 sub-steps it ran per time step and the stable step
    they keep to; the Newmark solvers have none."""
    assert tiny_result.solver_settings["rk4_substeps"] is None
    assert tiny_result.solver_settings["rk4_stable_step_s"] is None
    # a 400 Hz basis at 4 ms: beyond RK4's stable step, 2 sub-steps with "auto"
    rk4 = TINY + [
        "simulation.solver=modal-rk4",
        "modal.max_freq=400",
        "simulation.time_step=4e-3",
        "simulation.speed_kmh=50",  # 10 steps per element at 4 ms
        "simulation.compiled=false",  # RK4 has no compiled loop: asked for the Python one
    ]
    s = simulate(pantodyn.load_config("en50318-2002", rk4)).solver_settings
    assert s["integrator"] == "rk4"
    assert s["rk4_stable_step_s"] < 4e-3
    assert s["rk4_substeps"] == int(np.ceil(4e-3 / (0.9 * s["rk4_stable_step_s"]))) == 2
    s3 = simulate(
        pantodyn.load_config("en50318-2002", rk4 + ["simulation.rk4_substeps=3"])
    ).solver_settings
    assert s3["rk4_substeps"] == 3 and s3["rk4_stable_step_s"] == s["rk4_stable_step_s"]


def test_mean_force_is_near_the_static_uplift(tiny_result):
    # the mean contact force equals the uplift (120 N) less the frame spring's share of the
    # mean head height (50 N/m * a few cm) and inertial terms: 5 % is generous at 150 km/h
    assert tiny_result.statistics["mean"] == pytest.approx(120.0, rel=0.05)


@pytest.mark.parametrize(
    "overrides, words",
    [
        (["simulation.speed_kmh=500"], ["simulation.speed_kmh", "500", "wave speed"]),
        (
            ["mesh.element_length=0.25", "simulation.time_step=0.005"],
            ["simulation.time_step", "too coarse"],
        ),
        (["contact_wire.bending_stiffness=0"], ["bending_stiffness", "EI > 0"]),
        (["pantograph.aerodynamic=[0, 0, -500]"], ["never touch"]),
        (["analysis.spans=[7]"], ["analysis.spans", "1..2"]),
        (["simulation.end_x=40"], ["analysis.spans", "not inside the run"]),
        (["simulation.start_x=-5"], ["simulation.start_x", "must lie on the line"]),
    ],
)
def test_bad_runs_get_one_clear_line(overrides, words):
    cfg = pantodyn.load_config("en50318-2002", TINY + overrides)
    with pytest.raises(ConfigError) as err:
        simulate(cfg)
    msg = str(err.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg


def test_rk4_substeps_too_few_for_the_basis_are_reported(capsys, tmp_path):
    """An explicit simulation.rk4_substeps below RK4's stable step on the basis is refused in
    one line (with "auto", the default, the solver sub-steps instead)."""
    code = main(
        [
            "run",
            "en50318-2002",
            *sum((["--set", o] for o in TINY), []),
            "--set",
            "simulation.solver=modal-rk4",
            "--set",
            "modal.max_freq=400",
            "--set",
            "simulation.time_step=0.007",
            "--set",
            "simulation.speed_kmh=50",
            "--set",
            "simulation.rk4_substeps=1",
            "--quiet",
            "-o",
            str(tmp_path / "out"),
        ]
    )
    err = capsys.readouterr().err
    assert code == 1
    assert "simulation.rk4_substeps = 1 is too few" in err and "Traceback" not in err
    assert "needs rk4_substeps >= " in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out" / "result.nc").exists()  # nothing that looks valid


def test_run_writes_result_and_plots_then_plot_redraws(capsys, tmp_path):
    out = tmp_path / "out"
    code = main(
        ["run", "en50318-2002", *sum((["--set", o] for o in TINY), []), "--json", "-o", str(out)]
    )
    assert code == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report["statistics"]) >= {"mean", "std", "loss_pct"}
    res = load_result(out / "result.nc")
    assert res.config.line.spans == 2
    assert np.all(np.diff(res.time) > 0)
    assert sorted(p.name for p in out.glob("*.png")) == [
        "contact_force.png",
        "head_displacement.png",
        "support_uplift.png",
    ]
    redraw = tmp_path / "redraw"
    assert main(["plot", str(out / "result.nc"), "-o", str(redraw)]) == 0
    assert len(list(redraw.glob("*.png"))) == 3


def test_plot_of_a_missing_file_is_one_line(capsys, tmp_path):
    assert main(["plot", str(tmp_path / "nope.nc")]) == 2
    assert "no such results file" in capsys.readouterr().err


def test_validate_rejects_speeds_without_ranges(capsys):
    assert main(["validate", "en50318-2002", "--speeds", "200"]) == 2
    assert "250, 300" in capsys.readouterr().err


def test_a_run_that_is_not_a_whole_number_of_steps_keeps_a_uniform_record():
    # 3 spans of 54 m at 250 km/h with dt = 2 ms: 2.3328 s, not a multiple of dt
    cfg = pantodyn.load_config(
        "chen2017",
        [
            "line.spans=3",
            "analysis.spans=[2]",
            "mesh.element_length=2.0",
            "simulation.time_step=2e-3",
            "simulation.speed_kmh=250",
        ],
    )
    result = simulate(cfg)
    steps = np.diff(result.time)
    assert np.allclose(steps, 2e-3, rtol=1e-9, atol=0.0)
    assert np.isfinite(result.statistics["std"])


@pytest.mark.parametrize(
    ("overrides", "expected"),
    [
        ([], "direct-imex"),
        (["train.pantograph_offsets=[0.0, 200.0]"], "direct-newmark"),
        (["contact.law=penalty"], "direct-newmark"),
        (["contact.formulation=elimination"], "direct-newmark"),
        (["damping.kind=modal"], "direct-newmark"),
        (["simulation.compiled=false"], "direct-newmark"),
        (["simulation.solver=direct-explicit"], "direct-explicit"),
    ],
)
def test_auto_runs_direct_imex_where_it_applies_else_direct_newmark(overrides, expected):
    from pantodyn.simulation import resolve_run

    cfg = pantodyn.load_config("en50318-2002", overrides)
    assert cfg.simulation.solver == ("auto" if "solver" not in str(overrides) else expected)
    assert resolve_run(cfg).simulation.solver == expected
