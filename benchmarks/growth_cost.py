"""Benchmark: what the growth-rate analysis (numerics.growth_rates) adds to a run.

Runs one case three times, warm JIT cache, one rank, stability `eigen`: without the
growth analysis, with it on the same steps (numerics.growth_step_fraction 0), and
with it and the growth-resolving step cap (the default fraction); prints wall time,
steps, the stability analysis' share, the bisection time, the rate operator's
factorisations and the ratios of the wall times. Run it on an idle machine (a second simulation doubles every figure).

    python benchmarks/growth_cost.py                       # buckling-published to 4.2 kV, 140 steps
    python benchmarks/growth_cost.py --case buckling-mode2 --set loading.rate=0.01 loading.phi_max=3000 loading.steps=100

The machine's speed (for comparing absolute times between sessions):
`python ../shared/tools/lu_floor.py 100 10 q`, if that tool is at hand.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SETS = ("loading.phi_max=4200", "loading.steps=140", "numerics.stability=eigen")


def run(case: str, out: Path, sets) -> tuple[float, dict]:
    cmd = [sys.executable, "-m", "lce_core.cli", "run", str(ROOT / "config" / "cases" / f"{case}.yaml")]
    cmd += ["--out", str(out), "--no-fields"] + [a for kv in sets for a in ("--set", kv)]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode not in (0, 4):  # 4: collapsed, a status like any other here
        sys.exit(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr[-2000:]}")
    import xarray as xr

    with xr.open_dataset(out / "history.nc") as ds:
        attrs = dict(ds.attrs, steps=int(ds.sizes["time"]) - 1)  # the reference state is row 0
    return wall, attrs


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", default="buckling-published")
    ap.add_argument("--set", nargs="*", default=list(DEFAULT_SETS), help="KEY=VALUE overrides of both runs")
    ap.add_argument("--keep", type=Path, help="keep the three runs' outputs in this directory")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as scratch:
        tmp = args.keep or scratch
        run(args.case, Path(scratch) / "warm", [*args.set, "loading.steps=2"])  # fill the JIT cache
        rows = []
        variants = (
            ("off", ["numerics.growth_rates=false"]),
            ("on", ["numerics.growth_rates=true", "numerics.growth_step_fraction=0"]),
            ("resolved", ["numerics.growth_rates=true"]),  # and steps capped at fraction / s_max
        )
        for label, extra in variants:
            wall, a = run(args.case, Path(tmp) / label, [*args.set, *extra])
            rows.append((label, wall, a))
    print(f"case {args.case}, overrides {' '.join(args.set)}")
    print(
        f"{'growth':>8} {'wall [s]':>9} {'steps':>6} {'stability [s]':>14} {'bisection [s]':>14} "
        f"{'factorisations':>15}  status"
    )
    for label, wall, a in rows:
        print(
            f"{label:>8} {wall:9.1f} {a.get('steps', -1):6d} {a.get('stability_time_s', float('nan')):14.1f} "
            f"{a.get('stability_bisection_time_s', float('nan')):14.1f} {a.get('growth_factorisations', 0):15d}  "
            f"{a.get('status', '?')[:60]}"
        )
    base, grown, resolved = (r[1] for r in rows)
    print(f"the growth analysis adds {100.0 * (grown / base - 1.0):.0f} % (ratio {grown / base:.2f});")
    print(
        f"with the growth-resolving steps as well, {100.0 * (resolved / base - 1.0):.0f} % (ratio {resolved / base:.2f})"
    )


if __name__ == "__main__":
    main()
