"""Benchmark: canonical cases cold (empty JIT cache) and warm.

Prints JIT/setup time, mean time per step, total wall time and peak memory for
each case. Cold runs use a fresh, empty FFCx cache directory, so they include
every compilation; warm runs reuse it.

    python benchmarks/bench_cases.py [--cases freedericksz-published ...] [--ranks 1 2] [--modes cold warm]

Published-script reference on this 2-core machine: Fréedericksz ≈ 300 s cold
(≈ 250 s compiling one form) and 56 s solving; bending 23 min (gave up at
4.9 kV); buckling 27 min (gave up at 5.4 kV). The bilayer cases end where a
cell collapses (status `collapsed`, exit code 4; see README, Numerics):

    python benchmarks/bench_cases.py --cases bending-published buckling-published --ranks 1 2 --modes cold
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


def run(case: str, cache: Path, ranks: int, out: Path):
    env = dict(os.environ, XDG_CACHE_HOME=str(cache), OMP_NUM_THREADS="1")
    cmd = [sys.executable, "-m", "lce_core.cli", "run", str(ROOT / "config" / "cases" / f"{case}.yaml"),
           "--out", str(out), "--no-fields"]
    if ranks > 1:
        mpirun = Path(sys.executable).parent / "mpirun"
        cmd = [str(mpirun if mpirun.exists() else "mpirun"), "-n", str(ranks)] + cmd
    t0 = time.perf_counter()
    p = subprocess.run(["/usr/bin/time", "-v"] + cmd if Path("/usr/bin/time").exists() else cmd,
                       env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    log = p.stdout
    setup = re.search(r"setup ([\d.]+) s", log)
    steps = re.search(r"; (\d+) steps in ([\d.]+) s wall", log)
    status = log.strip().splitlines()[-1] if log.strip() else p.stderr[-300:]
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", p.stderr)
    nsteps = int(steps.group(1)) if steps else 0
    setup_s = float(setup.group(1)) if setup else float("nan")
    return {"case": case, "ranks": ranks, "wall_s": round(wall, 1), "setup_jit_s": round(setup_s, 1),
            "steps": nsteps,
            "mean_step_s": round((float(steps.group(2)) - setup_s) / nsteps, 4) if nsteps else None,
            "peak_rss_MiB": round(int(rss.group(1)) / 1024, 1) if rss else None,
            "exit_code": p.returncode, "status": status.split(";")[0]}


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", nargs="+", default=["freedericksz-published"])
    ap.add_argument("--ranks", nargs="+", type=int, default=[1])
    ap.add_argument("--modes", nargs="+", default=["cold", "warm"], choices=["cold", "warm"],
                    help="cold: empty JIT cache; warm: the cache of the preceding run")
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for case in args.cases:
            cache = tmp / f"cache-{case}"
            for ranks in args.ranks:
                for label in args.modes:
                    if label == "cold":
                        shutil.rmtree(cache, ignore_errors=True)
                    r = run(case, cache, ranks, tmp / f"{case}-{ranks}-{label}")
                    r["jit_cache"] = label
                    rows.append(r)
                    print(json.dumps(r), flush=True)
    print("\ncase                       ranks cache  wall[s]  setup+JIT[s]  steps  s/step   peak RSS[MiB]  status")
    for r in rows:
        print(f"{r['case']:26s} {r['ranks']:5d} {r['jit_cache']:5s} {r['wall_s']:8.1f} {r['setup_jit_s']:13.1f} "
              f"{r['steps']:6d} {r['mean_step_s'] or 0:7.4f} {r['peak_rss_MiB'] or 0:14.1f}  {r['status']}")


if __name__ == "__main__":
    main()
