"""Compare a threshold table with a reference table, run by run and threshold by threshold.

    lce regress NEW.csv REFERENCE.csv [--config config/config.yaml] [--out comparison.csv]
    python -m lce_core.analysis.regression NEW.csv REFERENCE.csv [...]   # the same

pandas only (no dolfinx): used on CSV tables as written by the aggregation (one
row per run) by the workflow's `regression` and `regress` rules (`write_regression`,
`check_regression`), by the command line above (any two tables, with the
tolerances of a config's `regression` section; exit 1 naming every failed
comparison, 2 on bad input) and by tests/test_regression.py; `update_reference`
makes new tables the references (`make reference`), recording in the changelog
every threshold that moved beyond its tolerance, old → new.

Which columns are thresholds. The key is (sweep, run); `case` names the case
type and groups the report. The sweep axes (theta0, rate, ...) are inputs: they
are read off the run ids (`theta0~30__rate~0.1`), so a sweep over a new axis
needs no configuration. Columns listed in `ignore` are left out too (the
default config ignores `steps`: the number of accepted steps follows the step
control, not the physics; a run that ends differently shows in `status` and
`final_load`). Every other column is a threshold:

- `status` is compared by its kind, the leading word (completed, diverged,
  collapsed, unstable, failed): the rest of the text is the load where the run stopped,
  which `final_load` carries with a tolerance;
- numbers are compared with the declared tolerance, |new - ref| <= abs + rel |ref|
  (abs in the threshold's unit), or exactly (`exact`: integers, mode numbers);
- list-valued cells ("2.180;2.850") are compared element by element with the
  same tolerance; a different number of elements is a failure;
- a column with no declared tolerance is compared exactly and its rows say so
  ("exact (no tolerance declared)"): a new column (say a critical voltage) is
  reported at once, and it passes as long as it does not change, but a
  tolerance in some unit cannot be guessed for it; declare one in the config.

A threshold applies to a case type when some run of that type has a value for
it in either table (a buckling mode is not a threshold of a Fréedericksz run);
for each case type the comparison has one row per run and applicable threshold.
A run, or a column, present in one table only gives rows that fail with a
status saying which table lacks it: nothing is dropped silently.
"""

from __future__ import annotations

import argparse
import datetime
import math
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import yaml

from lce_core.analysis.columns import status_kind, unit

KEY = ["sweep", "run"]
CASE = "case"
STATUS = "status"
COLUMNS = ["case", "sweep", "run", "threshold", "unit", "reference", "value", "difference", "tolerance", "ok", "status"]


@dataclass(frozen=True)
class Tolerance:
    abs: float = 0.0
    rel: float = 0.0
    exact: bool = False
    declared: bool = True

    @classmethod
    def parse(cls, spec) -> "Tolerance":
        """`exact`, or a mapping with `abs` and/or `rel` (as in the config's regression section)."""
        if spec == "exact":
            return cls(exact=True)
        if isinstance(spec, dict) and spec and set(spec) <= {"abs", "rel"}:
            return cls(abs=float(spec.get("abs", 0.0)), rel=float(spec.get("rel", 0.0)))
        raise ValueError(f"a tolerance is 'exact' or {{abs: ..., rel: ...}}, got {spec!r}")

    def allows(self, ref: float, new: float) -> bool:
        if self.exact:
            return ref == new
        return abs(new - ref) <= self.abs + self.rel * abs(ref)

    def describe(self, unit: str) -> str:
        if self.exact:
            return "exact" if self.declared else "exact (no tolerance declared)"
        parts = []
        if self.abs:
            # a dimensionless unit ("1") is not written after the number
            parts.append(f"{self.abs:g}" + ("" if unit.startswith("1") or not unit else f" {unit}"))
        if self.rel:
            parts.append(f"{100 * self.rel:g} %")
        if not parts:
            return "±0"
        return "±" + (parts[0] if len(parts) == 1 else "(" + " + ".join(parts) + ")")


UNDECLARED = Tolerance(exact=True, declared=False)


@dataclass(frozen=True)
class Spec:
    """Tolerances per threshold column, and the columns that are not thresholds."""

    tolerances: dict
    ignore: tuple = ()

    @classmethod
    def from_config(cls, section: dict) -> "Spec":
        """From the `regression` section of the workflow config."""
        tols = {name: Tolerance.parse(t) for name, t in (section.get("tolerances") or {}).items()}
        return cls(tolerances=tols, ignore=tuple(section.get("ignore") or ()))

    def tolerance(self, column: str) -> Tolerance:
        return self.tolerances.get(column, UNDECLARED)


def read_table(path) -> pd.DataFrame:
    """A threshold table as text, so that "2.180" stays a list of one voltage."""
    return pd.read_csv(path, dtype=str, keep_default_na=False)


