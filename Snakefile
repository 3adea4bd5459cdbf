# Parameter-study workflow for the electro-viscoelastic LCE solver.
#   snakemake --cores 2                              quick default sweep (config/config.yaml)
#   snakemake --cores 2 --configfile config/paper.yaml   every sweep behind the paper's figures
#   snakemake --report results/report.html           HTML report with figures and thresholds
#   snakemake --cores 2 regress                      compare the thresholds with tests/reference
# A config file given with --configfile is the whole study: config/config.yaml
# is read only when none is given, since Snakemake would merge the two key by
# key and the default sweeps would run as well. --config key=value still
# overrides single values of whichever file is used.
from snakemake.utils import min_version

min_version("9.0")


if not workflow.config_settings.configfiles:

    configfile: "config/config.yaml"


report: "workflow/report/workflow.rst"


include: "workflow/rules/common.smk"
include: "workflow/rules/simulate.smk"
include: "workflow/rules/aggregate.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/regress.smk"


rule all:
    input:
        f"{RES}/thresholds.csv",
        expand(f"{RES}/datasets/{{sweep}}.nc", sweep=list(SWEEPS)),
        expand(f"{RES}/figures/{{figure}}.png", figure=list(config["figures"])),
        expand(f"{RES}/figures/{{snap}}.png", snap=list(config.get("snapshots", {}))),
    default_target: True
