"""Curve comparisons: how far the response curves of several runs of one case lie from a
reference run's (numpy/pandas only).

A comparison names a case, fixed overrides and labelled runs (overrides each), one of
them the reference, the response curves to compare and the loads up to which to
compare them. For a curve y(x) of a run against the reference's y_ref(x), up to a
load X:

- the gap is max |y(x) - y_ref(x)| over the reference's load points 0 < x <= X that
  the run reached (y interpolated linearly in x);
- the scale is the reference's largest excursion from its rest value over the same
  points, max |y_ref(x) - y_ref(0)|;
- the relative gap is gap / scale: "the curves agree within 1 %" is relative gap
  <= 0.01, read as a share of what the curve does on that range.

Which run is right is a separate question, so every row also carries the run's
localisation record up to X: its smallest ρ = det F at a quadrature point / the
mean det F of its cell (`min_localisation_ratio` of the history), and the first
load where ρ fell below the comparison's `localisation_ratio` (0.95 by default). A
curve whose run has localised to the mesh scale describes cells, not the material,
and a gap there says nothing about the formulation or mesh it was meant to judge.

`comparison_sweeps` turns the config section `comparisons` into ordinary sweeps, one
per run, as the convergence studies do with their levels; `write_comparison` is the
body of the workflow's `comparison` rule.
"""

from __future__ import annotations

import contextlib
import json
import math

import numpy as np
import pandas as pd

from lce_core.analysis.aggregate import RESPONSES, load_axis, load_history
from lce_core.analysis.columns import status_kind
from lce_core.study.sweeps import expand, one_run_sweep

DEFAULT_LOCALISATION_RATIO = 0.95
LOCALISATION = "min_localisation_ratio"


# ------------------------------------------------------------------ one curve
def curve_gap(x_ref, y_ref, x, y, up_to: float) -> dict:
    """Gap of the curve (x, y) from (x_ref, y_ref) up to load `up_to` (see the module text).

    Returns gap, scale, relative_gap and covered_to (the last compared load); NaN
    throughout when no reference point with 0 < x <= up_to was reached by the run.
    """
    x_ref, y_ref, x, y = (np.asarray(a, float) for a in (x_ref, y_ref, x, y))
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    nan = {"gap": math.nan, "scale": math.nan, "relative_gap": math.nan, "covered_to": math.nan}
    if x.size < 2 or y_ref.size < 2:
        return nan
    rest = y_ref[0]
    top = up_to * (1 + 1e-9)  # a step's load is its nominal value up to round-off
    m = (x_ref > x_ref[0]) & (x_ref <= top) & (x_ref <= x.max()) & np.isfinite(y_ref)
    if not m.any():
        return nan
    order = np.argsort(x, kind="stable")  # np.interp needs increasing x
    gap = float(np.max(np.abs(np.interp(x_ref[m], x[order], y[order]) - y_ref[m])))
    scale = float(np.max(np.abs(y_ref[m] - rest)))
    return {
        "gap": gap,
        "scale": scale,
        "relative_gap": gap / scale if scale > 0 else math.nan,
        "covered_to": float(x_ref[m].max()),
    }


def localisation(x, rho, up_to: float, ratio: float) -> tuple[float, float]:
    """(smallest ρ for loads <= up_to, first load where ρ < ratio or NaN) of one run."""
    x, rho = np.asarray(x, float), np.asarray(rho, float)
    m = (x <= up_to) & np.isfinite(rho)
    low = np.nonzero(rho < ratio)[0]
    onset = float(x[low[0]]) if low.size else math.nan
    return (float(rho[m].min()) if m.any() else math.nan), onset


def load_values(ds) -> np.ndarray:
    """The load axis of a history in the threshold table's unit (kV, or the stretch)."""
    axis = load_axis(ds)
    return ds[axis].values / (1e3 if axis == "phi" else 1.0)


# ------------------------------------------------------------------ the table
COLUMNS = [
    "comparison",
    "case",
    "run",
    "reference",
    "curve",
    "unit",
    "up_to",
    "covered_to",
    "gap",
    "scale",
    "relative_gap",
    "min_localisation_ratio",
    "localisation_onset",
    "status",
    "note",
]
COLUMN_UNITS = {
    "comparison": "",
    "case": "",
    "run": "label of the run in the comparison",
    "reference": "label of the reference run",
    "curve": "history variable compared",
    "unit": "unit of the curve",
    "up_to": "kV (stretch for a mechanical case): loads compared, 0 < load <= up_to",
    "covered_to": "same unit as up_to: last load compared (the run may end before up_to)",
    "gap": "unit of the curve: max |run - reference| at the reference's loads",
    "scale": "unit of the curve: max |reference - its rest value| on the same loads",
    "relative_gap": "1 (gap / scale)",
    "min_localisation_ratio": "1 (smallest det F / cell mean of det F up to up_to)",
    "localisation_onset": "same unit as up_to: first load with that ratio below localisation_ratio (NaN: never)",
    "status": "how the run ended (completed, diverged, collapsed, unstable, failed)",
    "note": "",
}


