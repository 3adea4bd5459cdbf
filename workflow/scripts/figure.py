"""Rule body: draw one paper figure from sweep datasets (logic in lce_core.figures)."""

from pathlib import Path

import xarray as xr

from lce_core.figures import kinds as figures

spec = snakemake.params.spec
datasets = {Path(p).stem: xr.open_dataset(p, engine="h5netcdf").load() for p in snakemake.input}
out = Path(snakemake.output.png).with_suffix("")
if spec["kind"] == "voltage_response":
    figures.voltage_response(
        datasets, out, responses=spec.get("responses", ["theta", "lambda1"]), title=spec.get("title", "")
    )
elif spec["kind"] == "mode_map":
    figures.mode_map(next(iter(datasets.values())), out, title=spec.get("title", ""))
elif spec["kind"] == "eigenvalue_paths":
    figures.eigenvalue_paths(datasets, out, title=spec.get("title", ""))
elif spec["kind"] == "stress_stretch":
    figures.stress_stretch(next(iter(datasets.values())), out, title=spec.get("title", ""))
with open(snakemake.log[0], "w") as log:
    print(f"{spec['kind']} from {', '.join(datasets)} → {out}", file=log)
