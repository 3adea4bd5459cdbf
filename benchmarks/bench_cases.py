"""Benchmark: canonical cases cold (empty JIT cache) and warm.

Prints JIT/setup time, mean time per step, total wall time and peak memory for
each case. Cold runs use a fresh, empty FFCx cache directory, so they include
every compilation; warm runs reuse it.

    python benchmarks/bench_cases.py [--cases freedericksz-published ...] [--ranks 1 2] [--modes cold warm]

Published-script reference on this 2-core machine: Fréedericksz ≈ 300 s cold
(≈ 250 s compiling one form) and 56 s solving; bending 23 min (gave up at
4.9 kV); buckling 27 min (gave up at 5.4 kV). The bilayer cases end where a
cell collapses (status `collapsed`, exit code 4; see docs/numerics.md):

    python benchmarks/bench_cases.py --cases bending-published buckling-published --ranks 1 2 --modes cold

Cost of the stability analysis (numerics.stability), warm cache, to 3 kV
(before the first instability, so no bisection enters):

    python benchmarks/bench_cases.py --cases buckling-published --modes warm \
        --stability off inertia eigen --set loading.phi_max=3000 loading.steps=100
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def run(case: str, cache: Path, ranks: int, out: Path, sets=()):
    env = dict(os.environ, XDG_CACHE_HOME=str(cache), OMP_NUM_THREADS="1")
    cmd = [
        sys.executable,
        "-m",
        "lce_core.cli",
        "run",
        str(ROOT / "config" / "cases" / f"{case}.yaml"),
        "--out",
        str(out),
        "--no-fields",
    ] + [a for kv in sets for a in ("--set", kv)]
    if ranks > 1:
        mpirun = Path(sys.executable).parent / "mpirun"
        cmd = [str(mpirun if mpirun.exists() else "mpirun"), "-n", str(ranks)] + cmd
    t0 = time.perf_counter()
    p = subprocess.run(
        ["/usr/bin/time", "-v"] + cmd if Path("/usr/bin/time").exists() else cmd,
        env=env,
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - t0
    log = p.stdout
    setup = re.search(r"setup ([\d.]+) s", log)
    steps = re.search(r"; (\d+) steps in ([\d.]+) s wall", log)
    status = log.strip().splitlines()[-1] if log.strip() else p.stderr[-300:]
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr)
    nsteps = int(steps.group(1)) if steps else 0
    setup_s = float(setup.group(1)) if setup else float("nan")
    stab = re.search(r"stability \((\w+)\)", log)
    return {
        "case": case,
        "ranks": ranks,
        "stability": stab.group(1) if stab else "off",
        "stability_s": _stability_time(out),
        "wall_s": round(wall, 1),
        "setup_jit_s": round(setup_s, 1),
        "steps": nsteps,
        "mean_step_s": round((float(steps.group(2)) - setup_s) / nsteps, 4) if nsteps else None,
        "peak_rss_MiB": round(int(rss.group(1)) / 1024, 1) if rss else None,
        "exit_code": p.returncode,
        "status": status.split(";")[0],
    }


def _stability_time(out: Path):
    """Time spent in stability assessments and bisections [s], from the history's attributes."""
    import h5py
    import numpy as np

    try:
        with h5py.File(out / "history.nc", "r") as f:
            return round(
                sum(
                    float(np.ravel(f.attrs.get(k, 0.0))[0]) for k in ("stability_time_s", "stability_bisection_time_s")
                ),
                1,
            )
    except OSError:
        return None


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", nargs="+", default=["freedericksz-published"])
    ap.add_argument("--ranks", nargs="+", type=int, default=[1])
    ap.add_argument(
        "--modes",
        nargs="+",
        default=["cold", "warm"],
        choices=["cold", "warm"],
        help="cold: empty JIT cache; warm: the cache of the preceding run",
    )
    ap.add_argument(
        "--stability",
        nargs="+",
        default=[None],
        choices=["off", "inertia", "eigen"],
        help="numerics.stability per run (default: the case file's)",
    )
    ap.add_argument(
        "--set",
        nargs="+",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="overrides for every run, e.g. loading.phi_max=3000",
    )
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for case in args.cases:
            cache = tmp / f"cache-{case}"
            for ranks in args.ranks:
                for label in args.modes:
                    for stab in args.stability:
                        if label == "cold":
                            shutil.rmtree(cache, ignore_errors=True)
                        sets = args.set + ([f"numerics.stability={stab}"] if stab else [])
                        r = run(case, cache, ranks, tmp / f"{case}-{ranks}-{label}-{stab}", sets)
                        r["jit_cache"] = label
                        rows.append(r)
                        print(json.dumps(r), flush=True)
    print(
        "\ncase                       ranks cache stability  wall[s]  stab[s]  setup+JIT[s]  steps  s/step"
        "   peak RSS[MiB]  status"
    )
    for r in rows:
        print(
            f"{r['case']:26s} {r['ranks']:5d} {r['jit_cache']:5s} {r['stability']:9s} {r['wall_s']:8.1f} "
            f"{r['stability_s'] or 0:8.1f} {r['setup_jit_s']:13.1f} {r['steps']:6d} {r['mean_step_s'] or 0:7.4f} "
            f"{r['peak_rss_MiB'] or 0:14.1f}  {r['status']}"
        )
    base = {(r["case"], r["ranks"], r["jit_cache"]): r["wall_s"] for r in rows if r["stability"] == "off"}
    for r in rows:
        key = (r["case"], r["ranks"], r["jit_cache"])
        if r["stability"] != "off" and key in base:
            print(
                f"stability {r['stability']:8s} on {r['case']}: +{100 * (r['wall_s'] / base[key] - 1):.0f} % wall time"
            )


if __name__ == "__main__":
    main()
