"""Rule body: one convergence study (logic in lce_core.analysis.convergence)."""

import json
import sys

from lce_core.analysis.aggregate import load_history, run_thresholds
from lce_core.analysis.convergence import COLUMN_UNITS, study_table
from lce_core.figures.convergence import convergence_figure
from lce_core.params.case import load_case

sm = snakemake  # noqa: F821
study = sm.params.study
with open(sm.log[0], "w") as log:
    sys.stderr = log
    rows = [run_thresholds(load_history(p)) for p in sm.input]  # the aggregation's thresholds
    cases = [load_case(study["case"], o) for o in sm.params.overrides]
    table, measure = study_table(cases[0].case, sm.params.runs, cases, rows, study["thresholds"], study.get("measure"))
    table.to_csv(sm.output.table, index=False)
    units = {"columns": COLUMN_UNITS, "measure": measure, "thresholds": dict(zip(table["threshold"], table["unit"]))}
    with open(sm.output.units, "w") as f:
        json.dump(units, f, indent=2, ensure_ascii=False)
    convergence_figure(table, measure, sm.output.png, title=f"convergence study {sm.wildcards.study}")
    print(table.to_string(), file=log)
