"""Rule body: deformed-body panels coloured by θ for one run (Figs 6, 9, 12, 14)."""

from pathlib import Path

from lce_core.figures import kinds as figures

spec = snakemake.params.spec
snap = Path(snakemake.input.snapshots)
out = Path(snakemake.output.png).with_suffix("")
if snap.stat().st_size == 0:
    # the simulate job leaves an empty file where the run wrote no snapshots
    raise SystemExit(
        f"{snap} is empty: the run wrote no snapshots; snapshot panels need a serial run "
        "(ranks: 1) with output.fields: true"
    )
loads = spec.get("loads")
figures.snapshots(snap, out, loads=[v * 1e3 for v in loads] if loads else None, title=spec.get("title", ""))
with open(snakemake.log[0], "w") as log:
    print(f"snapshots of {snap} → {out}", file=log)
