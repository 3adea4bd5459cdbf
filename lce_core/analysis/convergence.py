"""Convergence studies: a threshold on a sequence of refinement levels (numpy/scipy only).

A study runs one case on levels 1, 2, ..., n from coarse to fine, each with a
refinement measure h_i (the cell size, or the time step when only the steps are
refined) and the value f_i of a threshold there. Assuming the asymptotic form

    f(h) = f0 + C h^p,

the three finest levels (h3 > h2 > h1, h1 finest; f3, f2, f1) give

- the observed order p. With the ratios r21 = h2/h1 and r32 = h3/h2 and the
  differences e21 = f2 - f1, e32 = f3 - f2,

      e32 / e21 = r21^p (r32^p - 1) / (r21^p - 1),

  which for a constant ratio r = r21 = r32 is e32/e21 = r^p, i.e.

      p = ln(|f3 - f2| / |f2 - f1|) / ln r;

  for non-constant ratios the equation is solved for p numerically (its right
  side increases monotonically in p). When e32 and e21 differ in sign the
  values oscillate and no p exists; when |e32/e21| is below the smallest value
  the right side takes for p > 0 (ln r32 / ln r21; 1 for a constant ratio, i.e.
  the differences do not shrink) no positive p fits: the levels are not in the
  asymptotic range. Both give NaN with the reason.
- the Richardson-extrapolated value

      f_ext = f1 + (f1 - f2) / (r21^p - 1),

  the limit h -> 0 of the fitted form.

Each level also gets its relative change from the previous one,
(f_i - f_{i-1}) / |f_{i-1}|.

A threshold unchanged on the finest levels has no order and extrapolates to its
finest value; an observed order below 0.5 (`MIN_ORDER`) is reported without an
extrapolation, since 1/(r^p - 1) grows without bound as p → 0.

`study_sweeps` expands the config section `convergence` into ordinary sweeps,
one per level, so the workflow simulates the levels with its run machinery (and
shares runs identical to other sweeps' through `Case.digest`); `write_study` is the
body of the workflow's `convergence` rule.
"""

from __future__ import annotations

import contextlib
import json
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.optimize import brentq

from lce_core.analysis.columns import status_kind, unit
from lce_core.study.sweeps import expand, one_run_sweep

# Thresholds a study can follow: the columns of the threshold table
# (lce_core.analysis.aggregate.run_thresholds) that are numbers, the list-valued
# rotation_reversals_kV by element (`rotation_reversals_kV[0]`: the first
# reversal), and collapse_kV (below).
THRESHOLDS = (
    "freedericksz_onset_kV",
    "freedericksz_mid_kV",
    "freedericksz_complete_kV",
    "buckling_critical_kV",
    "buckling_mode",
    "max_deflection_over_Ly",
    "critical_kV",
    "critical_stretch",
    "critical_mode",
    "margin_kV",
    "margin_stretch",
    "margin_mode",
    "rotation_reversals_kV",
    "n_rotation_reversals",
    "stress_at_final_stretch_Pa",
    "final_load",
    "collapse_kV",
)
# Derived from the table row rather than a column of its own: the load at which
# the run stopped with status `collapsed` (a cell lost its volume), NaN otherwise.
DERIVED = {"collapse_kV": "final_load where the status is `collapsed`, else NaN"}

_MAX_ORDER = 50.0  # the search interval of p: (0, 50]
MIN_ORDER = 0.5  # below it, no extrapolation (see analyse)
ROUNDOFF = 1e-10  # differences below this fraction of the values are zero


@dataclass(frozen=True)
class Convergence:
    """Result for one threshold: order p, extrapolated value, relative changes per level."""

    order: float
    extrapolated: float
    relative_change: np.ndarray
    reason: str = ""


# ------------------------------------------------------------------ formulas
def relative_changes(values) -> np.ndarray:
    """(f_i - f_{i-1}) / |f_{i-1}| per level; NaN for the first level (and where f_{i-1} = 0)."""
    f = np.asarray(values, float)
    out = np.full(f.shape, np.nan)
    with np.errstate(divide="ignore", invalid="ignore"):
        out[1:] = (f[1:] - f[:-1]) / np.abs(f[:-1])
    out[~np.isfinite(out)] = np.nan
    return out


