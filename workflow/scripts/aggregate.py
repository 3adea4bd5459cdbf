"""Rule body: aggregate one sweep (lce_core.analysis.aggregate)."""

from lce_core.analysis.aggregate import aggregate_sweep

aggregate_sweep(
    snakemake.wildcards.sweep,
    snakemake.params.runs,
    list(snakemake.input),
    snakemake.output.dataset,
    snakemake.output.table,
    snakemake.log[0],
    n_points=snakemake.params.points,
)
