"""Rule body: one curve comparison (lce_core.analysis.comparison), and its figure."""

from lce_core.analysis.comparison import write_comparison
from lce_core.figures.comparison import draw_comparison

sm = snakemake  # noqa: F821
name, spec = sm.wildcards.comparison, sm.params.spec
table, histories = write_comparison(
    name, spec, sm.params.labels, list(sm.input), sm.output.table, sm.output.units, sm.log[0]
)
draw_comparison(name, spec, sm.params.labels, histories, sm.output.png)
