# Curve comparisons (config `comparisons`): the response curves of labelled runs of
# one case against a reference run's, with each run's localisation record.
#   snakemake --cores 2 --configfile config/paper.yaml   (comparison bending_formulations)
# Each run becomes a sweep of its own, comparison-<name>-<label>
# (lce_core.analysis.comparison.comparison_sweeps), added to config["sweeps"], so it
# is simulated, checked and aggregated like every run and shared with any identical
# run of another sweep (same Case.digest). Include this file after convergence.smk,
# whose schema check of the whole config comes first, and BEFORE common.smk.
# Rule `comparison` writes {results}/comparisons/<name>.csv (+ .units.json) and .png.
import sys
from pathlib import Path

sys.path.insert(0, str(Path(workflow.current_basedir).parents[1]))
from lce_core.analysis.comparison import comparison_problem, comparison_sweeps, run_ids, run_sweep_names  # noqa: E402

COMPARISONS = config.get("comparisons", {})
for _name, _spec in COMPARISONS.items():
    _problem = comparison_problem(_name, _spec)
    if _problem:
        raise WorkflowError(_problem)
_RUN_SWEEPS = comparison_sweeps(config)
_clash = sorted(set(_RUN_SWEEPS) & set(config.get("sweeps", {})))
if _clash:
    raise WorkflowError(f"config sweeps.{_clash[0]}: the name is taken by a comparison run; rename the sweep")
config["sweeps"] = {**config.get("sweeps", {}), **_RUN_SWEEPS}
# (label, sweep, run id) per run of each comparison, in the config's order
COMPARED = {}
for _name, _spec in COMPARISONS.items():
    _sweeps, _ids = run_sweep_names(_name, _spec), run_ids(_spec)
    COMPARED[_name] = [(lab, _sweeps[lab], _ids[lab]) for lab in _spec["runs"]]

COMPARISON_TARGETS = [f"{config['results']}/comparisons/{c}.{ext}" for c in COMPARISONS for ext in ("csv", "png")]


rule comparison:
    input:
        lambda w: [history(s, r) for _, s, r in COMPARED[w.comparison]],
    output:
        table=report(
            f"{config['results']}/comparisons/{{comparison}}.csv",
            category="Comparisons",
            caption="../report/comparison.rst",
        ),
        units=f"{config['results']}/comparisons/{{comparison}}.units.json",
        png=report(
            f"{config['results']}/comparisons/{{comparison}}.png",
            category="Comparisons",
            caption="../report/comparison.rst",
        ),
    log:
        f"{config['results']}/logs/comparisons/{{comparison}}.log",
    benchmark:
        f"{config['results']}/benchmarks/comparisons/{{comparison}}.tsv"
    wildcard_constraints:
        comparison="|".join(COMPARISONS) or "NO_COMPARISONS",
    conda:
        "../envs/lce.yaml"
    params:
        spec=lambda w: COMPARISONS[w.comparison],
        labels=lambda w: [lab for lab, _, _ in COMPARED[w.comparison]],
    message:
        "curve comparison {wildcards.comparison}"
    script:
        "../scripts/comparison.py"
