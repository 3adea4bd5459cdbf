"""Runs that fail on one rank of two: the run ends on both, with its history.

Faults are injected by a driver (`DRIVER`) that runs `lce run` in a subprocess
after replacing a method of `lce_core.run.runner.Run` (or `Path.replace`) by
one that raises, exits or waits where the test needs it: the code under test
carries no hook of its own.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import xarray as xr
from conftest import mpirun

from lce_core.run.runner import EXIT_FAILED

ROOT = Path(__file__).resolve().parent.parent
CASE = ROOT / "config" / "cases" / "freedericksz-published.yaml"
SETS = {"loading.steps": 10, "loading.phi_max": 1000.0, "output.checkpoint_every": 2}

DRIVER = r"""
import json, os, sys, time
from pathlib import Path

import dolfinx_solver  # noqa: F401  (before dolfinx and petsc4py)

from lce_core.run import runner, together

spec = json.loads(sys.argv[1])
Run = runner.Run
if "grace" in spec:
    together.GRACE = spec["grace"]
if "raise" in spec:  # [method, step, rank]: a RuntimeError on one rank
    where, at, rank = spec["raise"]

    def fault(run, step):
        if run.comm.rank == rank and step == at:
            raise RuntimeError(f"injected fault at step {step} on rank {rank}")

    if where == "converge":  # before the step's first collective operation
        def converge(self, dt, _original=Run.converge):
            fault(self, self.steps + 1)
            return _original(self, dt)

        Run.converge = converge
    else:  # "check": after the step's last one
        def check(self, _original=Run.check):
            outcome = _original(self)
            fault(self, self.steps)
            return outcome

        Run.check = check
if "kill_between_renames" in spec:  # the step whose checkpoint is being moved into place
    at, replace = spec["kill_between_renames"], Path.replace

    def replace_or_die(self, target):
        if self.name == "checkpoint.part" and json.loads((self / "manifest.json").read_text())["step"] == at:
            os._exit(137)  # as SIGKILL: nothing more runs
        return replace(self, target)

    Path.replace = replace_or_die
if "after_save" in spec:  # ["kill" | "wait", step]
    action, at = spec["after_save"]

    def save(self, _original=Run.save):
        _original(self)
        if self.steps != at:
            return
        if action == "kill":
            os._exit(137)
        # wait for the test's signal (the run's handler notes it), then go on
        (self.out / "waiting").write_text(str(os.getpid()))
        t0 = time.monotonic()
        while self.signals.name is None and time.monotonic() - t0 < 120:
            time.sleep(0.02)

    Run.save = save

from lce_core.cli import main

sys.exit(main(sys.argv[2:]))
"""


def lce_args(case, out, sets, *extra):
    args = ["run", str(case), "--out", str(out), "--no-fields"]
    for k, v in sets.items():
        args += ["--set", f"{k}={v}"]
    return args + list(extra)


def driver(spec: dict, args: list, ranks: int = 1) -> list:
    """The command that runs `lce ARGS` with the faults of `spec` (see DRIVER)."""
    cmd = [sys.executable, "-c", DRIVER, json.dumps(spec), *args]
    return ([mpirun(), "-n", str(ranks)] if ranks > 1 else []) + cmd


def lce(args: list, ranks: int = 1) -> list:
    cmd = [sys.executable, "-m", "lce_core.cli", *args]
    return ([mpirun(), "-n", str(ranks)] if ranks > 1 else []) + cmd


ENV = dict(os.environ, OMP_NUM_THREADS="1")


def run(cmd, timeout=300):
    try:
        return subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired as exc:  # where it stopped, rather than a bare timeout
        out = (exc.stdout or b"").decode()[-3000:] if isinstance(exc.stdout, bytes) else (exc.stdout or "")[-3000:]
        pytest.fail(f"{' '.join(map(str, cmd[-12:]))} still running after {timeout} s:\n{out}")


def history(out):
    with xr.open_dataset(Path(out) / "history.nc", engine="h5netcdf") as ds:
        return ds.load()


def manifest_step(out):
    return json.loads((Path(out) / "checkpoint" / "manifest.json").read_text())["step"]


needs_mpirun = pytest.mark.skipif(mpirun() is None, reason="no mpirun")


@pytest.mark.slow
@pytest.mark.mpi
@needs_mpirun
def test_a_failure_on_one_rank_ends_the_run_on_both_with_its_history(tmp_path):
    """Rank 1 raises after the last collective operation of step 3: both ranks agree at
    the end of the step, the history holds steps 0-3 with the status of rank 1's
    exception, the checkpoint of step 2 stays, the exit code is that of a failure;
    with --record-only (the workflow) it is 0, so that Snakemake keeps the history."""
    status = "failed: RuntimeError: injected fault at step 3 on rank 1 (rank 1 of 2)"
    fault = {"raise": ["check", 3, 1]}
    r = run(driver(fault, lce_args(CASE, tmp_path / "a", SETS), ranks=2))
    assert r.returncode == EXIT_FAILED, r.stdout[-2000:] + r.stderr[-2000:]
    ds = history(tmp_path / "a")
    assert ds.attrs["status"] == status
    assert ds.sizes["time"] == 4 and ds.attrs["mpi_ranks"] == 2
    assert f"run ended: {status}" in r.stdout
    log = (tmp_path / "a" / "run.log").read_text()
    assert "Traceback" in log and "injected fault" in log  # rank 1's traceback, in rank 0's log
    assert manifest_step(tmp_path / "a") == 2

    r = run(driver(fault, lce_args(CASE, tmp_path / "b", SETS, "--record-only", "--resume"), ranks=2))
    assert r.returncode == 0, r.stderr[-2000:]
    assert history(tmp_path / "b").attrs["status"] == status
    # the workflow's next attempt, the cause removed, continues from the checkpoint
    r = run(lce(lce_args(CASE, tmp_path / "b", SETS, "--record-only", "--resume"), ranks=2))
    assert r.returncode == 0 and "resumed from the checkpoint of step 2" in r.stdout, r.stderr[-2000:]
    ds = history(tmp_path / "b")
    assert ds.attrs["status"] == "completed" and ds.sizes["time"] == 11
    assert not (tmp_path / "b" / "checkpoint").exists()


@pytest.mark.slow
@pytest.mark.mpi
@needs_mpirun
def test_a_failure_the_other_rank_cannot_follow_aborts_with_the_history(tmp_path):
    """Rank 1 raises before the first collective operation of step 3, so rank 0 waits
    in the Newton solve for ever: rank 1 waits its grace at the end of the step,
    writes the history of steps 0-2 with its status and aborts the run."""
    out = tmp_path / "run"
    r = run(driver({"raise": ["converge", 3, 1], "grace": 1.0}, lce_args(CASE, out, SETS), ranks=2), timeout=120)
    assert r.returncode == EXIT_FAILED, r.stdout[-2000:] + r.stderr[-2000:]
    status = history(out).attrs["status"]
    assert status.startswith("failed: RuntimeError: injected fault at step 3 on rank 1 (rank 1 of 2); ")
    assert status.endswith("run aborted")
    assert history(out).sizes["time"] == 3
    assert f"rank 1: {status}" in r.stderr and "MPI_Abort" in r.stderr
    assert r.stderr.count("history in") == 1  # nothing runs on rank 1 after the abort
    assert manifest_step(out) == 2
