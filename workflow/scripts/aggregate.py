"""Rule body: aggregate one sweep (logic in lce_core.analysis.aggregate)."""
import sys

from lce_core.analysis.aggregate import aggregate, write_dataset

with open(snakemake.log[0], "w") as log:  # noqa: F821
    sys.stderr = log
    ds, table = aggregate(snakemake.wildcards.sweep, snakemake.params.runs, list(snakemake.input),  # noqa: F821
                          n_points=snakemake.params.points)  # noqa: F821
    write_dataset(ds, snakemake.output.dataset)  # noqa: F821
    table.to_csv(snakemake.output.table, index=False)  # noqa: F821
    print(table.to_string(), file=log)
