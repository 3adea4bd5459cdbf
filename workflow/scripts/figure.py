"""Rule body: draw one paper figure from sweep datasets (lce_core.figures.kinds)."""

from lce_core.figures.kinds import paper_figure

paper_figure(snakemake.params.spec, list(snakemake.input), snakemake.output.png, snakemake.log[0])
