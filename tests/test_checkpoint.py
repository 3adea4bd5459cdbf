"""Checkpoint and resume: a run killed, terminated or interrupted continues to the same history.

The kills and waits are injected by the driver of test_faults.py, which runs
`lce run` in a subprocess with a method of the runner replaced.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from test_faults import driver, history, lce, lce_args, manifest_step, needs_mpirun, run

from lce_core.analysis.aggregate import load_history
from lce_core.params.case import load_case
from lce_core.run.runner import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, EXIT_SIGINT, EXIT_SIGTERM, Run, run_case

ROOT = Path(__file__).resolve().parent.parent
CASE = ROOT / "config" / "cases" / "freedericksz-published.yaml"
SETS = {"loading.steps": 80, "loading.phi_max": 8000.0, "output.checkpoint_every": 10}
ENV = dict(os.environ, OMP_NUM_THREADS="1")


def _cli(out, *extra):
    args = [sys.executable, "-m", "lce_core.cli", "run", str(CASE), "--out", str(out), "--no-fields"]
    for k, v in SETS.items():
        args += ["--set", f"{k}={v}"]
    return args + list(extra)


# measures of round-off, which differ between two runs on two ranks as much as they are large
ROUND_OFF = ("newton_residual", "tangent_asymmetry")


def assert_same_history(a, b, rtol=1e-10, atol=1e-12, of_largest=None):
    """Every numeric variable on time (but the wall time) to rtol and atol, and the times.

    `of_largest`: instead, each variable to that fraction of its largest magnitude, and
    the round-off measures left out (runs on two ranks: the order of the MPI
    reductions varies from run to run; between uninterrupted runs of the Euler strip
    the largest difference is 2e-9 of the post-buckling amplitude)."""
    assert a.sizes["time"] == b.sizes["time"]
    for name, var in a.data_vars.items():
        if "time" in var.dims and name != "wall_time" and np.issubdtype(var.dtype, np.number):
            if of_largest is None:
                np.testing.assert_allclose(b[name].values, var.values, rtol=rtol, atol=atol, err_msg=name)
            elif name not in ROUND_OFF:
                tol = of_largest * np.nanmax(np.abs(var.values))
                np.testing.assert_allclose(b[name].values, var.values, rtol=0, atol=tol, err_msg=name)
    np.testing.assert_allclose(b["time"].values, a["time"].values, rtol=1e-12)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("uninterrupted")
    code, status = run_case(load_case(CASE, SETS), out, write_fields=False)
    assert code == EXIT_OK, status
    return load_history(out / "history.nc")


@pytest.mark.slow
def test_a_killed_run_resumes_to_the_uninterrupted_history(tmp_path, uninterrupted):
    killed = tmp_path / "killed"
    p = subprocess.Popen(_cli(killed), env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    manifest = killed / "checkpoint" / "manifest.json"
    t0 = time.time()
    while not (manifest.exists() and '"step": 30' in manifest.read_text()) and time.time() - t0 < 300:
        assert p.poll() is None, "the run ended before its third checkpoint"
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert manifest.exists()
    r = subprocess.run(_cli(killed, "--resume"), env=ENV, capture_output=True, text=True)
    assert "resumed from the checkpoint of step" in r.stdout
    b = load_history(killed / "history.nc")
    assert b.attrs["status"] == uninterrupted.attrs["status"] == "completed"
    assert b.sizes["time"] > 40
    assert_same_history(uninterrupted, b)
    assert not (killed / "checkpoint").exists()  # removed once the run has ended


@pytest.mark.slow
def test_a_kill_between_the_renames_of_a_checkpoint_resumes_from_it(tmp_path, uninterrupted):
    """Killed once the previous checkpoint is DIR/checkpoint.old and before the new one,
    complete in DIR/checkpoint.part, is moved into place: no DIR/checkpoint at all.
    The resumed run takes the newest complete one (step 30) and puts it back."""
    out = tmp_path / "run"
    r = run(driver({"kill_between_renames": 30}, lce_args(CASE, out, SETS)))
    assert r.returncode == 137, r.stderr[-2000:]
    assert not (out / "checkpoint").exists()
    assert (out / "checkpoint.old").is_dir() and (out / "checkpoint.part" / "manifest.json").exists()
    r = run(lce(lce_args(CASE, out, SETS, "--resume")))
    assert r.returncode == EXIT_OK, r.stderr[-2000:]
    assert "resumed from the checkpoint of step 30 " in r.stdout  # not from step 20, nor from the start
    b = load_history(out / "history.nc")
    assert b.attrs["status"] == "completed"
    assert_same_history(uninterrupted, b)
    assert not any(out.glob("checkpoint*"))


@pytest.mark.slow
def test_a_terminated_run_stops_after_its_step_keeping_a_checkpoint_to_resume(tmp_path, uninterrupted):
    """SIGTERM (Slurm at the time limit, scancel) in step 31: the run finishes the step,
    checkpoints it, writes its history as interrupted there, keeps the checkpoint and
    exits 143; --resume continues to the uninterrupted history."""
    out = tmp_path / "run"
    p = subprocess.Popen(
        driver({"after_save": ["wait", 31]}, lce_args(CASE, out, SETS)),
        env=ENV,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    t0 = time.time()
    while not (out / "waiting").exists() and time.time() - t0 < 300:
        assert p.poll() is None, "the run ended before step 31"
        time.sleep(0.02)
    p.send_signal(signal.SIGTERM)
    stdout, stderr = p.communicate(timeout=120)
    assert p.returncode == EXIT_SIGTERM, stderr[-2000:]
    ds = history(out)
    assert ds.attrs["status"] == "interrupted at φ = 3100.0 V, step 31 (SIGTERM)"
    assert ds.sizes["time"] == 32
    assert manifest_step(out) == 31  # checkpointed at the stop, not only at step 30
    assert "checkpoint of step 31 kept" in stdout
    r = run(lce(lce_args(CASE, out, SETS, "--resume")))
    assert r.returncode == EXIT_OK and "resumed from the checkpoint of step 31 " in r.stdout, r.stderr[-2000:]
    b = load_history(out / "history.nc")
    assert b.attrs["status"] == "completed"
    assert_same_history(uninterrupted, b)
    assert not (out / "checkpoint").exists()


@pytest.mark.slow
def test_an_interrupt_within_a_step_keeps_the_last_checkpoint(tmp_path, uninterrupted, monkeypatch):
    """KeyboardInterrupt (a second Ctrl-C, or one where no handler is installed) in step
    25: the history so far is written as interrupted, the checkpoint of step 20 is
    kept (not removed as at the end of a completed run), and --resume continues."""
    check = Run.check

    def interrupted(self):
        outcome = check(self)
        if self.steps == 25:
            raise KeyboardInterrupt
        return outcome

    monkeypatch.setattr(Run, "check", interrupted)
    code, status = run_case(load_case(CASE, SETS), tmp_path, write_fields=False)
    assert (code, status) == (EXIT_SIGINT, "interrupted at φ = 2500.0 V, step 25 (SIGINT)")
    assert history(tmp_path).attrs["status"] == status
    assert manifest_step(tmp_path) == 20
    monkeypatch.setattr(Run, "check", check)
    code, status = run_case(load_case(CASE, SETS), tmp_path, write_fields=False, resume=True)
    assert (code, status) == (EXIT_OK, "completed")
    assert_same_history(uninterrupted, load_history(tmp_path / "history.nc"))


@pytest.mark.slow
def test_a_checkpoint_of_another_case_is_refused_and_kept(tmp_path):
    run_case(
        load_case(CASE, dict(SETS, **{"loading.steps": 20, "output.checkpoint_every": 10, "loading.phi_max": 1000.0})),
        tmp_path,
        write_fields=False,
    )
    ck = tmp_path / "checkpoint"
    ck.mkdir()
    (ck / "manifest.json").write_text('{"ranks": 1, "step": 10, "time_s": 0.1, "case_digest": "0"}')
    before = (tmp_path / "history.nc").read_bytes()
    code, status = run_case(load_case(CASE, SETS), tmp_path, write_fields=False, resume=True)
    assert code == EXIT_BAD_INPUT and "different case" in status
    assert ck.exists() and (tmp_path / "history.nc").read_bytes() == before


EULER = ROOT / "config" / "cases" / "euler-strip.yaml"
# the critical point (buckling, mode 1) is located in step 17 and the branch switched there
EULER_SETS = {"numerics.branch_switching": "true", "output.checkpoint_every": 4}


def _events(ds):
    return json.loads(ds.attrs["stability_events_json"])


@pytest.mark.slow
@pytest.mark.mpi
@needs_mpirun
def test_a_run_killed_past_its_critical_point_resumes_to_the_same_events_on_two_ranks(tmp_path):
    """Killed after step 21 on two ranks, past the critical point: the checkpoint of step
    20 holds the monitor (the event with its eigenvector, the switch made). Resumed on
    one rank it is refused and kept; on two, the run ends with the uninterrupted
    run's history and events (to what two uninterrupted runs on two ranks agree)."""
    full, killed = tmp_path / "full", tmp_path / "killed"
    r = run(lce(lce_args(EULER, full, EULER_SETS), ranks=2))
    assert r.returncode == EXIT_OK, r.stderr[-2000:]
    a = history(full)
    assert a.attrs["instability"] == "buckling" and len(_events(a)) == 1
    assert "branch switching" in r.stdout

    r = run(driver({"after_save": ["kill", 21]}, lce_args(EULER, killed, EULER_SETS), ranks=2))
    assert r.returncode != 0 and manifest_step(killed) == 20
    assert "critical load" in r.stdout  # located before the kill

    r = run(lce(lce_args(EULER, killed, EULER_SETS, "--resume")))
    assert r.returncode == EXIT_BAD_INPUT
    assert "was written on 2 rank(s); resume on the same number (this run has 1)" in r.stdout
    assert manifest_step(killed) == 20  # kept

    r = run(lce(lce_args(EULER, killed, EULER_SETS, "--resume"), ranks=2))
    assert r.returncode == EXIT_OK and "resumed from the checkpoint of step 20 " in r.stdout, r.stderr[-2000:]
    assert "critical load" not in r.stdout  # the event comes from the checkpoint, not found again
    b = history(killed)
    assert b.attrs["status"] == a.attrs["status"] == "completed"
    assert_same_history(a, b, of_largest=1e-7)
    assert b.attrs["instability"] == a.attrs["instability"]
    assert b.attrs["critical_load"] == pytest.approx(a.attrs["critical_load"], rel=1e-12)
    ea, eb = _events(a), _events(b)
    assert len(ea) == len(eb) == 1
    for x, y in zip(ea, eb):
        assert (x["instability"], x["mode"]) == (y["instability"], y["mode"])
        assert y["parity"] == pytest.approx(x["parity"], rel=1e-9)
        assert y["load"] == pytest.approx(x["load"], rel=1e-12)
        assert y["eigenvalue"] == pytest.approx(x["eigenvalue"], rel=1e-6)  # ~0 at the critical point
        np.testing.assert_allclose(y["location_m"], x["location_m"], rtol=1e-12)


