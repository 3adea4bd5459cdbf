# One dolfinx simulation per run. A diverged or failed run still ends the job
# successfully with its partial history and status (`--record-only`): it is data.
# A job killed part-way resumes from its checkpoint when it runs again (`--resume`).
# A run of more than one rank starts under the `mpi` resource, its MPI launcher
# (mpiexec next to the interpreter; srun in profiles/slurm); a run of one rank
# declares none, so the Slurm plugin submits it as a job of one task.
# The run also writes snapshots.nc (deformed shapes for the snapshot panels),
# but only a serial run with output.fields on does: touch() makes every job
# leave one, empty where the run wrote none, so the output is always there and
# the snapshot rule can declare it as an input (and say why it is empty).


rule simulate:
    output:
        history=f"{RES}/runs/{{sweep}}/{{run}}/history.nc",
        snapshots=touch(f"{RES}/runs/{{sweep}}/{{run}}/snapshots.nc"),
    log:
        f"{RES}/logs/simulate/{{sweep}}/{{run}}.log",
    benchmark:
        f"{RES}/benchmarks/simulate/{{sweep}}/{{run}}.tsv"
    conda:
        "../envs/lce.yaml"
    threads: config["ranks"]
    resources:
        # the MPI launcher, for more than one rank only (profiles/slurm: srun; see launch)
        mpi=shlex.quote(MPI or "mpiexec") if config["ranks"] > 1 else None,
        tasks=config["ranks"],
        mem_mb=2000,
        runtime=120,
    params:
        case=lambda w: SWEEPS[w.sweep]["case"],
        sets=lambda w: " ".join(shlex.quote(a) for a in overrides_args(RUNS[w.sweep][w.run]["overrides"])),
        outdir=lambda w, output: str(Path(output.history).parent),
        lce=LCE,
        launch=launch,
    message:
        "simulate {wildcards.sweep}/{wildcards.run} on {resources.tasks} rank(s)"
    shell:
        "OMP_NUM_THREADS=1 {params.launch} {params.lce} run {params.case} "
        "--out {params.outdir} {params.sets} --record-only --resume > {log} 2>&1"
