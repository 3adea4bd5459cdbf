"""Checkpoint and resume: a run killed after a checkpoint continues to the same history."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lce_core.analysis.aggregate import load_history
from lce_core.params.case import load_case
from lce_core.run.runner import EXIT_BAD_INPUT, run_case

CASE = Path(__file__).resolve().parent.parent / "config" / "cases" / "freedericksz-published.yaml"
SETS = {"loading.steps": 80, "loading.phi_max": 8000.0, "output.checkpoint_every": 10}


def _cli(out, *extra):
    args = [sys.executable, "-m", "lce_core.cli", "run", str(CASE), "--out", str(out), "--no-fields"]
    for k, v in SETS.items():
        args += ["--set", f"{k}={v}"]
    return args + list(extra)


@pytest.mark.slow
def test_a_killed_run_resumes_to_the_uninterrupted_history(tmp_path):
    full = tmp_path / "full"
    code, status = run_case(load_case(CASE, SETS), full, write_fields=False)
    killed = tmp_path / "killed"
    env = dict(os.environ, OMP_NUM_THREADS="1")
    p = subprocess.Popen(_cli(killed), env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    manifest = killed / "checkpoint" / "manifest.json"
    t0 = time.time()
    while not (manifest.exists() and '"step": 30' in manifest.read_text()) and time.time() - t0 < 300:
        assert p.poll() is None, "the run ended before its third checkpoint"
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert manifest.exists()
    r = subprocess.run(_cli(killed, "--resume"), env=env, capture_output=True, text=True)
    assert "resumed from the checkpoint of step" in r.stdout
    a, b = load_history(full / "history.nc"), load_history(killed / "history.nc")
    assert a.attrs["status"] == b.attrs["status"] == status
    assert a.sizes["time"] == b.sizes["time"] > 40
    for name, var in a.data_vars.items():
        if "time" in var.dims and name != "wall_time" and np.issubdtype(var.dtype, np.number):
            np.testing.assert_allclose(b[name].values, var.values, rtol=1e-10, atol=1e-12, err_msg=name)
    np.testing.assert_allclose(b["time"].values, a["time"].values, rtol=1e-12)
    assert not (killed / "checkpoint").exists()  # removed once the run has ended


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