def _cell(v):
    """A cell as a tuple of floats (empty: no value), or as a string when it is text."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ()
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return (float(v),)
    s = str(v).strip()
    if not s:
        return ()
    try:
        values = tuple(float(p) for p in s.split(";"))
    except ValueError:
        return s
    return () if all(math.isnan(x) for x in values) else values


def _text(v) -> str:
    return "" if v is None or (isinstance(v, float) and math.isnan(v)) else str(v)


def _short(text: str) -> str:
    """A cell for reading: numbers to 6 significant digits (whole numbers when large), text as is."""
    v = _cell(text)
    if isinstance(v, str):
        return v
    return ";".join(f"{x:.0f}" if abs(x) >= 1e6 else f"{x:.6g}" for x in v)


def axes_of(runs) -> set:
    """Sweep axes named by run ids (`theta0~30__rate~0.1` → theta0, rate)."""
    out = set()
    for rid in runs:
        for part in str(rid).split("__"):
            if "~" in part:
                out.add(part.split("~", 1)[0])
    return out


def threshold_columns(new: pd.DataFrame, ref: pd.DataFrame, spec: Spec) -> list:
    """Threshold columns of either table, in the reference's order, then the new table's."""
    skip = set(KEY) | {CASE} | set(spec.ignore) | axes_of(ref["run"]) | axes_of(new["run"])
    cols = list(ref.columns) + [c for c in new.columns if c not in ref.columns]
    return [c for c in cols if c not in skip]


def _compare_cell(column, ref, new, tol: Tolerance, listlike: bool):
    """(ok, status, difference) of one threshold of one run."""
    if column == STATUS:
        ref, new = status_kind(ref), status_kind(new)
        return (ref == new, "ok" if ref == new else "changed", "")
    a, b = _cell(ref), _cell(new)
    if isinstance(a, str) or isinstance(b, str):
        same = str(ref).strip() == str(new).strip()
        return (same, "ok" if same else "changed", "")
    if len(a) != len(b):
        if listlike or max(len(a), len(b)) > 1:
            return (False, f"count differs ({len(a)} in reference, {len(b)} new)", "")
        return (False, "no value in new" if not b else "no value in reference", "")
    diffs = [y - x for x, y in zip(a, b)]
    diff = ";".join(f"{d:.6g}" for d in diffs)
    ok = all(tol.allows(x, y) for x, y in zip(a, b))
    status = "ok" if ok else ("changed" if tol.exact else "beyond tolerance")
    return (ok, status, diff)


def compare(new: pd.DataFrame, ref: pd.DataFrame, spec: Spec) -> pd.DataFrame:
    """One row per (run, threshold) of every case type; columns as in `COLUMNS`."""
    for name, table in (("new", new), ("reference", ref)):
        missing = [c for c in KEY if c not in table.columns]
        if missing:
            raise ValueError(f"the {name} table has no column {', '.join(missing)}")
    new_rows = {tuple(k): r for k, r in zip(new[KEY].astype(str).values, new.to_dict("records"))}
    ref_rows = {tuple(k): r for k, r in zip(ref[KEY].astype(str).values, ref.to_dict("records"))}
    keys = list(ref_rows) + [k for k in new_rows if k not in ref_rows]
    cols = threshold_columns(new, ref, spec)
    listlike = {c for c in cols for t in (new, ref) if c in t and t[c].astype(str).str.contains(";").any()}

    def case_of(k):
        row = ref_rows.get(k) or new_rows[k]
        return _text(row.get(CASE, ""))

    def has_value(row, c):
        return row is not None and c in row and _cell(row[c]) not in ((), "")

    cases = list(dict.fromkeys(case_of(k) for k in keys))
    out = []
    for case in cases:
        ckeys = [k for k in keys if case_of(k) == case]
        applicable = [
            c for c in cols if any(has_value(ref_rows.get(k), c) or has_value(new_rows.get(k), c) for k in ckeys)
        ]
        for k in ckeys:
            r, n = ref_rows.get(k), new_rows.get(k)
            for c in applicable:
                tol = spec.tolerance(c)
                u = unit(c, case)
                row = {
                    "case": case,
                    "sweep": k[0],
                    "run": k[1],
                    "threshold": c,
                    "unit": u,
                    "reference": _text(r.get(c)) if r is not None else "",
                    "value": _text(n.get(c)) if n is not None else "",
                    "difference": "",
                    "tolerance": tol.describe(u),
                }
                if r is None or n is None:
                    row.update(ok=False, status="run not in " + ("reference" if r is None else "new"))
                elif c not in r or c not in n:
                    row.update(ok=False, status="column not in " + ("reference" if c not in r else "new"))
                else:
                    ok, status, diff = _compare_cell(c, r[c], n[c], tol, c in listlike)
                    row.update(ok=ok, status=status, difference=diff)
                if c == STATUS:
                    # the kind is what is compared; the full text (load, place) is long
                    row.update(reference=status_kind(row["reference"]), value=status_kind(row["value"]))
                out.append(row)
    return pd.DataFrame(out, columns=COLUMNS)


def summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per case type: runs, thresholds, rows (runs × thresholds) and failed rows."""
    g = table.groupby("case", sort=False)
    runs = table.drop_duplicates(["case"] + KEY).groupby("case", sort=False).size()
    return pd.DataFrame(
        {
            "runs": runs,
            "thresholds": g["threshold"].nunique(),
            "rows": g.size(),
            "failed": (~table["ok"].astype(bool)).groupby(table["case"], sort=False).sum(),
        }
    )


