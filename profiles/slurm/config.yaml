# Cluster runs with snakemake-executor-plugin-slurm:
#   pip install -e '.[cluster]'          (or: pip install snakemake-executor-plugin-slurm)
#   snakemake --profile profiles/slurm --configfile config/paper.yaml --config ranks=4
# Run it on the login node, from the repository root (shared file system).
# Simulations: a run of one rank (config `ranks: 1`) is a job of one task, which the
# plugin starts with `srun -n1`; a run of more ranks is an MPI job of `ranks` tasks of
# one CPU each, started with `srun --mpi=pmi2 -n <ranks>` (resource `mpi` below; the
# MPICH of the dolfinx wheels starts from srun's PMI-2, see `srun --mpi=list`). Every
# other job is one task of one CPU and loads no MPI.
# Account and partition: none are given, so sbatch uses the cluster's default
# partition and the plugin your account of the last jobs (sacct). To name them,
# uncomment slurm_account / slurm_partition below.
# Memory and time: mem_mb (MB) and runtime (minutes) per job: the simulate rule asks
# for 2000 MB and 120 min (workflow/rules/simulate.smk), every other rule for the
# defaults below; set them per rule under set-resources, e.g. simulate: {runtime: 600}.
# Job status: the plugin asks sacct; a cluster without an accounting database
# (sacct: "Slurm accounting storage is disabled") needs `slurm-status-command: squeue`
# (as profiles/slurm-local has).
# `snakemake -n -p --profile profiles/slurm ...` shows every job's command line.
executor: slurm
jobs: 100
keep-going: true
rerun-incomplete: true
latency-wait: 60
default-resources:
  # slurm_account: "your_account"
  # slurm_partition: "your_partition"
  mem_mb: 2000
  runtime: 60
set-resources:
  simulate:
    # a Python expression of the job's threads (= config ranks): no `mpi` for one rank
    mpi: "'srun --mpi=pmi2' if threads > 1 else None"
    cpus_per_task: 1