def difference_ratio(p: float, r21: float, r32: float) -> float:
    """e32/e21 that f = f0 + C h^p gives: r21^p (r32^p - 1) / (r21^p - 1)."""
    return r21**p * np.expm1(p * math.log(r32)) / np.expm1(p * math.log(r21))


def order_constant_ratio(e21: float, e32: float, r: float) -> float:
    """p = ln(|e32| / |e21|) / ln r for a constant refinement ratio r."""
    return math.log(abs(e32) / abs(e21)) / math.log(r)


def order_from_ratios(e21: float, e32: float, r21: float, r32: float) -> float:
    """Solve e32/e21 = r21^p (r32^p - 1)/(r21^p - 1) for p in (0, 50] (NaN if no root)."""
    target = math.log(abs(e32 / e21))
    g = lambda p: math.log(difference_ratio(p, r21, r32)) - target  # noqa: E731
    lo, hi = 1e-9, _MAX_ORDER
    if g(lo) * g(hi) > 0:
        return float("nan")
    return brentq(g, lo, hi, xtol=1e-12, rtol=1e-12)


def richardson(f_fine: float, f_prev: float, r: float, p: float) -> float:
    """f_ext = f_fine + (f_fine - f_prev) / (r^p - 1), r = h_prev / h_fine."""
    return f_fine + (f_fine - f_prev) / (r**p - 1.0)


# ------------------------------------------------------------------ the study
def observed_order(h, f) -> tuple[float, str]:
    """Observed order p from the three finest levels with a value, and the reason when it is NaN.

    `h` and `f` are per level, coarse to fine (h decreasing). Differences below
    round-off (ROUNDOFF times the values) count as zero.
    """
    h, f = np.asarray(h, float), np.asarray(f, float)
    ok = np.isfinite(f) & np.isfinite(h)
    if ok.sum() < 3:
        return float("nan"), "fewer than three levels with a value"
    (h3, h2, h1), (f3, f2, f1) = h[ok][-3:], f[ok][-3:]
    if not h3 > h2 > h1 > 0:
        return float("nan"), "the levels do not refine (h must decrease)"
    tiny = ROUNDOFF * max(abs(f1), abs(f2), abs(f3))
    e21, e32 = f2 - f1, f3 - f2
    zero21, zero32 = abs(e21) <= tiny, abs(e32) <= tiny
    if zero21 and zero32:
        return float("nan"), "unchanged on the three finest levels"
    if zero21:
        return float("nan"), "unchanged on the two finest levels"
    if zero32:
        return float("nan"), "the differences grow (not in the asymptotic range)"
    if math.copysign(1.0, e21) != math.copysign(1.0, e32):
        return float("nan"), "the differences change sign (oscillating)"
    r21, r32 = h2 / h1, h3 / h2
    if math.isclose(r21, r32, rel_tol=1e-9):
        p = order_constant_ratio(e21, e32, r21)
    else:
        p = order_from_ratios(e21, e32, r21, r32)
    if not p > 0.0:
        return float("nan"), "no positive order fits the differences (not in the asymptotic range)"
    return p, ""


def extrapolate(h, f, p: float) -> float:
    """Richardson value from the two finest levels with a value and order p (NaN if p is)."""
    h, f = np.asarray(h, float), np.asarray(f, float)
    ok = np.isfinite(f) & np.isfinite(h)
    if not math.isfinite(p) or ok.sum() < 2:
        return float("nan")
    (h2, h1), (f2, f1) = h[ok][-2:], f[ok][-2:]
    return richardson(f1, f2, h2 / h1, p)


def analyse(h, f, min_order: float = MIN_ORDER) -> Convergence:
    """Order, Richardson value and relative changes of a threshold over the levels.

    A threshold unchanged on the finest levels (a mode number, a count, or one
    that has converged to its resolution) has no order; its extrapolated value
    is the finest one. An observed order below `min_order` is reported but not
    extrapolated with: 1/(r^p - 1) grows without bound as p → 0, and such a p
    says the levels are far from the asymptotic range.
    """
    p, reason = observed_order(h, f)
    ext = extrapolate(h, f, p)
    if reason.startswith("unchanged"):
        ext = float(np.asarray(f, float)[np.isfinite(f)][-1])
    elif p < min_order:
        ext, reason = float("nan"), f"observed order {p:.3g} < {min_order:g}: not in the asymptotic range"
    return Convergence(order=p, extrapolated=ext, relative_change=relative_changes(f), reason=reason)