def comparison_table(name: str, labels, histories, reference: str, curves, up_to, ratio=None) -> pd.DataFrame:
    """A row per run, curve and load (columns `COLUMNS`); `histories` are per label
    (`lce_core.analysis.aggregate.load_history`), `reference` is one of the labels."""
    ratio = DEFAULT_LOCALISATION_RATIO if ratio is None else ratio
    runs = dict(zip(labels, histories))
    ref = runs[reference]
    x_ref = load_values(ref) if ref.sizes.get("time", 0) else np.array([])
    rows = []
    for label, ds in runs.items():
        x = load_values(ds) if ds.sizes.get("time", 0) else np.array([])
        # the localisation record depends on the run and the load only
        record = {top: (math.nan, math.nan) for top in up_to}
        if LOCALISATION in ds:
            record = {top: localisation(x, ds[LOCALISATION].values, top, ratio) for top in up_to}
        for curve in curves:
            missing = _missing(curve, ds, ref)
            unit = "" if missing else str(ref[curve].attrs.get("units", ""))
            for top in up_to:
                if missing:
                    res, note = curve_gap([], [], [], [], top), missing
                else:
                    res = curve_gap(x_ref, ref[curve].values, x, ds[curve].values, top)
                    note = _coverage_note(top, x, x_ref)
                rho_min, onset = record[top]
                rows.append(
                    {
                        "comparison": name,
                        "case": ds.attrs.get("case_type", ""),
                        "run": label,
                        "reference": reference,
                        "curve": curve,
                        "unit": unit,
                        "up_to": float(top),
                        **res,
                        "min_localisation_ratio": rho_min,
                        "localisation_onset": onset,
                        "status": status_kind(ds.attrs.get("status", "")),
                        "note": note,
                    }
                )
    return pd.DataFrame(rows, columns=COLUMNS)


def _missing(curve: str, ds, ref) -> str:
    """Why a curve cannot be compared at all ('' if it can)."""
    if curve not in ds or curve not in ref:
        return f"{curve} is not recorded by this run or the reference"
    if ref.sizes.get("time", 0) < 2:
        return "the reference has fewer than two steps"
    if ds.sizes.get("time", 0) < 2:
        return "the run has fewer than two steps"
    return ""


def _coverage_note(top: float, x, x_ref) -> str:
    """Why fewer loads than 0 < x <= top were compared: the reference or the run ended early."""
    top = top * (1 - 1e-9)  # the last step's load is the nominal maximum up to round-off
    if x_ref.max() < top:
        return f"the reference ends at {x_ref.max():.6g}"
    return f"the run ends at {x.max():.6g}" if x.max() < top else ""


# ------------------------------------------------------------------ workflow config
def run_sweep_names(name: str, spec: dict) -> dict:
    """{label: sweep} of comparison `name`: `comparison-<name>-<label>`."""
    return {label: f"comparison-{name}-{label}" for label in spec["runs"]}


def run_ids(spec: dict) -> dict:
    """{label: run id} (the id names the run's overrides, `formulation~three-field`)."""
    return {label: expand(_run_sweep(spec, o))[0]["id"] for label, o in spec["runs"].items()}


def _run_sweep(spec: dict, overrides: dict) -> dict:
    return one_run_sweep(spec["case"], spec.get("set"), overrides)


def comparison_sweeps(config: dict) -> dict:
    """The sweeps of the config's comparisons, one per run (`run_sweep_names`)."""
    out = {}
    for name, spec in (config.get("comparisons") or {}).items():
        for label, sweep in run_sweep_names(name, spec).items():
            out[sweep] = _run_sweep(spec, spec["runs"][label])
    return out


def comparison_problem(name: str, spec: dict) -> str | None:
    """One line naming what is wrong with comparison `name` (reference, curve, run), or None."""
    from lce_core.params.case import ParameterError, load_case

    where = f"config comparisons.{name}"
    if spec["reference"] not in spec["runs"]:
        return f"{where}.reference: {spec['reference']!r} is not one of its runs ({', '.join(spec['runs'])})"
    for c in spec["curves"]:
        if c not in RESPONSES:
            return f"{where}.curves: unknown curve {c!r}; allowed: {', '.join(RESPONSES)}"
    digests = {}
    for label, overrides in spec["runs"].items():
        try:
            digest = load_case(spec["case"], {**spec.get("set", {}), **overrides}).digest()
        except ParameterError as exc:
            return f"{where}.runs.{label}: {exc}"
        if digest in digests:
            return f"{where}.runs.{label} is the same case as runs.{digests[digest]}"
        digests[digest] = label
    return None


def write_comparison(name: str, spec: dict, labels, paths, table_out, units_out, log):
    """Rule body of `comparison`: comparison `name` (its config entry `spec`) of the
    runs `labels` with their histories at `paths`; the table to `table_out` (CSV),
    the units of its columns and what was compared to `units_out` (JSON); warnings
    and the table to `log`. Returns (table, histories) for the figure
    (`lce_core.figures.comparison.draw_comparison`)."""
    labels = list(labels)
    with open(log, "w") as f, contextlib.redirect_stderr(f):
        histories = [load_history(p) for p in paths]
        ratio = spec.get("localisation_ratio", DEFAULT_LOCALISATION_RATIO)
        table = comparison_table(name, labels, histories, spec["reference"], spec["curves"], spec["up_to"], ratio)
        table.to_csv(table_out, index=False)
        units = {
            "columns": COLUMN_UNITS,
            "localisation_ratio": ratio,
            "runs": {lab: dict(spec["runs"][lab]) for lab in labels},
            "set": dict(spec.get("set", {})),
            "case_file": spec["case"],
            "code_version": histories[0].attrs.get("code_version", ""),
        }
        with open(units_out, "w") as u:
            json.dump(units, u, indent=2, ensure_ascii=False)
        print(table.to_string(), file=f)
    return table, histories
