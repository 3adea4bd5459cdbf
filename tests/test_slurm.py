"""The workflow on Slurm: a small sweep submitted through profiles/slurm-local to a
single-node cluster of this machine (tools/slurm-up, torn down at the end).

The tests marked `slurm` need root and Debian's packages (apt) and skip, saying
so, where either is missing; `make slurm-test` runs them alone. They check that
every job ran as a Slurm job (the SLURM_JOB_ID a simulation records in its
history, the job records of squeue), that the threshold tables equal those of
the same configs run locally (`snakemake --cores 2`) with one rank and with two,
that a job failing at run time fails its rule while the sweep goes on
(--keep-going), and that a job cancelled part-way (scancel) resumes from its
checkpoint on the next submission and ends with the uninterrupted history.
The others need no cluster: the two profiles agree, the profile plans an sbatch
line for every job, and no rule but simulate loads mpi4py or dolfinx (a Python
that loads MPI aborts in a one-task job step that srun started with PMI-2).
"""

from __future__ import annotations

import ast
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from lce_core.analysis.aggregate import load_history

ROOT = Path(__file__).resolve().parent.parent
TOOLS = ROOT / "tools"
CASE = "config/cases/freedericksz-published.yaml"
QUICK = {"loading.steps": 40, "loading.phi_max": 10000.0, "output.fields": False}
# the run that is cancelled: long enough to be caught between checkpoints (~11 s of steps)
LONG = dict(QUICK, **{"loading.steps": 300, "output.checkpoint_every": 10, "material.theta0": 10.0})
# a run whose directory holds a checkpoint of another case: the config check passes,
# the job refuses to resume it ("cannot resume: ... different case", exit 2) and fails
BROKEN = dict(QUICK, **{"material.theta0": 45.0})
SLURM_DIR = os.environ.get("LCE_SLURM_DIR", "/tmp/lce-slurm")


def _snakemake():
    exe = Path(sys.executable).parent / "snakemake"
    return str(exe) if exe.exists() else shutil.which("snakemake") or "snakemake"


def _why_no_cluster() -> str | None:
    """Why tools/slurm-up cannot run here (no root, no apt for missing packages), or None."""
    if os.geteuid() != 0:
        return "not root: tools/slurm-up runs slurmd and installs Slurm as root"
    have = all(shutil.which(p) for p in ("slurmctld", "slurmd", "sbatch", "munged"))
    if not have and shutil.which("apt-get") is None:
        return "Slurm is not installed and there is no apt-get to install it (tools/slurm-up)"
    return None


@pytest.fixture(scope="module")
def cluster():
    """The environment of a running single-node cluster (SLURM_CONF set); brought up by
    tools/slurm-up and stopped by tools/slurm-down at the end, unless it was running before."""
    reason = _why_no_cluster()
    if reason:
        print(f"\nskipping the Slurm tests: {reason}")
        pytest.skip(reason)
    env = dict(os.environ, LCE_SLURM_DIR=SLURM_DIR)
    t0 = time.time()
    up = subprocess.run([str(TOOLS / "slurm-up")], capture_output=True, text=True, env=env)
    if up.returncode == 77:  # the script's "cannot set up Slurm here"
        print(f"\nskipping the Slurm tests: {up.stderr.strip()}")
        pytest.skip(up.stderr.strip())
    assert up.returncode == 0, (up.stdout + up.stderr)[-3000:]
    started = "already running" not in up.stdout
    print(f"\nslurm-up: {time.time() - t0:.0f} s" + ("" if started else " (a cluster was running already)"))
    yield dict(env, SLURM_CONF=f"{SLURM_DIR}/slurm.conf")
    if started:
        down = subprocess.run([str(TOOLS / "slurm-down")], capture_output=True, text=True, env=env)
        assert down.returncode == 0, down.stdout + down.stderr


def _config(tmp_path, name, ranks, sweeps):
    cfg = {"results": str(tmp_path / name), "ranks": ranks, "voltage_points": 21, "figures": {}}
    cfg["sweeps"] = {
        sweep: {"case": CASE, "set": sets, **({"grid": grid} if grid else {})} for sweep, (sets, grid) in sweeps.items()
    }
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