# ------------------------------------------------------------------ thresholds of a run
def _list_item(name: str) -> tuple[str, int | None]:
    """`rotation_reversals_kV[1]` → ('rotation_reversals_kV', 1); plain names → (name, None)."""
    if name.endswith("]") and "[" in name:
        base, _, idx = name[:-1].partition("[")
        return base, int(idx)
    return name, None


def check_threshold(name: str) -> str | None:
    """None if a study can follow `name`, else what is allowed."""
    base, idx = _list_item(name) if name.count("[") <= 1 else (name, None)
    if base in THRESHOLDS and (idx is None or idx >= 0):
        return None
    return (
        f"unknown threshold {name!r}; allowed: {', '.join(THRESHOLDS)}, and list elements "
        "such as rotation_reversals_kV[0]"
    )


def threshold_value(row: dict, name: str) -> float:
    """The value of threshold `name` in a run's threshold row (`run_thresholds`); NaN if absent."""
    base, idx = _list_item(name)
    if base == "collapse_kV":
        collapsed = status_kind(row.get("status", "")) == "collapsed"
        return float(row.get("final_load", math.nan)) if collapsed else math.nan
    value = row.get(base)
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return math.nan
    if idx is not None:
        items = [float(v) for v in str(value).split(";") if v.strip()]
        return items[idx] if idx < len(items) else math.nan
    return float(value)


def threshold_unit(name: str, case: str = "") -> str:
    """Unit of a threshold (kV, Pa, mode number, count, 1)."""
    base, _ = _list_item(name)
    if base == "collapse_kV":
        return "kV"
    if base == "critical_stretch" or base == "margin_stretch":
        return "1 (stretch)"
    return unit(base, case) or "1"


# ------------------------------------------------------------------ workflow config
def _level_sweep(study: dict, level: dict) -> dict:
    return one_run_sweep(study["case"], study.get("set"), level)


def level_ids(study: dict) -> list[str]:
    """Run id of each level, named by its overrides as sweep runs are (`nx~40__ny~4`)."""
    return [expand(_level_sweep(study, level))[0]["id"] for level in study["levels"]]


def level_sweep_names(name: str, study: dict) -> list[str]:
    """The sweep of each level of study `name`, coarse to fine: `convergence-<name>-<level id>`.

    Named by the level's overrides, not its position, so adding a level to a
    study leaves the runs of the others where they are.
    """
    return [f"convergence-{name}-{rid}" for rid in level_ids(study)]


def study_sweeps(config: dict) -> dict:
    """The sweeps of the config's convergence studies: one per level (`level_sweep_names`),
    with the study's `set` and the level's overrides as a grid of one value each, so
    the run id names the level too."""
    out = {}
    for name, study in (config.get("convergence") or {}).items():
        for sweep_name, level in zip(level_sweep_names(name, study), study["levels"]):
            out[sweep_name] = _level_sweep(study, level)
    return out


def study_problem(name: str, study: dict) -> str | None:
    """One line naming what is wrong with convergence study `name` (threshold, level), or None."""
    from lce_core.params.case import ParameterError, load_case

    for t in study["thresholds"]:
        problem = check_threshold(t)
        if problem:
            return f"config convergence.{name}.thresholds: {problem}"
    for i, level in enumerate(study["levels"]):
        try:
            load_case(study["case"], {**study.get("set", {}), **level})
        except ParameterError as exc:
            return f"config convergence.{name}.levels[{i}]: {exc}"
    ids = level_ids(study)
    for i, rid in enumerate(ids):
        if rid in ids[:i]:
            return f"config convergence.{name}.levels[{i}] repeats levels[{ids.index(rid)}] ({rid})"
    return None


