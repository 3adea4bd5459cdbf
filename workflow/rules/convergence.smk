# Convergence studies (config `convergence`): a threshold on a sequence of
# refinement levels, its observed order and Richardson-extrapolated value.
#   snakemake --cores 2 --configfile config/convergence.yaml
# Each level of a study becomes a sweep of its own, convergence-<study>-<level>,
# e.g. convergence-buckling_mesh-nx~40__ny~4 with the one run nx~40__ny~4
# (lce_core.analysis.convergence.study_sweeps), added to config["sweeps"]: the
# levels are then simulated, checked and aggregated like every run, and a level
# identical to another sweep's run (same Case.digest) is computed once.
# Include this file BEFORE common.smk, which builds the run table from
# config["sweeps"]. Rule `convergence` reads the levels' histories, computes
# their thresholds with the aggregation's code (run_thresholds) and writes
# {results}/convergence/<study>.csv (+ .units.json) and .png.
import sys
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(workflow.current_basedir).parents[1]))
from lce_core.analysis.convergence import level_ids, level_sweep_names, study_problem, study_sweeps  # noqa: E402
from lce_core.study.workflow_config import config_error  # noqa: E402

# common.smk checks the config again once the level sweeps are in; this check
# comes first so that a malformed convergence section is reported, not tripped on.
_problem = config_error(
    config, yaml.safe_load(Path(workflow.current_basedir, "../schemas/config.schema.yaml").read_text())
)
if _problem:
    raise WorkflowError(_problem)

STUDIES = config.get("convergence", {})
for _name, _study in STUDIES.items():
    _problem = study_problem(_name, _study)
    if _problem:
        raise WorkflowError(_problem)
_LEVEL_SWEEPS = study_sweeps(config)
_clash = sorted(set(_LEVEL_SWEEPS) & set(config.get("sweeps", {})))
if _clash:
    raise WorkflowError(f"config sweeps.{_clash[0]}: the name is taken by a convergence level; rename the sweep")
config["sweeps"] = {**config.get("sweeps", {}), **_LEVEL_SWEEPS}
# (level sweep, run id) per level of each study, coarse to fine
LEVELS = {n: list(zip(level_sweep_names(n, st), level_ids(st))) for n, st in STUDIES.items()}

CONVERGENCE_TARGETS = [f"{config['results']}/convergence/{s}.{ext}" for s in STUDIES for ext in ("csv", "png")]


rule convergence:
    input:
        lambda w: [history(s, r) for s, r in LEVELS[w.study]],
    output:
        table=report(
            f"{config['results']}/convergence/{{study}}.csv",
            category="Convergence",
            caption="../report/convergence.rst",
        ),
        units=f"{config['results']}/convergence/{{study}}.units.json",
        png=report(
            f"{config['results']}/convergence/{{study}}.png",
            category="Convergence",
            caption="../report/convergence.rst",
        ),
    log:
        f"{config['results']}/logs/convergence/{{study}}.log",
    benchmark:
        f"{config['results']}/benchmarks/convergence/{{study}}.tsv"
    wildcard_constraints:
        study="|".join(STUDIES) or "NO_STUDIES",
    conda:
        "../envs/lce.yaml"
    params:
        study=lambda w: STUDIES[w.study],
        runs=lambda w: [r for _, r in LEVELS[w.study]],
        overrides=lambda w: [RUNS[s][r]["overrides"] for s, r in LEVELS[w.study]],
    message:
        "convergence study {wildcards.study}"
    script:
        "../scripts/convergence.py"
