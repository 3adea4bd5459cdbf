# profiles/slurm for the single-node cluster of tools/slurm-up (tests/test_slurm.py,
# `make slurm-test`): the same jobs, resources and launcher (keep the two in step;
# tests/test_slurm.py checks they differ only in the keys marked below), and:
#   slurm-status-command: squeue   that cluster has no accounting database, so sacct
#                                  cannot report jobs; squeue sees a job for MinJobAge
#                                  (3600 s there) after it ended
#   slurm-init-seconds-before-status-checks, latency-wait: a local file system and a
#                                  test that waits for jobs of seconds
#   SLURM_CONF=/tmp/lce-slurm/slurm.conf snakemake --profile profiles/slurm-local --config ranks=2
executor: slurm
jobs: 100
keep-going: true
rerun-incomplete: true
latency-wait: 5  # local
slurm-status-command: squeue  # local
slurm-init-seconds-before-status-checks: 2  # local
default-resources:
  mem_mb: 2000
  runtime: 60
set-resources:
  simulate:
    mpi: "'srun --mpi=pmi2' if threads > 1 else None"
    cpus_per_task: 1
