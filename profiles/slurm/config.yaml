# Cluster runs with snakemake-executor-plugin-slurm:
#   pip install snakemake-executor-plugin-slurm
#   snakemake --profile profiles/slurm --configfile config/paper.yaml --config ranks=4
# Each simulation job asks for `tasks` MPI ranks (config `ranks`); rule resources
# (mem_mb, runtime in minutes) come from workflow/rules/simulate.smk and can be
# overridden here per rule. Set your account and partition below.
executor: slurm
jobs: 100
keep-going: true
rerun-incomplete: true
latency-wait: 60
default-resources:
  slurm_account: "your_account"
  slurm_partition: "your_partition"
  mem_mb: 2000
  runtime: 60
set-resources:
  simulate:
    mpi: "srun"
