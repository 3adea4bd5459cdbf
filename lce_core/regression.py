"""Regression of the threshold table on a coarse Fréedericksz sweep.

    python -m lce_core.regression --write   # regenerate tests/reference/thresholds-coarse.csv on purpose

The sweep is small enough for the test suite (two runs of the canonical case on
its 10x4 mesh, 100 steps to 8 kV). Tolerances (`TOLERANCES`) are absolute, in kV:
the thresholds are interpolated between 80 V steps, and legitimate changes of
numerics (tolerances, predictor) move them by far less than that.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = ROOT / "tests" / "reference" / "thresholds-coarse.csv"
SWEEP = {"case": str(ROOT / "config" / "cases" / "freedericksz-published.yaml"),
         "set": {"loading.phi_max": 8000.0, "loading.steps": 100, "output.fields": False},
         "grid": {"material.theta0": [5.0, 30.0]}}
COLUMNS = ["run", "theta0", "freedericksz_onset_kV", "freedericksz_mid_kV", "freedericksz_complete_kV"]
TOLERANCES = {"freedericksz_onset_kV": 0.02, "freedericksz_mid_kV": 0.02, "freedericksz_complete_kV": 0.03}


def compute(workdir=None) -> pd.DataFrame:
    import dolfinx_solver  # noqa: F401

    from .analysis.aggregate import aggregate
    from .parameters import load_case
    from .runner import run_case
    from .sweeps import expand
    runs = expand(SWEEP)
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(workdir or tmp)
        paths = []
        for r in runs:
            out = base / r["id"]
            run_case(load_case(SWEEP["case"], r["overrides"]), out, write_fields=False)
            paths.append(out / "history.nc")
        _, table = aggregate("regression", runs, paths)
    return table[COLUMNS]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help=f"overwrite {REFERENCE.relative_to(ROOT)}")
    args = ap.parse_args(argv)
    table = compute()
    print(table.to_string(index=False))
    if args.write:
        REFERENCE.parent.mkdir(parents=True, exist_ok=True)
        table.to_csv(REFERENCE, index=False, float_format="%.6f")
        print(f"wrote {REFERENCE}")


if __name__ == "__main__":
    main()
