"""Rule body: deformed-body panels coloured by θ for one run (Figs 6, 9, 12, 14)."""
from pathlib import Path

from lce_core import figures

spec = snakemake.params.spec  # noqa: F821
snap = Path(snakemake.input[0]).parent / "snapshots.nc"  # noqa: F821
out = Path(snakemake.output.png).with_suffix("")  # noqa: F821
if not snap.exists():
    raise SystemExit(f"{snap} is missing: snapshot panels need a serial run with output.fields: true")
loads = spec.get("loads")
figures.snapshots(snap, out, loads=[v * 1e3 for v in loads] if loads else None, title=spec.get("title", ""))
with open(snakemake.log[0], "w") as log:  # noqa: F821
    print(f"snapshots of {snap} → {out}", file=log)
