"""The coarse regression sweep (tests/reference/coarse.yaml): every case type, small
enough for the test suite, and the regeneration of the references.

    python tests/regression_support.py                      # compute the coarse table and print it
    python tests/regression_support.py --require-clean      # exit 2 if the tree has uncommitted changes
    python tests/regression_support.py --update-references "why"   # what `make reference` runs

The coarse table is computed as the workflow computes one (each sweep's runs,
`lce_core.analysis.aggregate.aggregate_sweep`, the tables collected by
`collect_tables`), in this process, and is compared with the tolerances of the
default config's `regression` section, as the default sweep is.

`--update-references` (after `snakemake --cores 2` has computed the default
sweep's results/thresholds.csv) computes the coarse table into
results/thresholds-coarse.csv, compares both tables with their references, and
hands them to `lce_core.analysis.regression.update_reference`: the changelog
gains an entry naming every threshold that moved beyond its tolerance (old →
new), and the tables become the references. It refuses an uncommitted tree
(outside results/), whose code version would not say what computed them.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

from lce_core.analysis import regression as rg

ROOT = Path(__file__).resolve().parent.parent

REFERENCE_DIR = ROOT / "tests" / "reference"
REFERENCE = REFERENCE_DIR / "thresholds-coarse.csv"
DEFAULT_REFERENCE = REFERENCE_DIR / "thresholds.csv"
CHANGELOG = REFERENCE_DIR / "CHANGELOG.md"
COARSE = REFERENCE_DIR / "coarse.yaml"
CONFIG = ROOT / "config" / "config.yaml"


def regression_section() -> dict:
    """The tolerances the workflow uses (config/config.yaml, section regression)."""
    return yaml.safe_load(CONFIG.read_text())["regression"]


def coarse_config() -> dict:
    return yaml.safe_load(COARSE.read_text())


def compute(workdir=None, config=None):
    """The threshold table of the coarse sweep (as read back from its CSV, cells as text)."""
    import dolfinx_solver  # noqa: F401  (before dolfinx and petsc4py)

    from lce_core.analysis.aggregate import aggregate_sweep, collect_tables
    from lce_core.params.case import load_case
    from lce_core.run.runner import run_case
    from lce_core.study.sweeps import expand

    config = config or coarse_config()
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(workdir or tmp)
        tables = []
        for name, sweep in config["sweeps"].items():
            runs = expand(sweep)
            paths = []
            for r in runs:
                out = base / "runs" / name / r["id"]
                run_case(load_case(ROOT / sweep["case"], r["overrides"]), out, write_fields=False)
                paths.append(out / "history.nc")
            table = base / "tables" / f"{name}.csv"
            table.parent.mkdir(parents=True, exist_ok=True)
            aggregate_sweep(
                name,
                runs,
                paths,
                base / "datasets" / f"{name}.nc",
                table,
                base / "tables" / f"{name}.log",
                n_points=config["voltage_points"],
            )
            tables.append(table)
        out = base / "thresholds.csv"
        collect_tables(tables, out, base / "thresholds.log")
        return rg.read_table(out)


def git_version() -> str:
    return subprocess.run(
        ["git", "describe", "--always", "--dirty"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.strip()


def require_clean() -> int:
    dirty = rg.dirty_paths(ROOT)
    if dirty:
        print(
            "make reference: the tree has uncommitted changes (results/ aside); commit them first, so that the "
            "code version in the changelog names the code that computed the references:\n  " + "\n  ".join(dirty),
            file=sys.stderr,
        )
        return 2
    return 0


def update_references(message: str) -> int:
    """`make reference`: the coarse table computed, both tables compared and made the references."""
    if require_clean():
        return 2
    new_default = ROOT / "results" / "thresholds.csv"
    if not new_default.exists():
        print(f"make reference: no {new_default} (run snakemake --cores 2 first)", file=sys.stderr)
        return 2
    new_coarse = ROOT / "results" / "thresholds-coarse.csv"
    compute().to_csv(new_coarse, index=False)
    moved = rg.update_reference(
        [(new_default, DEFAULT_REFERENCE), (new_coarse, REFERENCE)],
        regression_section(),
        CHANGELOG,
        message,
        git_version(),
    )
    for name, lines in moved.items():
        print(f"{name}: " + (f"{len(lines)} moved beyond tolerance" if lines else "nothing moved beyond tolerance"))
        for line in lines:
            print(f"  {line}")
    print(f"wrote {DEFAULT_REFERENCE.relative_to(ROOT)}, {REFERENCE.relative_to(ROOT)}; {CHANGELOG.relative_to(ROOT)}")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    group = ap.add_mutually_exclusive_group()
    group.add_argument("--require-clean", action="store_true", help="exit 2 if the tree is not committed")
    group.add_argument("--update-references", metavar="MESSAGE", help="what `make reference MSG=...` runs")
    args = ap.parse_args(argv)
    if args.require_clean:
        return require_clean()
    if args.update_references is not None:
        if not args.update_references.strip():
            print('make reference needs a reason: make reference MSG="why"', file=sys.stderr)
            return 2
        return update_references(args.update_references)
    print(compute().to_string(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
