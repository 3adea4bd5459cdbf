# Local runs (picked up automatically as the workflow profile): `snakemake --cores 2`.
cores: 2
keep-going: true
rerun-incomplete: true
printshellcmds: false
show-failed-logs: true
