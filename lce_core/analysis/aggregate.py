"""Collect per-run histories of a sweep into one xarray Dataset and a tidy threshold table."""

from __future__ import annotations

import contextlib
import json
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from lce_core.analysis import columns
from lce_core.analysis.seeding import predict_seeded_runs, response_ladder
from lce_core.cases import case_type
from lce_core.cases.visibility import seeds_vector, shape_amplitudes
from lce_core.params import declaration, units_of
from lce_core.study.sweeps import axis_name

RESPONSES = ("lambda1", "theta", "principal_stretch", "tip_rotation", "engineering_stress", "midline_amplitude")


def load_history(path) -> xr.Dataset:
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        ds = ds.load()
    if "midline_deflection" in ds:
        amp = np.abs(ds["midline_deflection"]).max("x")
        ds["midline_amplitude"] = amp.assign_attrs(units="m", long_name="max |u_y| along the mid-line")
    return ds


def load_axis(ds: xr.Dataset) -> str:
    return "phi" if "phi" in ds else "stretch"


def run_thresholds(ds: xr.Dataset) -> dict:
    """Threshold quantities of one run (voltages in kV)."""
    out = {"status": ds.attrs.get("status", ""), "steps": int(ds.sizes.get("time", 0))}
    if ds.sizes.get("time", 0) < 2:
        return out
    axis = load_axis(ds)
    x = ds[axis].values / (1e3 if axis == "phi" else 1.0)
    out["final_load"] = float(x[-1])
    out.update(case_type(ds.attrs.get("case_type")).thresholds(ds, x))
    if "instability" in ds.attrs:  # from the quasi-static tangent (lce_core.stability)
        crit = float(ds.attrs["critical_load"])
        out["critical_kV" if axis == "phi" else "critical_stretch"] = crit / 1e3 if axis == "phi" else crit
        out["critical_mode"] = int(ds.attrs["critical_mode"])
        out["instability"] = str(ds.attrs["instability"])
        # the growth analysis (numerics.growth_rates): where growth of any rate begins (onset), where
        # nothing but inertia limits it (instantaneous); the step tangent's crossing is a step-resolution flag
        for name in ("onset", "instantaneous", "step_resolution"):
            if f"{name}_load" in ds.attrs:
                v = float(ds.attrs[f"{name}_load"])
                out[f"{name}_kV" if axis == "phi" else f"{name}_stretch"] = v / 1e3 if axis == "phi" else v
                if f"{name}_mode" in ds.attrs:
                    out[f"{name}_mode"] = int(ds.attrs[f"{name}_mode"])
        if "stability_margin_load" in ds.attrs:  # closest approach of a stable state (imperfect bifurcation)
            m = float(ds.attrs["stability_margin_load"])
            out["margin_kV" if axis == "phi" else "margin_stretch"] = m / 1e3 if axis == "phi" else m
            out["margin_mode"] = int(ds.attrs["stability_margin_mode"])
    return out


def aggregate(sweep: str, runs: list[dict], paths: list, n_points: int = 121):
    """Dataset of one sweep (dims: sweep axes × load axis, plus raw histories) and its table."""
    hist = [load_history(p) for p in paths]
    axes = list(runs[0]["params"]) if runs else []
    axis_values = {a: sorted({r["params"][a] for r in runs}) for a in axes}
    valid = [h for h in hist if h.sizes.get("time", 0) > 1]
    load = load_axis(valid[0]) if valid else "phi"
    lmax = max(float(h[load].values.max()) for h in valid) if valid else 1.0
    lmin = 0.0 if load == "phi" else 1.0
    grid = np.linspace(lmin, lmax, n_points)
    shape = [len(axis_values[a]) for a in axes] + [n_points]
    data = {}
    for name in RESPONSES:
        if not any(name in h for h in hist):
            continue
        arr = np.full(shape, np.nan)
        for r, h in zip(runs, hist):
            if name not in h or h.sizes.get("time", 0) < 2:
                continue
            idx = tuple(axis_values[a].index(r["params"][a]) for a in axes)
            x, y = h[load].values, h[name].values
            arr[idx] = np.interp(grid, x, y, left=np.nan, right=np.nan)
        ref = next(h for h in hist if name in h)
        data[name] = (axes + [load], arr, dict(ref[name].attrs))
    coords = {a: (a, axis_values[a], _axis_attrs(runs, a)) for a in axes}
    ref_attrs = valid[0][load].attrs if valid else {}
    coords[load] = (load, grid, dict(ref_attrs))
    ds = xr.Dataset(data, coords=coords)
    # raw per-run histories, padded to the longest run
    nmax = max((h.sizes.get("time", 0) for h in hist), default=0)
    ids = [r["id"] for r in runs]
    for name in ("time", load, "lambda1", "theta"):
        raw = np.full((len(runs), nmax), np.nan)
        for i, h in enumerate(hist):
            if name in h.variables and h.sizes.get("time", 0):
                raw[i, : h.sizes["time"]] = h[name].values
        attrs = dict(hist[0][name].attrs) if name in hist[0].variables else {}
        attrs["long_name"] = "raw history: " + attrs.get("long_name", name)
        ds[f"raw_{name}"] = (("run", "step"), raw, attrs)
    ds = ds.assign_coords(run=("run", ids))
    ds["status"] = (
        ("run",),
        np.array([h.attrs.get("status", "") for h in hist], dtype=object),
        {"long_name": "final status of each run"},
    )
    for a in axes:
        attrs = _axis_attrs(runs, a)
        attrs["long_name"] = f"{attrs['long_name']}, of each run"
        ds[f"run_{a}"] = (("run",), np.array([r["params"][a] for r in runs]), attrs)
    rows = []
    for r, h in zip(runs, hist):
        row = {"sweep": sweep, "run": r["id"], "case": h.attrs.get("case_type", "")}
        row.update(r["params"])
        row.update(run_thresholds(h))
        rows.append(row)
    predict_seeded_runs(rows, runs, hist)
    table = pd.DataFrame(rows)
    _thresholds_as_data(ds, table, runs, axes, axis_values, load)
    # per-step spectra of the stability analysis, padded to the longest run and the most columns
    for name, dim in (
        ("stability_eigenvalues", "eig"),
        ("growth_rates", "growth_mode"),
        ("growth_modes", "growth_mode"),
    ):
        have = [h for h in hist if name in h]
        if not have:
            continue
        ncol = max(h.sizes[dim] for h in have)
        raw = np.full((len(runs), nmax, ncol), np.nan)
        for i, h in enumerate(hist):
            if name in h:
                raw[i, : h.sizes["time"], : h.sizes[dim]] = h[name].values
        attrs = dict(have[0][name].attrs)
        attrs["long_name"] = "raw history: " + attrs.get("long_name", "")
        ds[f"raw_{name}"] = (("run", "step", dim), raw, attrs)
    _mode_amplitudes_as_data(ds, hist, nmax)
    response_ladder(ds, runs, hist, axes)
    ds.attrs = {
        "sweep": sweep,
        "title": f"sweep {sweep}",
        "axes": json.dumps(axes),
        "code_version": hist[0].attrs.get("code_version", "") if hist else "",
        "case_file": hist[0].attrs.get("case_file", "") if hist else "",
        "thresholds_json": table.to_json(orient="records"),
    }
    return ds, table