def failures(table: pd.DataFrame) -> list:
    """One line per failed comparison; a missing run or column is named once."""
    bad = table[~table["ok"].astype(bool)]
    lines = []
    for (sweep, run, status), t in bad.groupby(["sweep", "run", "status"], sort=False):
        if status.startswith("run not in"):
            lines.append(f"{sweep}/{run}: {status} table")
            bad = bad.drop(t.index)
    for (col, status), t in bad.groupby(["threshold", "status"], sort=False):
        if status.startswith("column not in"):
            lines.append(f"{col}: {status} table ({len(t)} runs)")
            bad = bad.drop(t.index)
    for row in bad.itertuples():
        unit = f" [{row.unit}]" if row.unit else ""
        diff = f", difference {row.difference}" if row.difference else ""
        lines.append(
            f"{row.sweep}/{row.run} {row.threshold}{unit}: reference {_short(row.reference) or '(none)'}, "
            f"new {_short(row.value) or '(none)'}{diff}, tolerance {row.tolerance}: {row.status}"
        )
    return lines


def undeclared(table: pd.DataFrame) -> list:
    """Threshold columns compared exactly because the config declares no tolerance for them."""
    t = table[table["tolerance"].str.contains("no tolerance declared", regex=False)]
    return list(dict.fromkeys(t["threshold"]))


def render(table: pd.DataFrame) -> str:
    """The comparison as text: one block per case type, then the summary."""
    shown = ["sweep", "run", "threshold", "unit", "reference", "value", "difference", "tolerance", "ok", "status"]
    blocks = []
    table = table.assign(reference=table["reference"].map(_short), value=table["value"].map(_short))
    for case, t in table.groupby("case", sort=False):
        blocks.append(f"== {case or '(no case)'}\n" + t[shown].to_string(index=False))
    blocks.append("== runs × thresholds per case type\n" + summary(table).to_string())
    cols = undeclared(table)
    if cols:
        blocks.append("no tolerance declared (compared exactly): " + ", ".join(cols))
    return "\n\n".join(blocks)


def read_comparison(path) -> pd.DataFrame:
    """A table written from `compare` (regression.csv), with `ok` as booleans."""
    table = read_table(path)
    table["ok"] = table["ok"].str.lower() == "true"
    return table


def write_regression(new, reference, section: dict, out, log) -> pd.DataFrame:
    """Rule body of `regression`: compare the table `new` with `reference` (CSV paths)
    with the tolerances of the config's regression `section`; the comparison to `out`
    (CSV, written whatever the outcome: it explains a failure), its text to `log`."""
    table = compare(read_table(new), read_table(reference), Spec.from_config(section))
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(out, index=False)
    Path(log).write_text(render(table) + "\n")
    return table


def check_regression(comparison, log) -> int:
    """Rule body of `regress`: print a comparison table written by `write_regression`,
    and the verdict (to `log` as well); 1 if a comparison failed (naming every one), else 0."""
    table = read_comparison(comparison)
    bad = failures(table)
    if bad:
        verdict = "\n  ".join([f"regress: {len(bad)} failed comparison(s) in {comparison}:", *bad])
    else:
        verdict = f"regress: all {len(table)} comparisons within tolerance"
    text = render(table)
    Path(log).write_text(f"{text}\n{verdict}\n")
    print(text)
    print(verdict, file=sys.stderr if bad else sys.stdout)
    return 1 if bad else 0


# ------------------------------------------------------------ regenerating a reference


