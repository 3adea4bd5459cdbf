"""The quick regression sweep: two coarse Fréedericksz runs, small enough for the test suite.

    python tests/regression_support.py --write   # regenerate tests/reference/thresholds-coarse.csv on purpose

Two runs of the canonical case on its 10x4 mesh, 100 steps to 8 kV; the table
is the aggregation's (every threshold column) and is compared with the
tolerances of the default config's `regression` section, as the default sweep
is (`make reference` regenerates both references).

The comparison itself is the workflow's (lce_core.analysis.regression, re-exported
as `rg` from here).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import pandas as pd
import yaml

from lce_core.analysis import regression as rg  # noqa: F401  (re-exported for the tests)

ROOT = Path(__file__).resolve().parent.parent

REFERENCE = ROOT / "tests" / "reference" / "thresholds-coarse.csv"
CONFIG = ROOT / "config" / "config.yaml"
SWEEP_NAME = "coarse_freedericksz"
SWEEP = {
    "case": str(ROOT / "config" / "cases" / "freedericksz-published.yaml"),
    "set": {"loading.phi_max": 8000.0, "loading.steps": 100, "output.fields": False},
    "grid": {"material.theta0": [5.0, 30.0]},
}


def regression_section() -> dict:
    """The tolerances the workflow uses (config/config.yaml, section regression)."""
    return yaml.safe_load(CONFIG.read_text())["regression"]


def compute(workdir=None) -> pd.DataFrame:
    import dolfinx_solver  # noqa: F401

    from lce_core.analysis.aggregate import aggregate
    from lce_core.params.case import load_case
    from lce_core.run.runner import run_case
    from lce_core.study.sweeps import expand

    runs = expand(SWEEP)
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(workdir or tmp)
        paths = []
        for r in runs:
            out = base / r["id"]
            run_case(load_case(SWEEP["case"], r["overrides"]), out, write_fields=False)
            paths.append(out / "history.nc")
        _, table = aggregate(SWEEP_NAME, runs, paths)
    return table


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
