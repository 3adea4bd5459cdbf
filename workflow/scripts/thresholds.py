"""Rule body: concatenate the per-sweep threshold tables into one tidy table."""
import pandas as pd

tables = [pd.read_csv(p) for p in snakemake.input]  # noqa: F821
out = pd.concat(tables, ignore_index=True, sort=False)
out.to_csv(snakemake.output[0], index=False)  # noqa: F821
with open(snakemake.log[0], "w") as log:  # noqa: F821
    print(out.to_string(), file=log)