def moved(table: pd.DataFrame) -> list:
    """The failed comparisons of `table` (from `compare`), one line each for a changelog:
    `sweep/run threshold [unit]: old → new (tolerance)`, the status by its kind; a run or
    a column present in one table only once, saying which."""
    bad = table[~table["ok"].astype(bool)]
    lines = []
    for (sweep, run, status), t in bad.groupby(["sweep", "run", "status"], sort=False):
        if status.startswith("run not in"):
            lines.append(f"{sweep}/{run}: " + ("removed" if status.endswith("new") else "added"))
            bad = bad.drop(t.index)
    for (col, status), t in bad.groupby(["threshold", "status"], sort=False):
        if status.startswith("column not in"):
            lines.append(f"{col}: " + ("removed" if status.endswith("new") else "added") + f" ({len(t)} runs)")
            bad = bad.drop(t.index)
    for row in bad.itertuples():
        unit = f" [{row.unit}]" if row.unit else ""
        lines.append(
            f"{row.sweep}/{row.run} {row.threshold}{unit}: {_short(row.reference) or '(none)'} → "
            f"{_short(row.value) or '(none)'} ({row.tolerance})"
        )
    return lines


def changelog_entry(changes: dict, message: str, version: str, date: str) -> str:
    """A changelog entry (Markdown list item): date, code version, reason, and per table
    every threshold that moved beyond its tolerance (`changes`: table name → `moved` lines)."""
    lines = [f"- {date}, {version}: {message}"]
    for name, items in changes.items():
        if items is None:
            lines.append(f"  - {name}: new reference")
        elif not items:
            lines.append(f"  - {name}: no threshold moved beyond its tolerance")
        else:
            lines.append(f"  - {name}: {len(items)} beyond tolerance or changed (old → new):")
            lines += [f"    - {item}" for item in items]
    return "\n".join(lines) + "\n"


def update_reference(pairs, section: dict, changelog, message: str, version: str, date: str | None = None) -> dict:
    """Make new threshold tables the references, recording what moved (`make reference`).

    `pairs`: (new table, reference table) CSV paths. Each new table is compared with
    its reference first (the tolerances of the config's regression `section`); an
    entry naming every threshold beyond its tolerance, old → new (`moved`), is
    appended to `changelog`, and each new table is copied over its reference.
    Returns {reference file name: moved lines (None for a reference that did not exist)}.
    """
    if not message or not message.strip():
        raise ValueError("a reference is regenerated for a reason: give a message")
    spec = Spec.from_config(section)
    changes = {}
    for new, reference in pairs:
        new, reference = Path(new), Path(reference)
        if reference.exists():
            changes[reference.name] = moved(compare(read_table(new), read_table(reference), spec))
        else:
            changes[reference.name] = None
    entry = changelog_entry(changes, message.strip(), version, date or datetime.date.today().isoformat())
    for new, reference in pairs:
        Path(reference).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(new, reference)
    with open(changelog, "a") as f:
        f.write(entry)
    return changes


def dirty_paths(root, exclude=("results/",)) -> list:
    """`git status --porcelain` lines of the tree at `root` (changed, staged or untracked
    files) outside the directories `exclude`; empty for a committed tree."""
    out = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=all"], cwd=root, capture_output=True, text=True, check=True
    ).stdout
    paths = []
    for line in out.splitlines():
        path = line[3:].split(" -> ")[-1].strip('"')
        if not any(path == d.rstrip("/") or path.startswith(d) for d in exclude):
            paths.append(line)
    return paths


def add_arguments(ap: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """The arguments of the command line (`lce regress`) on `ap`."""
    ap.add_argument("new", help="threshold table (results/thresholds.csv)")
    ap.add_argument("reference", help="reference threshold table")
    ap.add_argument(
        "--config",
        default="config/config.yaml",
        help="workflow config whose regression section declares the tolerances",
    )
    ap.add_argument("--out", help="write the comparison table (CSV)")
    return ap


def run(args: argparse.Namespace) -> int:
    """Compare args.new with args.reference, print the comparison; 1 if any failed, 2 on bad input."""
    try:
        section = (yaml.safe_load(Path(args.config).read_text()) or {}).get("regression")
        if not section:
            raise ValueError(f"{args.config} has no regression section (tolerances per threshold)")
        table = compare(read_table(args.new), read_table(args.reference), Spec.from_config(section))
    except (OSError, ValueError) as exc:
        print(f"regression: {exc}", file=sys.stderr)
        return 2
    print(render(table))
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        table.to_csv(args.out, index=False)
    bad = failures(table)
    if bad:
        print(f"regression: {len(bad)} failed comparison(s):", *bad, sep="\n  ", file=sys.stderr)
        return 1
    print(f"regression: all {len(table)} comparisons within tolerance")
    return 0


def main(argv=None) -> int:
    """Command line `lce regress NEW REFERENCE [--config ...] [--out ...]` (see the module's text)."""
    ap = argparse.ArgumentParser(
        prog="lce regress", description="compare a threshold table with a reference, threshold by threshold"
    )
    return run(add_arguments(ap).parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
