"""Faults injected into real processes (issue 16 item 3): each test runs the command line
(``python -m pantodyn.cli``) in subprocesses and kills them, fills their disk or takes their
permissions away, then checks what is on disk and that the same command completes after.

- a Dask worker killed (SIGKILL) in the middle of a case, in its result write;
- ``pantodyn run`` and a whole sweep killed in a result write: no partial file;
- a second sweep on a folder refused while the first runs; the lock of a killed one not stuck;
- no space (a small tmpfs) and no permission (a read-only folder) for the output;
- a read-only install with no writable cache for the compiled loop.

The moment of a kill is an event, not a delay: the test-only hook of
:func:`pantodyn._files.write_atomic` (``PANTODYN_TEST_PAUSE_IN_WRITE``) stops the first write
of a file named ``result.nc`` between its temporary file and the rename, and says so in a
marker file holding the writer's PID. Every wait has a generous timeout and fails with the
process's output. As root, permission bits bind a process only without the capabilities
that override them: the processes that must meet a read-only folder run under
``setpriv`` without CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH and CAP_FOWNER (so the kernel
refuses their writes, with EACCES, as it would a user's); the tmpfs needs root (mount).

The lines are tiny (3 spans, 2 m elements, 2 ms steps: a case is a few seconds); figures in
docs/reliability.md.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pandas as pd
import pytest

import pantodyn
from pantodyn.results import load_result
from pantodyn.simulation import simulate
from pantodyn.sweep import plan_sweep, read_case

pytestmark = pytest.mark.faults

PRESET = "en50318-2002"
FAST = (
    "line.spans=3",
    "analysis.spans=[2]",
    "mesh.element_length=2.0",
    "simulation.time_step=2e-3",
)
FAST_SET = [arg for item in FAST for arg in ("--set", item)]
UPLIFT = "pantograph.static_uplift_force"
SPEED = "simulation.speed_kmh"
PANTODYN = [sys.executable, "-m", "pantodyn.cli"]
#: generous: a loaded two-core machine; the first run after an install compiles the loop
TIMEOUT = 400
ROOT = os.geteuid() == 0
SRC = Path(pantodyn.__file__).resolve().parent


def _sweep_cmd(out: Path, uplifts: str, workers: int = 1) -> list[str]:
    return [
        *PANTODYN,
        "sweep",
        PRESET,
        *FAST_SET,
        "--param",
        f"{UPLIFT}={uplifts}",
        "--param",
        "speed_kmh=250",
        "--workers",
        str(workers),
        "--quiet",
        "--no-plots",
        "-o",
        str(out),
    ]


def _run_cmd(out: Path, *extra: str) -> list[str]:
    return [*PANTODYN, "run", PRESET, *FAST_SET, *extra, "--quiet", "--no-plots", "-o", str(out)]


def _pausing(marker: Path, of: str = "result.nc") -> dict[str, str]:
    """The environment that stops the first write of a ``result.nc`` (a path ending with
    ``of``) before its rename."""
    return {
        **os.environ,
        "PANTODYN_TEST_PAUSE_IN_WRITE": str(marker),
        "PANTODYN_TEST_PAUSE_WRITE_OF": of,
    }


class Started:
    """A command started in a session of its own, its output in a log; killed on the way out."""

    def __init__(self, cmd: list[str], log: Path, env: dict[str, str] | None = None):
        self.log = log
        with open(log, "w") as out:
            self.proc = subprocess.Popen(
                cmd, stdout=out, stderr=subprocess.STDOUT, env=env, start_new_session=True
            )
        self.pid = self.proc.pid

    def output(self) -> str:
        return self.log.read_text()

    def wait_for(self, what: str, ready: Callable[[], bool], timeout: float = TIMEOUT) -> None:
        """Wait until ``ready()``; fail at once if the process ends first."""
        deadline = time.monotonic() + timeout
        while not ready():
            assert self.proc.poll() is None, f"ended before {what}:\n{self.output()}"
            assert time.monotonic() < deadline, f"no {what} in {timeout} s:\n{self.output()}"
            time.sleep(0.05)

    def paused(self, marker: Path) -> tuple[int, Path]:
        """Wait for the hook's marker: (PID of the paused writer, its temporary file)."""
        self.wait_for("paused write", lambda: marker.is_file() and marker.read_text()[-1:] == "\n")
        pid, tmp = marker.read_text().split()
        return int(pid), Path(tmp)

    def kill_all(self) -> None:
        """SIGKILL the process and every process of its session (nannies, workers)."""
        try:
            os.killpg(self.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.proc.wait(timeout=60)

    def finish(self, timeout: float = TIMEOUT) -> int:
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.kill_all()
            raise AssertionError(f"did not finish in {timeout} s:\n{self.output()}") from None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.proc.poll() is None:
            self.kill_all()


def _run(cmd, timeout=TIMEOUT, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(
        cmd, capture_output=True, text=True, timeout=timeout, check=False, **kwargs
    )


def _one_line(err: str) -> str:
    assert "Traceback" not in err, err
    lines = err.splitlines()
    assert len(lines) == 1, err
    return lines[0]


def _temp_files(folder: Path) -> list[Path]:
    """Files a writer left half done (write_atomic's temporary files: ``.NAME-XXXX...tmp``)."""
    return sorted(p for p in folder.rglob(".*") if p.name.endswith("tmp"))


def _cases(out: Path) -> dict[str, dict]:
    folders = sorted((out / "cases").iterdir()) if (out / "cases").is_dir() else []
    return {d.name: read_case(d) for d in folders if read_case(d) is not None}


def _stamps(out: Path, case_ids) -> dict[str, tuple]:
    return {
        c: tuple((out / "cases" / c / f).stat().st_mtime_ns for f in ("case.json", "result.nc"))
        for c in case_ids
    }


def _check_complete(out: Path, n: int) -> pd.DataFrame:
    """Every case of the sweep once, ok, with its result; no temporary file anywhere."""
    table = pd.read_csv(out / "results.csv")
    defined = [c["case_id"] for c in json.loads((out / "sweep.json").read_text())["cases"]]
    assert list(table["case_id"]) == defined and len(set(defined)) == n
    assert set(table["status"]) == {"ok"}
    cases = _cases(out)
    assert sorted(cases) == sorted(defined)
    for case_id, record in cases.items():
        assert record["status"] == "ok"
        stored = load_result(out / "cases" / case_id / "result.nc")
        assert stored.statistics == record["statistics"]
    assert _temp_files(out) == []
    return table


# --- killed processes --------------------------------------------------------------------------


@pytest.mark.parametrize("allowed_failures", [None, "0"], ids=["dask-retries", "KilledWorker"])
def test_a_worker_killed_in_a_case_the_sweep_still_finishes_every_case_once(
    tmp_path, allowed_failures
):
    """SIGKILL one of two workers while it writes a case's result. With Dask's defaults the
    scheduler gives the case to a worker again (up to 3 deaths); told to give up at the first
    (allowed-failures 0), the task ends in KilledWorker and the sweep runs the case again."""
    out, marker = tmp_path / "sweep", tmp_path / "paused"
    env = _pausing(marker)
    if allowed_failures is not None:
        env["DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES"] = allowed_failures
    with Started(_sweep_cmd(out, "100:130:4", workers=2), tmp_path / "log", env) as sweep:
        pid, tmp = sweep.paused(marker)
        assert pid != sweep.pid  # a worker, a child of the sweep
        assert tmp.parent.parent == out / "cases" and tmp.is_file()
        victim = tmp.parent.name
        before = _cases(out)  # the cases finished before the kill
        stamps = _stamps(out, before)
        os.kill(pid, signal.SIGKILL)
        assert sweep.finish() == 0, sweep.output()
        log = sweep.output()
    assert victim not in before
    assert "4 cases: 4 ok, 0 failed (4 run now, 0 skipped)" in log
    # KilledWorker: one note per case the dead worker had (the one it ran, perhaps one queued
    # there); Dask's own retries: nothing to say
    notes = [line for line in log.splitlines() if line.startswith("note:")]
    retried = [n.removeprefix("note: case ").split(":")[0] for n in notes]
    if allowed_failures is None:
        assert notes == [], log
    else:
        assert victim in retried and len(set(retried)) == len(retried), log
    assert "Traceback" not in log and "distributed" not in log, log
    _check_complete(out, 4)
    assert _stamps(out, before) == stamps  # nothing finished was written again


def test_a_run_killed_in_its_result_write_leaves_no_partial_file(tmp_path):
    out, marker = tmp_path / "out", tmp_path / "paused"
    # killed in the write of a first result: no result.nc, only the temporary file
    with Started(_run_cmd(out), tmp_path / "log1", _pausing(marker)) as run:
        pid, tmp = run.paused(marker)
        assert pid == run.pid
        run.kill_all()
    assert not (out / "result.nc").exists()
    assert _temp_files(out) == [tmp]  # hidden, named *.tmp: nothing takes it for a result
    # the same command again: the result, and the killed writer's temporary file removed
    again = _run(_run_cmd(out))
    assert again.returncode == 0, again.stderr
    assert _temp_files(out) == []
    first = (out / "result.nc").read_bytes()
    expected = simulate(pantodyn.load_config(PRESET, FAST)).statistics
    assert load_result(out / "result.nc").statistics == expected
    # killed while replacing it by another run's: the old file, whole
    marker.unlink()
    other = _run_cmd(out, "--set", f"{UPLIFT}=140")
    with Started(other, tmp_path / "log2", _pausing(marker)) as run:
        run.paused(marker)
        run.kill_all()
    assert (out / "result.nc").read_bytes() == first
    assert len(_temp_files(out)) == 1


def test_a_sweep_killed_in_a_write_locks_its_folder_until_then_and_resumes(tmp_path):
    """While a sweep runs, a second one on its folder is refused with one line naming the lock
    and the PID; the first is killed (SIGKILL, its whole session) in a case's result write;
    then the lock it leaves is free, and the same command completes what is missing."""
    out, marker = tmp_path / "sweep", tmp_path / "paused"
    cmd = _sweep_cmd(out, "100:130:4")
    # paused in the last case of the grid: the one worker has likely finished others before
    last = plan_sweep(PRESET, {UPLIFT: [130], SPEED: [250]}, out, overrides=FAST).cases[0]
    with Started(cmd, tmp_path / "log", _pausing(marker, f"{last.case_id}/result.nc")) as first:
        _, tmp = first.paused(marker)
        assert tmp.parent.name == last.case_id
        second = _run(cmd, timeout=120)
        assert second.returncode == 1
        line = _one_line(second.stderr)
        lock = out / "sweep.lock"
        assert line == (
            f"error: {lock} is held by PID {first.pid} on {socket.gethostname()}: another "
            "sweep is running in this folder (wait for it to finish, or give another -o)"
        )
        finished = _cases(out)
        stamps = _stamps(out, finished)
        first.kill_all()
    # no partial file a later run would take for a result: the killed case has neither file
    victim = out / "cases" / tmp.parent.name
    assert not (victim / "result.nc").exists() and not (victim / "case.json").exists()
    assert read_case(victim) is None
    assert tmp.is_file() and lock.is_file()  # the temporary file, the lock's file: left over
    again = _run(cmd)
    assert again.returncode == 0, again.stdout + again.stderr
    n = len(finished)
    assert n < 4 and (f"skipped {n} cases finished earlier; {4 - n} to run" in again.stdout) == (
        n > 0
    )
    assert "4 cases: 4 ok, 0 failed" in again.stdout
    _check_complete(out, 4)
    assert _stamps(out, finished) == stamps


# --- no space, no permission ------------------------------------------------------------------


@pytest.fixture
def small_disk(tmp_path):
    """A 4 MB tmpfs (root), unmounted after."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if not ROOT or not shutil.which("mount"):
        pytest.skip("a tmpfs needs root and mount")
    mounted = _run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(disk)], timeout=30)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs (needs root): {mounted.stderr.strip()}")
    try:
        yield disk
    finally:
        _run(["umount", "-l", str(disk)], timeout=30)


def _fill(disk: Path, leave: int) -> Path:
    """Fill ``disk`` up to ``leave`` bytes free; the filler file."""
    filler = disk / "filler"
    with open(filler, "wb", buffering=0) as f:
        try:
            while f.write(b"\0" * 65536):
                pass
        except OSError:  # full
            pass
    os.truncate(filler, max(filler.stat().st_size - leave, 0))
    return filler


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def test_no_space_for_the_output_is_one_line_and_keeps_earlier_results(small_disk):
    out = small_disk / "sweep"
    first = _run(_sweep_cmd(out, "100,110"))
    assert first.returncode == 0, first.stdout + first.stderr
    run_out = small_disk / "run"
    assert _run(_run_cmd(run_out)).returncode == 0
    kept = {**_files(out), **{f"run/{k}": v for k, v in _files(run_out).items()}}
    filler = _fill(small_disk, leave=48 * 1024)  # the tables fit, a result does not
    grown = _run(_sweep_cmd(out, "100,110,120"))
    assert grown.returncode == 1
    line = _one_line(grown.stderr)
    # netCDF's own words after "NetCDF:" depend on which write the full disk refused (the
    # file's attributes hold the resolved config: "HDF error", "Can't open HDF5 attribute")
    assert line.startswith(f"error: cannot write {out / 'cases'}/") and re.search(
        r"/result\.nc: No space left on device \(RuntimeError: NetCDF: [^()]+\)$", line
    ), line
    assert len(_cases(out)) == 2 and _temp_files(out) == []  # the new case: no record
    assert {k: v for k, v in _files(out).items() if k.startswith("cases/")} == {
        k: v for k, v in kept.items() if k.startswith("cases/")
    }
    assert list(pd.read_csv(out / "results.csv")["status"]) == ["ok", "ok"]
    run = _run(_run_cmd(run_out, "--set", f"{UPLIFT}=140"))
    assert run.returncode == 1
    assert _one_line(run.stderr).startswith(f"error: cannot write {run_out / 'result.nc'}: ")
    assert _files(run_out) == {k[4:]: v for k, v in kept.items() if k.startswith("run/")}
    # with space again, the same command completes the sweep
    filler.unlink()
    again = _run(_sweep_cmd(out, "100,110,120"))
    assert again.returncode == 0, again.stdout + again.stderr
    assert "skipped 2 cases finished earlier; 1 to run" in again.stdout
    _check_complete(out, 3)


def _without_override() -> list[str]:
    """The prefix that makes a root process meet permission bits like a user (nothing as a
    user, who meets them anyway)."""
    if not ROOT:
        return []
    setpriv = shutil.which("setpriv")
    assert setpriv, "setpriv (util-linux) is needed to run a process as root without overrides"
    caps = "-dac_override,-dac_read_search,-fowner,-linux_immutable"
    return [setpriv, "--inh-caps=-all", f"--bounding-set={caps}", "--"]


def _read_only(folder: Path) -> None:
    for path in [folder, *folder.rglob("*")]:
        path.chmod(0o555 if path.is_dir() else 0o444)


def _writable(folder: Path) -> None:
    for path in [folder, *folder.rglob("*")]:
        path.chmod(0o755 if path.is_dir() else 0o644)


def test_no_permission_for_the_output_is_one_line_and_keeps_earlier_results(tmp_path):
    out, run_out = tmp_path / "sweep", tmp_path / "run"
    first = _run(_sweep_cmd(out, "100,110"))
    assert first.returncode == 0, first.stdout + first.stderr
    assert _run(_run_cmd(run_out)).returncode == 0
    kept, kept_run = _files(out), _files(run_out)
    _read_only(out)
    _read_only(run_out)
    try:
        grown = _run([*_without_override(), *_sweep_cmd(out, "100,110,120")])
        assert grown.returncode == 1
        line = _one_line(grown.stderr)
        assert line == f"error: cannot write {out / 'sweep.lock'}: Permission denied"
        run = _run([*_without_override(), *_run_cmd(run_out, "--set", f"{UPLIFT}=140")])
        assert run.returncode == 1
        assert _one_line(run.stderr) == (
            f"error: cannot write {run_out / 'result.nc'}: Permission denied"
        )
    finally:
        _writable(out)
        _writable(run_out)
    assert _files(out) == kept and _files(run_out) == kept_run


# --- a read-only install ------------------------------------------------------------------------


@pytest.mark.slow
def test_a_read_only_install_without_a_writable_cache_still_runs(tmp_path):
    """The package copied to a read-only folder (and imported from there), the user cache
    read-only too: numba finds nowhere to cache the compiled loop, which then compiles in
    memory (about half a minute, on every run) with one note, and the run is the same."""
    install, home, out = tmp_path / "install", tmp_path / "home", tmp_path / "out"
    shutil.copytree(SRC, install / "pantodyn", ignore=shutil.ignore_patterns("__pycache__"))
    home.mkdir()
    _read_only(install)
    _read_only(home)
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(PYTHONPATH=str(install), HOME=str(home), XDG_CACHE_HOME=str(home / ".cache"))
    probe = (
        "import pantodyn, pathlib; print(pantodyn.__file__)\n"
        "try:\n    (pathlib.Path(pantodyn.__file__).parent / 'x').write_text('x')\n"
        "except OSError as exc:\n    print(type(exc).__name__)\n"
    )
    try:
        seen = _run([*_without_override(), sys.executable, "-c", probe], env=env, cwd=tmp_path)
        assert seen.stdout.split() == [str(install / "pantodyn" / "__init__.py"), "PermissionError"]
        cmd = [*PANTODYN, "run", PRESET, *FAST_SET, "--no-plots", "-o", str(out)]
        run = _run([*_without_override(), *cmd], env=env, cwd=tmp_path)
    finally:
        _writable(install)
        _writable(home)
    assert run.returncode == 0, run.stderr
    notes = [line for line in run.stderr.splitlines() if line.strip()]  # no "first run" note
    assert len(notes) == 1, run.stderr
    assert notes[0].startswith("note: no writable folder for the compiled time loop's cache"), notes
    assert not list(install.rglob("*.nbi")) and not list(home.rglob("*"))
    expected = simulate(pantodyn.load_config(PRESET, FAST))
    stored = load_result(out / "result.nc")
    assert stored.statistics == expected.statistics
    assert stored.solver_settings["time_loop"] == "compiled"