class Snakemake:
    """snakemake from the repository root, in the background, its output to a file (no pipe
    buffer to fill while the test waits): through profiles/slurm-local when slurm_logs (its
    --slurm-logdir) is given, else locally on 2 cores."""

    def __init__(self, config, env=None, slurm_logs=None):
        cmd = [_snakemake(), "--directory", str(ROOT), "--snakefile", str(ROOT / "Snakefile")]
        if slurm_logs is None:
            cmd += ["--cores", "2"]
        else:
            cmd += ["--profile", "profiles/slurm-local", "--slurm-logdir", str(slurm_logs)]
            cmd += ["--slurm-keep-successful-logs"]
        cmd += ["--configfile", str(config)]  # last: it takes every word after it
        self.log = Path(config).with_suffix(f".{time.monotonic_ns()}.out")
        self.t0 = time.time()
        with open(self.log, "w") as out:
            self.proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT, text=True)

    def running(self):
        return self.proc.poll() is None

    def stop(self):
        if self.running():
            self.proc.send_signal(signal.SIGINT)  # snakemake cancels its Slurm jobs
            try:
                self.proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()

    def wait(self, timeout=600) -> tuple[int, str]:
        """Its exit status and output."""
        code = self.proc.wait(timeout=timeout)
        print(f"{Path(self.log).name}: exit {code} after {time.time() - self.t0:.0f} s")
        return code, self.log.read_text()


def _submitted(out: str) -> dict[str, list[str]]:
    """Slurm job ids per rule, from the plugin's 'submitted with SLURM jobid N (log: .../rule_R/...)'."""
    jobs: dict[str, list[str]] = {}
    for m in re.finditer(r"has been submitted with SLURM jobid (\d+) \(log: \S*?/rule_([a-z]+)/", out):
        jobs.setdefault(m[2], []).append(m[1])
    return jobs


def _records(env, ids) -> dict[str, tuple[str, int, str]]:
    """squeue's records of jobs (kept MinJobAge after they end): id → (state, CPUs, comment)."""
    r = subprocess.run(
        ["squeue", "-h", "-t", "all", "-j", ",".join(ids), "-o", "%i|%T|%C|%k"], capture_output=True, text=True, env=env
    )
    assert r.returncode == 0, r.stderr
    rows = [line.split("|") for line in r.stdout.splitlines() if line.strip()]
    return {i: (state, int(cpus), comment) for i, state, cpus, comment in rows}


def _tables_equal(a: Path, b: Path, tol=1e-10):
    ta, tb = pd.read_csv(a), pd.read_csv(b)
    assert list(ta.columns) == list(tb.columns)
    assert len(ta) == len(tb) > 0
    for col in ta.columns:
        if pd.api.types.is_numeric_dtype(ta[col]) and pd.api.types.is_numeric_dtype(tb[col]):
            np.testing.assert_allclose(
                tb[col].to_numpy(float), ta[col].to_numpy(float), rtol=tol, atol=tol, err_msg=col
            )
        else:
            assert ta[col].fillna("").astype(str).tolist() == tb[col].fillna("").astype(str).tolist(), col


def _slurm_job_id(history: Path) -> str:
    return str(load_history(history).attrs.get("slurm_job_id", ""))


def _check_jobs_ran_under_slurm(env, out, results, expected, runs, tasks):
    """Every job of `expected` (rule → count) was a Slurm job that completed, the simulations
    on `tasks` CPUs, and every run's history names one of the simulate jobs."""
    jobs = _submitted(out)
    assert {rule: len(ids) for rule, ids in jobs.items()} == expected, out[-3000:]
    records = _records(env, [i for ids in jobs.values() for i in ids])
    print("squeue:", records)
    for rule, ids in jobs.items():
        for i in ids:
            state, cpus, comment = records[i]
            assert state == "COMPLETED" and comment.startswith(f"rule_{rule}"), (i, records[i])
            assert cpus == (tasks if rule == "simulate" else 1), (i, records[i])
    recorded = {_slurm_job_id(results / "runs" / run / "history.nc") for run in runs}
    assert recorded <= set(jobs["simulate"]) and len(recorded) == len(runs), (recorded, jobs)


def _foreign_checkpoint(run_dir: Path):
    (run_dir / "checkpoint").mkdir(parents=True)
    (run_dir / "checkpoint" / "manifest.json").write_text(
        json.dumps({"ranks": 1, "step": 10, "time_s": 0.1, "case_digest": "another case"})
    )