def _mode_amplitudes_as_data(ds, hist, nmax: int, n_modes: int = 4):
    """raw_mode_amplitudes (run, step, shape_mode): the mid-line shape's amplitude of each
    clamped-clamped mode (the seed's and the displacement's, signed, in Ly), where the runs
    record a mid-line deflection."""
    if not any("midline_deflection" in h for h in hist):
        return
    raw = np.full((len(hist), nmax, n_modes), np.nan)
    deltas = np.full(len(hist), np.nan)
    for i, h in enumerate(hist):
        if "midline_deflection" not in h or not h.sizes.get("time", 0):
            continue
        Ly = h.attrs["param_geometry_Lx"] / h.attrs["param_geometry_aspect_ratio"]
        parameters = json.loads(h.attrs["parameters_json"])
        deltas[i] = float(parameters.get("output.visibility_amplitude", 0.1))
        seeded = seeds_vector(parameters, n_modes) * Ly
        amps = shape_amplitudes(h["x"].values, h["midline_deflection"].values, seeded, n_modes) / Ly
        raw[i, : h.sizes["time"]] = amps
    ds["raw_mode_amplitudes"] = (
        ("run", "step", "shape_mode"),
        raw,
        {"units": "1 (Ly)", "long_name": "raw history: amplitude of clamped-clamped mode k in the mid-line shape "
         "(seed and displacement, max |phi_k| = 1), in units of Ly"},
    )  # fmt: skip
    ds.coords["shape_mode"] = ("shape_mode", np.arange(1, n_modes + 1), {"long_name": "clamped-clamped mode number"})
    ds["run_visibility_amplitude"] = (
        ("run",), deltas, {"units": "1 (Ly)", "long_name": "visibility amplitude δ of each run (output.visibility_amplitude)"}
    )  # fmt: skip


def _axis_attrs(runs, axis) -> dict:
    """Units and long name of a sweep axis, from the case key it varies."""
    key = next((k for k in runs[0]["overrides"] if axis_name(k) == axis), axis)
    spec = declaration(key)
    return {"units": units_of(key) or "1", "long_name": f"{key}: {spec.description}" if spec else key}


def _thresholds_as_data(ds, table, runs, axes, axis_values, load):
    """Every numeric threshold of the table as a variable over the sweep axes (NaN: not reached)."""
    skip = {"sweep", "run", "case", "steps", *axes}
    for col in table.columns:
        if col in skip or not pd.api.types.is_numeric_dtype(table[col]):
            continue
        arr = np.full([len(axis_values[a]) for a in axes], np.nan)
        for r, value in zip(runs, table[col].values):
            arr[tuple(axis_values[a].index(r["params"][a]) for a in axes)] = value
        unit = columns.unit(col) or "1"
        if col == "final_load":
            unit = "kV" if load == "phi" else "1"
        ds[col] = (axes, arr, {"units": unit, "long_name": f"threshold {col} of each run"})


def write_dataset(ds: xr.Dataset, path):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".part")
    ds.to_netcdf(tmp, engine="h5netcdf", invalid_netcdf=True)
    tmp.replace(path)


def aggregate_sweep(sweep: str, runs: list[dict], paths: list, dataset_out, table_out, log, n_points: int = 121):
    """Rule body of `aggregate`: `aggregate` one sweep, its dataset to `dataset_out`
    (netCDF), its table to `table_out` (CSV); warnings and the table to `log`."""
    with open(log, "w") as f, contextlib.redirect_stderr(f):
        ds, table = aggregate(sweep, runs, list(paths), n_points=n_points)
        write_dataset(ds, dataset_out)
        table.to_csv(table_out, index=False)
        print(table.to_string(), file=f)
    return ds, table


def collect_tables(paths, out, log) -> pd.DataFrame:
    """Rule body of `thresholds`: the per-sweep threshold tables (CSV) one after the
    other in one table (columns: the union, in order of appearance), to `out`; it to `log`."""
    table = pd.concat([pd.read_csv(p) for p in paths], ignore_index=True, sort=False)
    table.to_csv(out, index=False)
    Path(log).write_text(table.to_string() + "\n")
    return table
