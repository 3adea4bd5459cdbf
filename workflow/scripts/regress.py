"""Rule body: print the regression table and fail naming every threshold beyond its tolerance."""
import sys

from lce_core.analysis import regression as rg

table = rg.read_comparison(snakemake.input[0])  # noqa: F821
print(rg.render(table))
bad = rg.failures(table)
if bad:
    print(f"regress: {len(bad)} failed comparison(s) in {snakemake.input[0]}:", *bad, sep="\n  ", file=sys.stderr)  # noqa: F821
    sys.exit(1)
print(f"regress: all {len(table)} comparisons within tolerance")
