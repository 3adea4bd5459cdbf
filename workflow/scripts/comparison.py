"""Rule body: one curve comparison (logic in lce_core.analysis.comparison)."""

import json
import sys

from lce_core.analysis.aggregate import load_history
from lce_core.analysis.comparison import COLUMN_UNITS, DEFAULT_LOCALISATION_RATIO, comparison_table
from lce_core.figures.comparison import comparison_figure

sm = snakemake  # noqa: F821
spec = sm.params.spec
labels = list(sm.params.labels)
with open(sm.log[0], "w") as log:
    sys.stderr = log
    histories = [load_history(p) for p in sm.input]
    ratio = spec.get("localisation_ratio", DEFAULT_LOCALISATION_RATIO)
    table = comparison_table(
        sm.wildcards.comparison, labels, histories, spec["reference"], spec["curves"], spec["up_to"], ratio
    )
    table.to_csv(sm.output.table, index=False)
    units = {
        "columns": COLUMN_UNITS,
        "localisation_ratio": ratio,
        "runs": {lab: dict(spec["runs"][lab]) for lab in labels},
        "set": dict(spec.get("set", {})),
        "case_file": spec["case"],
        "code_version": histories[0].attrs.get("code_version", ""),
    }
    with open(sm.output.units, "w") as f:
        json.dump(units, f, indent=2, ensure_ascii=False)
    comparison_figure(
        labels,
        histories,
        spec["reference"],
        spec["curves"],
        spec["up_to"],
        ratio,
        sm.output.png,
        title=f"comparison {sm.wildcards.comparison} (reference {spec['reference']})",
    )
    print(table.to_string(), file=log)
