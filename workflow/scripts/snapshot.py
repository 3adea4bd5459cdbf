"""Rule body: deformed-body panels coloured by θ for one run (Figs 6, 9, 12, 14; lce_core.figures.kinds)."""

from lce_core.figures.kinds import snapshot_figure

snapshot_figure(snakemake.params.spec, snakemake.input.snapshots, snakemake.output.png, snakemake.log[0])
