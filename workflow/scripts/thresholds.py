"""Rule body: concatenate the per-sweep threshold tables into one tidy table (lce_core.analysis.aggregate)."""

from lce_core.analysis.aggregate import collect_tables

collect_tables(list(snakemake.input), snakemake.output[0], snakemake.log[0])
