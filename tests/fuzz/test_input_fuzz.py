"""Fuzzed inputs (hypothesis, derandomized): every invalid config or command line gets exactly
one line on stderr naming the field, the value and what is allowed, exit code 2, no traceback,
and nothing written.

Configs are mutated from every preset (tests/fuzz/strategies.py says how); the command lines
are bad options of every command. Most cases run in-process through ``pantodyn.cli.main``
(about 10 ms each); a sample runs through the installed ``pantodyn`` command in subprocesses
(about a second each). A config that passes every check must not start a long run here: the
in-process runs replace the line's build (the first heavy step of ``run``, ``validate``,
``statics`` and ``modes``) by a stop (`Accepted`); the subprocesses use ``show`` and ``check``,
which build nothing. Figures (cases, wall time) in docs/reliability.md.
"""

from __future__ import annotations

import io
import os
import re
import shutil
import subprocess
import sys
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path
from unittest import mock

import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from pantodyn import cli

from .strategies import PRESETS, Case, config_case, renderings

pytestmark = pytest.mark.fuzz

#: reproducible and bounded: the same cases on every run, no example database, no deadline
#: (the machine may be slow), and the health check on slow data generation off
FUZZ = dict(
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
IN_PROCESS_CONFIGS = 450
IN_PROCESS_ARGUMENTS = 150
SUBPROCESS_CASES = 32

#: words by which an error line says what is allowed
ALLOWED = re.compile(
    r"should|must|allowed|give |needs|at most|at least|unknown|required|too coarse|not inside|"
    r"spans are|choose from|invalid|expected|not of the form|neither|not valid|cannot|no such|"
    r"not UTF-8|is not|would|fields|a range is|no values|given twice|one per",
)


class Accepted(BaseException):
    """The input passed every check and reached the line's build (not caught by main)."""


def _accepted(*args, **kwargs):
    raise Accepted


def run_in_process(case: Case, folder: Path) -> tuple[object, str, str]:
    _write_files(case, folder)
    out, err = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        with (
            mock.patch("pantodyn.simulation.build_catenary", _accepted),
            mock.patch("pantodyn.fem.build_catenary", _accepted),
            redirect_stdout(out),
            redirect_stderr(err),
        ):
            try:
                rc: object = cli.main(list(case.argv))
            except SystemExit as exc:  # argparse
                rc = exc.code
            except Accepted:
                rc = "accepted"
    finally:
        os.chdir(cwd)
    return rc, out.getvalue(), err.getvalue()


def _entry_point() -> str:
    exe = Path(sys.executable).with_name("pantodyn")
    found = str(exe) if exe.exists() else shutil.which("pantodyn")
    assert found, "the pantodyn entry point is not installed next to the test interpreter"
    return found


def run_installed(case: Case, folder: Path) -> tuple[object, str, str]:
    _write_files(case, folder)
    proc = subprocess.run(
        [_entry_point(), *case.argv],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        cwd=folder,
        env={**os.environ, "PANTODYN_DEBUG": ""},
    )
    return proc.returncode, proc.stdout, proc.stderr


def assert_contract(case: Case, rc, out: str, err: str, folder: Path) -> None:
    event(f"{case.argv[0]}: {case.label.split(': ')[-1]}")  # --hypothesis-show-statistics
    event(f"exit {rc}")
    where = f"{case.label}: pantodyn {' '.join(case.argv)}"
    assert "Traceback" not in err, f"{where}\n{err}"
    assert not (folder / "out").exists(), f"{where}: wrote {folder / 'out'}"
    if rc in (0, "accepted"):
        assert not case.certain, f"{where}: accepted an invalid input (exit {rc})"
        return
    lines = err.splitlines()
    assert len(lines) == 1, f"{where}: {len(lines)} lines on stderr:\n{err}"
    line = lines[0]
    assert rc == 2, f"{where}: exit {rc} (not 2): {line}"
    named = [values for fields, values in case.problems if any(f in line for f in fields)]
    assert named, f"{where}: names none of {[f for f, _ in case.problems]}: {line}"
    shown = [
        not values or any(r in line for v in values for r in renderings(v)) for values in named
    ]
    assert any(shown), f"{where}: shows none of the values {named}: {line}"
    assert ALLOWED.search(line), f"{where}: does not say what is allowed: {line}"
    assert out == "" or case.argv[0] in ("show",), f"{where}: printed on stdout: {out[:200]}"


def _write_files(case: Case, folder: Path) -> None:
    for name, text in case.files.items():
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(text.encode("utf-8", "surrogateescape"))


# ------------------------------------------------------------------------ configs, in-process


@settings(max_examples=IN_PROCESS_CONFIGS, **FUZZ)
@given(case=config_case())
def test_mutated_configs_get_one_line_in_process(tmp_path_factory, case):
    folder = tmp_path_factory.mktemp("fuzz")
    rc, out, err = run_in_process(case, folder)
    assert_contract(case, rc, out, err, folder)


# ------------------------------------------------------------------------ bad command lines

NUMBERS = st.one_of(
    st.sampled_from(["nan", "inf", "-inf", "-1", "0", "1e400", "-1e308", "abc", "", "1,2", "[]"]),
    st.floats(allow_nan=False, allow_infinity=False, max_value=0.0).map(repr),
    st.text(alphabet="abcxyz!@#%^&*()=:;,.", min_size=1, max_size=8),
)
PRESET = st.sampled_from(PRESETS)


@st.composite
def bad_arguments(draw) -> Case:
    """A command with one bad option or argument; fields: what the line must name."""
    p = draw(PRESET)
    kind = draw(
        st.sampled_from(
            [
                "speed",
                "solver",
                "contact",
                "set-malformed",
                "set-unknown",
                "max-freq",
                "n-modes",
                "plot-count",
                "speeds",
                "theta",
                "param",
                "workers",
                "unknown-option",
                "unknown-command",
                "config-missing",
                "config-not-toml",
                "config-not-utf8",
                "config-directory",
                "plot-not-a-result",
            ]
        )
    )
    x = draw(NUMBERS)
    files: dict[str, str] = {}
    if kind == "speed":
        command = draw(st.sampled_from(["run", "check"]))
        argv = [command, p, f"--speed={x}", "--quiet", *(["-o", "out"] if command == "run" else [])]
        fields = {"--speed", "simulation.speed_kmh"}
        try:
            value = float(x)
        except ValueError:
            value = x
        certain = not (isinstance(value, float) and 0 < value < 438)  # below every wave speed
        return Case(argv, [(fields, [value])], certain, files, kind)
    if kind in ("solver", "contact"):
        command = draw(st.sampled_from(["run", "check", "validate"]))
        argv = [command, p, f"--{kind}={x}", "--quiet"]
        return Case(argv, [({f"--{kind}"}, [x])], True, files, kind)
    if kind == "set-malformed":
        item = draw(st.sampled_from(["line.spans", "=3", " =3", "", "line.spans 3", ".=1"]))
        argv = [draw(st.sampled_from(["show", "check", "statics"])), p, "--set", item]
        return Case(argv, [({"--set"}, [])], True, files, kind)
    if kind == "set-unknown":
        key = draw(st.sampled_from(["line..spans", "lines.spans", "line.spans.x", "mesh.h"]))
        argv = [draw(st.sampled_from(["show", "check"])), p, "--set", f"{key}=1"]
        return Case(argv, [({"--set", key}, [])], True, files, kind)
    if kind in ("max-freq", "n-modes", "plot-count"):
        extra = ["--plot", "m.png"] if kind == "plot-count" else []
        argv = ["modes", p, f"--{kind}={x}", *extra]
        return Case(argv, [({f"--{kind}"}, [x])], True, files, kind)
    if kind == "speeds":
        argv = ["validate", p, f"--speeds={x}", "--quiet"]
        return Case(argv, [({"--speeds"}, [x])], True, files, kind)
    if kind == "theta":
        spec = draw(st.sampled_from([x, f"{x}:50:5", "10:50:0", "10:50:-3", "10:50:99999999"]))
        return Case(["frame", p, f"--theta={spec}"], [({"--theta"}, [spec])], True, files, kind)
    if kind == "param":
        spec = draw(
            st.sampled_from(
                [
                    f"friction.mu={x}",
                    f"friction.mu={x}:0.8:8",
                    "friction.mu=0.1:0.8:0",
                    "nosuch.key=1,2",
                    "friction.mu=",
                    "=1,2",
                    "friction.mu=5,6",
                ]
            )
        )
        certain = not spec.startswith("friction.mu=") or spec in (
            "friction.mu=0.1:0.8:0",
            "friction.mu=",
            "friction.mu=5,6",
        )
        argv = ["sweep", p, "--param", spec, "-o", "out", "--quiet"]
        return Case(argv, [({"--param"}, [])], certain, files, kind)
    if kind == "workers":
        n = draw(st.integers(-5, 0))
        argv = ["sweep", p, "--param", "friction.mu=0.1,0.2", "--workers", str(n), "-o", "out"]
        return Case(argv, [({"--workers"}, [n])], True, files, kind)
    if kind == "unknown-option":
        opt = "--x-" + draw(st.text(alphabet="abcdefghijklmnop", min_size=1, max_size=8))
        argv = [draw(st.sampled_from(["show", "check", "statics", "run"])), p, opt]
        return Case(argv, [({opt}, [])], True, files, kind)
    if kind == "unknown-command":
        word = "x" + draw(st.text(alphabet="abcdefghijklmnop", min_size=1, max_size=8))
        return Case([word, p], [({word}, [])], True, files, kind)
    if kind == "config-missing":
        name = "no-such-" + draw(st.text(alphabet="abcdef/._-", min_size=1, max_size=10))
        return Case(["show", name], [({name}, [])], True, files, kind)
    if kind == "config-not-toml":
        text = draw(st.sampled_from(["[line", "spans = = 3", "a = [1,", "x", "[line]\nspans=3\n["]))
        files = {"bad.toml": text}
        return Case(["check", "bad.toml"], [({"bad.toml"}, [])], True, files, kind)
    if kind == "config-not-utf8":
        files = {"bad.toml": "\udcff"}  # written with surrogateescape: the byte 0xff
        return Case(["show", "bad.toml"], [({"bad.toml"}, [])], True, files, kind)
    if kind == "config-directory":
        files = {"dir/keep": ""}
        return Case(["show", "dir"], [({"dir"}, [])], True, files, kind)
    files = {"result.nc": draw(st.sampled_from(["", "not netcdf", "CDF\x01garbage"]))}
    return Case(["plot", "result.nc"], [({"result.nc"}, [])], True, files, kind)


@settings(max_examples=IN_PROCESS_ARGUMENTS, **FUZZ)
@given(case=bad_arguments())
def test_bad_command_lines_get_one_line_in_process(tmp_path_factory, case):
    folder = tmp_path_factory.mktemp("args")
    with mock.patch("pantodyn.sweep.run.run_plan", _accepted):
        rc, out, err = run_in_process(case, folder)
    assert_contract(case, rc, out, err, folder)


# ------------------------------------------------------------------------ the installed command


@st.composite
def installed_case(draw) -> Case:
    """A config case through ``show`` or ``check`` (nothing is built), or a bad argument of
    a command that stops before any heavy work."""
    if draw(st.integers(0, 3)) == 0:
        case = draw(bad_arguments())
        assume(case.certain)  # a valid one would start a run or a cluster
        return case
    return draw(config_case(commands_schema=("show", "check"), commands_run=("check",)))


@pytest.mark.slow
@settings(max_examples=SUBPROCESS_CASES, **FUZZ)
@given(case=installed_case())
def test_fuzzed_inputs_through_the_installed_command(tmp_path_factory, case):
    folder = tmp_path_factory.mktemp("installed")
    rc, out, err = run_installed(case, folder)
    assert_contract(case, rc, out, err, folder)
