"""Rule body: one convergence study (lce_core.analysis.convergence), and its figure."""

from lce_core.analysis.convergence import write_study
from lce_core.figures.convergence import convergence_figure

sm = snakemake  # noqa: F821
name = sm.wildcards.study
table, measure = write_study(
    name,
    sm.params.study,
    sm.params.runs,
    sm.params.overrides,
    list(sm.input),
    sm.output.table,
    sm.output.units,
    sm.log[0],
)
convergence_figure(table, measure, sm.output.png, title=f"convergence study {name}")