# the configs: ranks 1 with a run that fails and one that is cancelled; ranks 2
ONE_RANK = {"fr": (QUICK, {"material.theta0": [5.0, 30.0]}), "long": (LONG, None), "broken": (BROKEN, None)}
TWO_RANKS = {"fr": (QUICK, {"material.theta0": [5.0, 30.0]})}


@pytest.fixture(scope="module")
def started(cluster, tmp_path_factory):
    """At once, in the background (most of a Slurm job's time is waiting: for the
    scheduler, for snakemake's start, for the next status query): the local runs of both
    configs, and the submission of the ranks-2 sweep, while the ranks-1 test runs."""
    root = tmp_path_factory.mktemp("slurm")
    runs = {
        "local 1": Snakemake(_config(root, "local-1", 1, ONE_RANK)),
        "local 2": Snakemake(_config(root, "local-2", 2, TWO_RANKS)),
        "slurm 2": Snakemake(_config(root, "slurm-2", 2, TWO_RANKS), env=cluster, slurm_logs=root / "slurm-2-logs"),
    }
    yield dict(runs, root=root)
    for run in runs.values():  # left running by a test that failed: stopped as Ctrl-C would
        run.stop()


@pytest.mark.slurm
def test_a_sweep_of_one_rank_per_run_survives_a_failed_and_a_cancelled_job(cluster, started):
    """ranks 1: a sweep of two runs, a run that fails in its job and one cancelled
    part-way; the resubmission resumes the cancelled run from its checkpoint, and the
    threshold table and histories equal the local run's."""
    root = started["root"]
    results, logs = root / "slurm-1", root / "slurm-1-logs"
    config = _config(root, "slurm-1", 1, ONE_RANK)
    _foreign_checkpoint(results / "runs" / "broken" / "base")
    manifest = results / "runs" / "long" / "base" / "checkpoint" / "manifest.json"
    first = Snakemake(config, env=cluster, slurm_logs=logs)
    # cancel the long run once it has written its third checkpoint
    t0, long_job = time.time(), None
    while time.time() - t0 < 300 and first.running():
        if manifest.exists() and json.loads(manifest.read_text())["step"] >= 30:
            q = subprocess.run(["squeue", "-h", "-o", "%i|%T|%C|%k"], capture_output=True, text=True, env=cluster)
            print("squeue before scancel:", q.stdout.strip().replace("\n", "; "))
            long_job = next(line.split("|")[0] for line in q.stdout.splitlines() if "wildcards_long_base" in line)
            subprocess.run(["scancel", long_job], check=True, env=cluster)
            break
        time.sleep(0.1)
    code, out = first.wait()
    assert long_job is not None, f"the long run wrote no third checkpoint in time\n{out[-3000:]}"
    # the failed job and the cancelled one fail their rules, and snakemake with them
    assert code != 0, out[-3000:]
    failed = re.findall(
        r"SLURM-job '(\d+)' failed, SLURM status is: '(\w+)'.*\n.*jobid: \d+\n.*output: \S*/runs/(\w+)/(\w+)/history.nc",
        out,
    )
    assert sorted((sweep, run, state) for _, state, sweep, run in failed) == [
        ("broken", "base", "FAILED"),
        ("long", "base", "CANCELLED"),
    ], out[-4000:]
    log = (results / "logs" / "simulate" / "broken" / "base.log").read_text()
    assert "cannot resume" in log and "different case" in log, log
    # ... and the sweep went on past them: the runs of `fr` and their aggregation
    assert (results / "thresholds" / "fr.csv").exists(), out[-3000:]
    assert manifest.exists() and not (results / "runs" / "long" / "base" / "history.nc").exists()
    assert _records(cluster, [long_job])[long_job][0] == "CANCELLED"
    submitted_first = _submitted(out)

    # the cause of the failure removed, the resubmission finishes the sweep
    shutil.rmtree(results / "runs" / "broken" / "base" / "checkpoint")
    code, out = Snakemake(config, env=cluster, slurm_logs=logs).wait()
    assert code == 0, out[-3000:]
    _check_jobs_ran_under_slurm(
        cluster, out, results, {"simulate": 2, "aggregate": 2, "thresholds": 1}, ["long/base", "broken/base"], tasks=1
    )
    log = (results / "logs" / "simulate" / "long" / "base.log").read_text()
    assert "resumed from the checkpoint of step" in log, log
    assert not manifest.parent.exists()  # removed once the run ended
    for run in ("fr/theta0~5", "fr/theta0~30"):
        assert _slurm_job_id(results / "runs" / run / "history.nc") in submitted_first["simulate"]

    code, out = started["local 1"].wait()
    assert code == 0, out[-3000:]
    local = root / "local-1"
    _tables_equal(local / "thresholds.csv", results / "thresholds.csv")
    # the cancelled and resumed run ends with the history of the uninterrupted local run
    a = load_history(local / "runs" / "long" / "base" / "history.nc")
    b = load_history(results / "runs" / "long" / "base" / "history.nc")
    assert a.attrs["status"] == b.attrs["status"] and a.sizes["time"] == b.sizes["time"] > 100
    for name, var in a.data_vars.items():
        if "time" in var.dims and name != "wall_time" and np.issubdtype(var.dtype, np.number):
            np.testing.assert_allclose(b[name].values, var.values, rtol=1e-10, atol=1e-12, err_msg=name)


