"""Error-controlled steps against the nominal ones: cost and how far the curves move.

    python benchmarks/step_control.py config/cases/buckling-published.yaml \
        --tolerance 0.05 --growth 4 --out /tmp/stepcontrol [--set numerics.stability=inertia]

Runs the case twice, one after the other in this machine's otherwise idle
state (`lce run`, one rank): with the nominal steps (`numerics.step_tolerance
0`) and with the step controller (`step_tolerance`, `step_growth_limit`).
An output directory that already holds a finished history is reused, so the
comparison can be repeated without rerunning. Printed: steps, Newton
iterations and wall time of each run (setup and JIT included); every
threshold of the case type with its relative change; and the largest
difference of each response curve over the common load range, relative to
the largest |value| of the fixed-step curve (|λ1 - 1| for λ1), with the load
where it occurs. The issue's bar is 1 % for θ crossings and λ1.
"""

from __future__ import annotations

import argparse
import hashlib
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from lce_core.analysis.aggregate import load_axis, load_history, run_thresholds

RESPONSES = ("lambda1", "theta", "tip_rotation", "midline_amplitude")


def run(case, out: Path, sets: list[str]) -> float:
    history = out / "history.nc"
    if history.exists():
        return float("nan")
    out.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "lce_core.cli", "run", case, "--out", str(out)]
    for s in sets:
        cmd += ["--set", s]
    t0 = time.perf_counter()
    with open(out / "run.log", "w") as log:
        subprocess.run(cmd, check=False, stdout=log, stderr=subprocess.STDOUT)
    return time.perf_counter() - t0


def curve_differences(ref, other) -> dict:
    axis = load_axis(ref)
    x_ref, x_other = ref[axis].values, other[axis].values
    top = min(x_ref.max(), x_other.max())
    keep = x_ref <= top
    out = {}
    for name in RESPONSES:
        if name not in ref or name not in other:
            continue
        a = ref[name].values[keep]
        b = np.interp(x_ref[keep], x_other, other[name].values)
        scale = np.max(np.abs(a - 1.0)) if name == "lambda1" else np.max(np.abs(a))
        i = int(np.argmax(np.abs(b - a)))
        out[name] = (float(np.abs(b - a)[i] / scale), float(x_ref[keep][i]), float(top))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("case")
    ap.add_argument("--tolerance", type=float, required=True, help="numerics.step_tolerance of the controlled run")
    ap.add_argument("--growth", type=float, default=4.0, help="numerics.step_growth_limit of the controlled run")
    ap.add_argument("--out", type=Path, required=True, help="directory for the two runs")
    ap.add_argument("--set", nargs="*", default=[], metavar="SECTION.KEY=VALUE", help="overrides for both runs")
    args = ap.parse_args(argv)
    if args.tolerance <= 0:
        ap.error("--tolerance must be > 0 (0 is the fixed-step run itself)")
    # the overrides are part of a run's name, so a reused directory is the same run
    stem = Path(args.case).stem + (
        "-" + hashlib.sha256(" ".join(sorted(args.set)).encode()).hexdigest()[:8] if args.set else ""
    )
    fixed_dir = args.out / f"{stem}-fixed"
    ctrl_dir = args.out / f"{stem}-tol{args.tolerance:g}-growth{args.growth:g}"
    runs = {
        "fixed": (fixed_dir, [*args.set, "numerics.step_tolerance=0"]),
        "controlled": (
            ctrl_dir,
            [*args.set, f"numerics.step_tolerance={args.tolerance}", f"numerics.step_growth_limit={args.growth}"],
        ),
    }
    data = {}
    for label, (out, sets) in runs.items():
        run(args.case, out, sets)
        if not (out / "history.nc").exists():
            print(f"{label}: no history in {out} (see {out / 'run.log'})", file=sys.stderr)
            return 1
        data[label] = load_history(out / "history.nc")
    print(f"{'run':<11} {'steps':>6} {'Newton':>7} {'wall [s]':>9}  end")
    for label, ds in data.items():
        its = int(ds["newton_iterations"].sum())
        wall = float(ds.attrs.get("wall_time_s", float("nan")))
        print(f"{label:<11} {ds.sizes['time'] - 1:>6} {its:>7} {wall:>9.1f}  {ds.attrs.get('status', '')[:90]}")
    ta, tb = run_thresholds(data["fixed"]), run_thresholds(data["controlled"])
    print("\nthreshold                      fixed   controlled   relative change")
    for key, a in ta.items():
        b = tb.get(key)
        if isinstance(a, bool) or not isinstance(a, (int, float)) or not isinstance(b, (int, float)):
            continue
        rel = abs(b - a) / abs(a) if a else float("nan")
        print(f"{key:<28} {a:>9.4g} {b:>12.4g}   {100 * rel:8.3f} %")
    print("\ncurve      max |Δ| / max |ref|   at load   (common range up to)")
    for name, (rel, where, top) in curve_differences(data["fixed"], data["controlled"]).items():
        print(f"{name:<18} {100 * rel:8.3f} %   {where:10.4g}   ({top:.4g})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
