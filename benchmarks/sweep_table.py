"""Cost of every run of a study: steps, Newton iterations, wall time and how it ended.

    python benchmarks/sweep_table.py results/paper [--csv out.csv]

Reads every `runs/<sweep>/<run>/history.nc` under the results directory (runs
still going are listed as `running`) and prints one row per run, sorted by
wall time, with the totals per case type and for the whole study. The wall
time is the run's own (`wall_time_s`, setup and JIT included), so the sum is
the study's CPU time on one rank per run; the study's wall time on N cores
is about that sum over N.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd
import xarray as xr

from lce_core.analysis.columns import status_kind


def run_row(path: Path, root: Path) -> dict:
    with xr.open_dataset(path) as ds:
        return {
            "run": str(path.parent.relative_to(root / "runs")),
            "case": ds.attrs.get("param_case", ""),
            "steps": int(ds.sizes.get("time", 1)) - 1,  # the first record is the reference state
            "newton_iterations": int(ds["newton_iterations"].sum()) if "newton_iterations" in ds else 0,
            "wall_s": float(ds.attrs.get("wall_time_s", float("nan"))),
            "status": status_kind(ds.attrs.get("status", "")),
        }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path, help="results directory of a study (holds runs/)")
    ap.add_argument("--csv", type=Path, help="also write the table here")
    args = ap.parse_args(argv)
    paths = sorted((args.results / "runs").glob("*/*/history.nc"))
    if not paths:
        print(f"no runs/<sweep>/<run>/history.nc under {args.results}", file=sys.stderr)
        return 2
    table = pd.DataFrame([run_row(p, args.results) for p in paths]).sort_values("wall_s", ascending=False)
    table["s_per_iteration"] = table["wall_s"] / table["newton_iterations"].clip(lower=1)
    with pd.option_context("display.max_rows", None, "display.width", 200):
        print(table.to_string(index=False, float_format=lambda v: f"{v:.2f}"))
        by_case = table.groupby("case")[["steps", "newton_iterations", "wall_s"]].sum()
        by_case["runs"] = table.groupby("case").size()
        print("\nper case type:")
        print(by_case.to_string(float_format=lambda v: f"{v:.1f}"))
    print(
        f"\n{len(table)} runs ({', '.join(f'{n} {k}' for k, n in table['status'].value_counts().items())}); "
        f"{table['steps'].sum()} steps, {table['newton_iterations'].sum()} Newton iterations, "
        f"{table['wall_s'].sum():.0f} s of run wall time"
    )
    if args.csv:
        table.to_csv(args.csv, index=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
