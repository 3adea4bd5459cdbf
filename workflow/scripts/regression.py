"""Rule body: compare the threshold table with the reference (lce_core.analysis.regression)."""

from lce_core.analysis.regression import write_regression

write_regression(
    snakemake.input.table, snakemake.input.reference, snakemake.params.spec, snakemake.output[0], snakemake.log[0]
)
