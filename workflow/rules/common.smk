# Config checks, run table, the programs jobs run, and helpers shared by all rules.
import shlex
import sys
from pathlib import Path

import yaml

# This file is workflow/rules/common.smk: the project (lce_core) is two levels
# up, whichever Snakefile was given (the top-level one or workflow/Snakefile).
PROJECT = Path(workflow.current_basedir).parents[1]
sys.path.insert(0, str(PROJECT))
from lce_core.params.case import ParameterError, load_case  # noqa: E402
from lce_core.study.sweeps import overrides_args, run_table  # noqa: E402
from lce_core.study.workflow_config import config_error, mpi_launcher  # noqa: E402

# The schema check of snakemake.utils.validate prints the whole validation
# report; this one stops with one line naming the field and what is allowed.
SCHEMA = yaml.safe_load(Path(workflow.source_path("../schemas/config.schema.yaml")).read_text())
_problem = config_error(config, SCHEMA)
if _problem:
    raise WorkflowError(_problem)

# Jobs run the interpreter Snakemake runs in and the MPI launcher installed with
# it, so `.venv/bin/snakemake` works without an activated venv. `python -m`
# from the working directory (the repository root) runs the lce_core there,
# the one the checks below import (PROJECT).
LCE = f"{shlex.quote(sys.executable)} -m lce_core.cli"
MPI = mpi_launcher(sys.executable)
if (
    MPI is None
    and config["ranks"] > 1
    and "mpi" not in workflow.resource_settings.overwrite_resources.get("simulate", {})
):
    raise WorkflowError(
        f"no MPI launcher: no mpiexec next to {sys.executable} or on PATH; install the "
        "project into this environment (make setup) or name one with "
        "--set-resources simulate:mpi=..."
    )


def launch(wildcards, resources):
    """The start of a simulation's command line: `<mpi> -n <tasks>` for a job that has an
    `mpi` resource (its MPI launcher: mpiexec here, srun in profiles/slurm); a job of one
    rank has none and runs the interpreter itself, an MPI world of its own (MPICH's
    singleton), with PMI_FD unset: inside a Slurm job step of one task that srun
    started with PMI-2 (MpiDefault=pmi2), PMI_FD names a descriptor of the step that
    Snakemake's shell does not pass on, and MPI_Init would abort on it."""
    if "mpi" in resources.keys():
        return f"{resources.mpi} -n {resources.tasks}"
    if resources.tasks > 1:
        # profiles/slurm names srun for a job of more than one thread (threads = ranks,
        # scaled down to --cores): a run of several ranks would run as one
        raise WorkflowError(
            f"simulate {wildcards.sweep}/{wildcards.run}: {resources.tasks} ranks but no MPI "
            "launcher (resource mpi); with profiles/slurm give --cores 2 or more (profiles/default "
            "has 2), as --cores scales each job's threads (its ranks) down"
        )
    return "env -u PMI_FD"


RES = config["results"]
SWEEPS = config["sweeps"]
RUNS = run_table(config)


def _check_runs():
    """Resolve every run's case now: a bad key or value stops the workflow before any job.

    Returns, per (sweep, run), the (sweep, run) that computes it: the first run
    in the config with the same resolved case (`Case.digest`), so a run that
    several sweeps share is simulated once and read by each.
    """
    first, source = {}, {}
    for sweep, runs in RUNS.items():
        case_file = SWEEPS[sweep]["case"]
        for rid, run in runs.items():
            try:
                digest = load_case(case_file, run["overrides"]).digest()
            except ParameterError as exc:
                raise WorkflowError(f"config sweeps.{sweep} (run {rid}): {exc}") from None
            source[(sweep, rid)] = first.setdefault(digest, (sweep, rid))
    for name, fig in config["figures"].items():
        for sw in fig["sweeps"]:
            if sw not in SWEEPS:
                raise WorkflowError(
                    f"config figures.{name}.sweeps names unknown sweep {sw!r}; known: {', '.join(SWEEPS)}"
                )
    for name, snap in config.get("snapshots", {}).items():
        if snap["sweep"] not in RUNS or snap["run"] not in RUNS[snap["sweep"]]:
            raise WorkflowError(f"config snapshots.{name}: no run {snap['run']!r} in sweep {snap['sweep']!r}")
    return source


SOURCE = _check_runs()


wildcard_constraints:
    sweep="[^/]+",
    run="[^/]+",
    figure="[^/]+",


def run_output(sweep, rid, name="history"):
    """An output of the simulate job of a run (history, snapshots), in the directory of the
    run that computes it (see SOURCE)."""
    s, r = SOURCE[(sweep, rid)]
    return expand(getattr(rules.simulate.output, name), sweep=s, run=r)[0]


def history(sweep, rid):
    return run_output(sweep, rid, "history")


def histories(sweep):
    return [history(sweep, rid) for rid in RUNS[sweep]]


def snapshots_of(wildcards):
    """The snapshots file of the run a snapshot figure (config snapshots.<snap>) draws."""
    snap = config["snapshots"][wildcards.snap]
    return run_output(snap["sweep"], snap["run"], "snapshots")