def level_measures(cases) -> dict:
    """Per level (resolved `Case`s, coarse to fine): cells, mean cell size h [m], time step dt [s]."""
    cells = np.array([c.geometry["nx"] * c.geometry["ny"] for c in cases])
    area = np.array([c.geometry["Lx"] * c.Ly for c in cases])
    dt = np.array([c.duration / c.loading["steps"] for c in cases])
    return {"cells": cells, "h": np.sqrt(area / cells), "dt": dt}


def refinement_measure(measures: dict, choice: str | None = None) -> str:
    """`h` or `dt`: the given choice, else (None, `auto`) h when the levels differ in cell size, else dt."""
    if choice and choice != "auto":
        return choice
    h = measures["h"]
    return "h" if not np.allclose(h, h[0], rtol=1e-12) else "dt"


COLUMNS = [
    "case",
    "threshold",
    "unit",
    "level",
    "run",
    "status",
    "cells",
    "h",
    "dt",
    "value",
    "relative_change",
    "order",
    "extrapolated",
    "note",
]
COLUMN_UNITS = {
    "case": "",
    "threshold": "",
    "unit": "",
    "level": "1 (0 = coarsest)",
    "run": "",
    "status": "how the run ended (completed, diverged, collapsed, unstable, failed)",
    "cells": "1",
    "h": "m (mean cell size, sqrt(Lx Ly / cells))",
    "dt": "s (nominal step, T / steps)",
    "value": "unit of the threshold",
    "relative_change": "1 (from the previous level)",
    "order": "1 (observed order p in the refinement measure)",
    "extrapolated": "unit of the threshold",
    "note": "",
}


def study_table(case_type: str, runs: list[str], cases, rows: list[dict], thresholds, measure=None):
    """The tidy table of one study: a row per threshold and level (columns `COLUMNS`).

    `runs`, `cases` (resolved `Case`s) and `rows` (threshold rows of the runs,
    `run_thresholds`) are per level, coarse to fine; `measure` is `h`, `dt` or
    None (see `refinement_measure`). Returns (table, measure used).
    """
    m = level_measures(cases)
    measure = refinement_measure(m, measure)
    out = []
    for name in thresholds:
        f = np.array([threshold_value(r, name) for r in rows])
        res = analyse(m[measure], f)
        note = res.reason or f"order in {measure}"
        for i, rid in enumerate(runs):
            out.append(
                {
                    "case": case_type,
                    "threshold": name,
                    "unit": threshold_unit(name, case_type),
                    "level": i,
                    "run": rid,
                    "status": status_kind(rows[i].get("status", "")),
                    "cells": int(m["cells"][i]),
                    "h": float(m["h"][i]),
                    "dt": float(m["dt"][i]),
                    "value": float(f[i]),
                    "relative_change": float(res.relative_change[i]),
                    "order": res.order,
                    "extrapolated": res.extrapolated,
                    "note": note,
                }
            )
    return pd.DataFrame(out, columns=COLUMNS), measure


def write_study(name: str, study: dict, runs: list[str], overrides: list[dict], paths, table_out, units_out, log):
    """Rule body of `convergence`: study `name` (its config entry `study`) of the level
    runs `runs` (their case overrides `overrides`, histories at `paths`, coarse to fine);
    the table to `table_out` (CSV), the units of its columns, the measure and each
    threshold's unit to `units_out` (JSON); warnings and the table to `log`. Returns
    (table, measure) for the figure (`lce_core.figures.convergence`)."""
    from lce_core.analysis.aggregate import load_history, run_thresholds
    from lce_core.params.case import load_case

    with open(log, "w") as f, contextlib.redirect_stderr(f):
        rows = [run_thresholds(load_history(p)) for p in paths]  # the aggregation's thresholds
        cases = [load_case(study["case"], o) for o in overrides]
        table, measure = study_table(cases[0].case, list(runs), cases, rows, study["thresholds"], study.get("measure"))
        table.to_csv(table_out, index=False)
        units = {
            "columns": COLUMN_UNITS,
            "measure": measure,
            "thresholds": dict(zip(table["threshold"], table["unit"])),
        }
        with open(units_out, "w") as u:
            json.dump(units, u, indent=2, ensure_ascii=False)
        print(table.to_string(), file=f)
    return table, measure