@pytest.mark.slurm
def test_a_sweep_of_two_ranks_per_run_runs_each_simulation_as_one_mpi_job(cluster, started):
    """ranks 2: each simulation is one Slurm job of two tasks started by srun; the
    threshold table equals the local run's with mpiexec -n 2."""
    root = started["root"]
    results = root / "slurm-2"
    code, out = started["slurm 2"].wait()
    assert code == 0, out[-3000:]
    _check_jobs_ran_under_slurm(
        cluster,
        out,
        results,
        {"simulate": 2, "aggregate": 1, "thresholds": 1},
        ["fr/theta0~5", "fr/theta0~30"],
        tasks=2,
    )
    for run in ("theta0~5", "theta0~30"):
        assert "on 2 rank(s)" in (results / "logs" / "simulate" / "fr" / f"{run}.log").read_text()
    code, out = started["local 2"].wait()
    assert code == 0, out[-3000:]
    _tables_equal(root / "local-2" / "thresholds.csv", results / "thresholds.csv")


@pytest.mark.slurm
@pytest.mark.parametrize("ranks", [1, 2])
def test_slurm_accepts_every_sbatch_line_the_profile_plans_for_the_paper(cluster, ranks):
    """tools/slurm-plan --check: the plugin builds every job's sbatch line from
    profiles/slurm, and `sbatch --test-only` accepts each distinct request."""
    r = subprocess.run(
        [sys.executable, str(TOOLS / "slurm-plan"), "--check", "--profile", "profiles/slurm"]
        + ["--configfile", "config/paper.yaml", "--config", f"ranks={ranks}"],
        cwd=ROOT,
        env=cluster,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    assert re.search(r"1 local, 0 refused by the plugin, 0 of 2 distinct requests rejected", r.stdout), r.stdout[-2000:]


@pytest.mark.parametrize("ranks", [1, 4])
def test_the_profile_plans_an_sbatch_line_for_every_job_of_the_paper(ranks):
    """tools/slurm-plan (no cluster needed): one task for a run of one rank (no `mpi`
    resource: the plugin wraps it in srun -n1), `ranks` tasks of one CPU otherwise, no
    account or partition, and no refusal."""
    pytest.importorskip("snakemake_executor_plugin_slurm")
    r = subprocess.run(
        [sys.executable, str(TOOLS / "slurm-plan"), "--profile", "profiles/slurm"]
        + ["--configfile", "config/paper.yaml", "--config", f"ranks={ranks}"],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, (r.stdout + r.stderr)[-3000:]
    lines = dict(re.findall(r"^plan (\w+ \S+): (.*)$", r.stdout, re.M))
    simulate = [v for k, v in lines.items() if k.startswith("simulate ")]
    others = [v for k, v in lines.items() if not k.startswith(("simulate ", "all "))]
    stats = {m[1]: int(m[2]) for m in re.finditer(r"^(\w+)\s+(\d+)$", r.stdout, re.M)}  # the dry run's job stats
    assert len(simulate) == stats["simulate"] > 60 and len(simulate) + len(others) + 1 == stats["total"]  # + all
    assert all(f"--ntasks={ranks} --cpus-per-task=1" in v and "-t 120 --mem 2000" in v for v in simulate)
    mpi = "  # MPI job, launcher: srun --mpi=pmi2"
    assert all(v.endswith(mpi) == (ranks > 1) for v in simulate) and not any(mpi in v for v in others)
    assert all("--ntasks=1 --cpus-per-task=1" in v and "-t 60 --mem 2000" in v for v in others)
    assert not any(re.search(r" -A | -p ", v) for v in simulate + others)


def test_the_local_slurm_profile_is_profiles_slurm_with_the_settings_of_a_test_cluster():
    """profiles/slurm-local differs from the user's profile only in its lines marked `# local`."""
    user = yaml.safe_load((ROOT / "profiles" / "slurm" / "config.yaml").read_text())
    text = (ROOT / "profiles" / "slurm-local" / "config.yaml").read_text()
    marked = {line.split(":")[0] for line in text.splitlines() if line.rstrip().endswith("# local")}
    test = yaml.safe_load(text)
    assert marked == {"latency-wait", "slurm-status-command", "slurm-init-seconds-before-status-checks"}
    assert {k: v for k, v in test.items() if k not in marked} == {k: v for k, v in user.items() if k not in marked}
    assert test["slurm-status-command"] == "squeue" and "slurm-status-command" not in user


# The modules a Python that loads MPI or the solver would show; in a Slurm job step of one
# task started with PMI-2 (the aggregation, figures, ... jobs under the plugin's srun -n1),
# MPICH's MPI_Init in a Python that Snakemake started aborts (PMI_Init on a descriptor the
# step's process did not pass on), so no rule but simulate may load them.
NATIVE = ("mpi4py", "dolfinx", "dolfinx_solver", "petsc4py", "slepc4py", "ufl", "basix", "ffcx")
SCRIPTS = sorted((ROOT / "workflow" / "scripts").glob("*.py"))
RULE_FILES = [ROOT / "Snakefile", ROOT / "workflow" / "Snakefile", *sorted((ROOT / "workflow" / "rules").glob("*.smk"))]


def _native_after(code: str) -> list[str]:
    probe = f"{code}\nimport sys\nprint(sorted({{m.split('.')[0] for m in sys.modules}} & set({NATIVE!r})))"
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-3000:]
    return eval(r.stdout.strip().splitlines()[-1])


def _imports(source: str) -> list[str]:
    """Every import statement of a Python source (at any depth), as source text."""
    return [
        ast.get_source_segment(source, node)
        for node in ast.walk(ast.parse(source))
        if isinstance(node, (ast.Import, ast.ImportFrom))
    ]


@pytest.mark.parametrize("script", SCRIPTS, ids=[s.name for s in SCRIPTS])
def test_a_rule_script_loads_neither_mpi4py_nor_dolfinx(script):
    imports = _imports(script.read_text())
    assert any("lce_core" in line for line in imports), f"{script.name} imports nothing of lce_core"
    assert _native_after("\n".join(imports)) == []


def test_the_rule_files_import_neither_mpi4py_nor_dolfinx():
    """The imports of the Snakefiles and rule files (their Python lines), and the whole
    parse of the workflow with the paper's config (every rule file, the config checks):
    the jobstep's snakemake of every job runs them."""
    lines = []
    for path in RULE_FILES:
        lines += [line.strip() for line in path.read_text().splitlines() if re.match(r"\s*(from|import) \w", line)]
    assert any("lce_core" in line for line in lines)
    assert _native_after("\n".join(line.split("  #")[0] for line in lines)) == []
    parse = (
        "import snakemake.cli\n"
        "try:\n"
        f"    snakemake.cli.main(['-n', '--quiet', 'all', '--cores', '2', '--snakefile', {str(ROOT / 'Snakefile')!r},"
        " '--configfile', 'config/paper.yaml'])\n"
        "except SystemExit as exc:\n"
        "    assert exc.code in (0, None), exc.code\n"
        "import sys\n"
        "assert 'lce_core.study.workflow_config' in sys.modules  # the rule files' lce_core was loaded\n"
    )
    assert _native_after(parse) == []