BENDING = ROOT / "config" / "cases" / "bending-published.yaml"
BENDING_SETS = {"loading.phi_max": 300.0, "loading.steps": 10, "output.checkpoint_every": 4}


@pytest.mark.slow
def test_the_bending_rotation_tracking_is_carried_by_the_checkpoint(tmp_path, monkeypatch):
    """The cantilever's tip rotation is unwrapped against the last step's (`_last_rotation`
    of the case, kept between steps): a resumed run starts from the checkpoint's, not
    from 0, and ends with the uninterrupted history."""
    full, out = tmp_path / "full", tmp_path / "run"
    code, status = run_case(load_case(BENDING, BENDING_SETS), full, write_fields=False)
    assert code == EXIT_OK, status
    check = Run.check

    def failing(self):
        outcome = check(self)
        if self.steps == 6:
            raise RuntimeError("injected fault")
        return outcome

    monkeypatch.setattr(Run, "check", failing)
    code, status = run_case(load_case(BENDING, BENDING_SETS), out, write_fields=False)
    assert (code, status) == (EXIT_FAILED, "failed: RuntimeError: injected fault")
    monkeypatch.setattr(Run, "check", check)
    resumed = {}
    resume = Run.resume

    def noting(self):
        resume(self)
        resumed["rotation"] = getattr(self.solver.setup, "_last_rotation", None)
        resumed["recorded"] = self.records[-1]["tip_rotation"]

    monkeypatch.setattr(Run, "resume", noting)
    code, status = run_case(load_case(BENDING, BENDING_SETS), out, write_fields=False, resume=True)
    assert (code, status) == (EXIT_OK, "completed")
    assert abs(resumed["recorded"]) > 0.01  # bent by step 4 [deg]
    assert resumed["rotation"] == resumed["recorded"]
    assert_same_history(load_history(full / "history.nc"), load_history(out / "history.nc"))
