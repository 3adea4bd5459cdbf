"""The history of a run: history.nc (xarray/NetCDF), self-describing, with its provenance."""

from __future__ import annotations

import datetime
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import xarray as xr

from lce_core import __version__
from lce_core.params.case import Case, units_of

# name: (units, long_name)
HISTORY_VARIABLES = {
    "time": ("s", "time"),
    "phi": ("V", "potential of the driven electrode"),
    "phi_normalized": ("1", "normalized potential φ/Ly·sqrt(ε_a/μ0)"),
    "lambda1": ("1", "F11 at (Lx/2, Ly/2)"),
    "theta": ("deg", "director angle at (Lx/2, 3Ly/4) from the x axis"),
    "psi_eq": ("J/m", "equilibrium semi-soft energy (eq 57) per unit thickness"),
    "psi_anis": ("J/m", "anisotropic energy (eq 60) per unit thickness"),
    "psi_gent": ("J/m", "Gent stiffening energy (material.gent_Jm; beyond the paper) per unit thickness"),
    "psi_neq": ("J/m", "non-equilibrium energy of all branches (eq 59) per unit thickness"),
    "psi_frank": ("J/m", "Frank energy (eq 67) per unit thickness"),
    "psi_vol": ("J/m", "volumetric energy K/2 (J-1)^2 (eq 58; three-field: K/2 (J̃-1)^2) per unit thickness"),
    "omega_elec": ("J/m", "electric enthalpy -(J/2) e·D e per unit thickness"),
    "kinetic": ("J/m", "kinetic energy per unit thickness"),
    "dissipation_neq": ("W/m", "Maxwell-branch dissipation Σ M(i):Lv(i) (eqs 51, 54)"),
    "dissipation_kv": ("W/m", "Kelvin-Voigt dissipation η0 J ‖D‖² (eq 54)"),
    "newton_iterations": ("1", "Newton iterations of the step"),
    "newton_residual": ("1", "final nondimensional residual norm of the step"),
    "step_cuts": ("1", "step halvings before the step converged"),
    "prediction_error": ("1", "local error estimate of the step: max |w - w_predicted| over u [Ly] and θ [rad]"),
    "dt": ("s", "time step"),
    "wall_time": ("s", "wall-clock time since the start of the run"),
    "fv_det_drift": ("1", "max |det Fv(i) - 1| over branches and points"),
    "min_jacobian": ("1", "smallest J = det F over the quadrature points"),
    "min_volume_ratio": ("1", "smallest volume ratio J̃ over the quadrature points (three-field only)"),
    "min_localisation_ratio": (
        "1",
        "smallest det F at a quadrature point over the mean det F of its cell (1: resolved; "
        "towards 0: a pattern localised to the mesh scale)",
    ),
}


def code_version() -> str:
    root = Path(__file__).resolve().parent.parent
    try:
        rev = subprocess.run(
            ["git", "-C", str(root), "describe", "--always", "--dirty"], capture_output=True, text=True, timeout=5
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        rev = ""
    return f"lce_core {__version__}" + (f" ({rev})" if rev else "")


def provenance_attrs(case: Case, status: str, extra: dict | None = None) -> dict:
    attrs = {
        "title": case.title,
        "case_type": case.case,
        "preset": case.preset,
        "case_file": case.source,
        "status": status,
        "code_version": code_version(),
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "model": "Karličić et al., rate-dependent electro-mechanical deformation of nematic LCEs",
        "parameters_json": json.dumps(case.flat()),
    }
    for key, value in case.flat().items():
        name = "param_" + key.replace(".", "_")
        attrs[name] = json.dumps(value) if isinstance(value, (list, bool, dict)) else value
        unit = units_of(key)
        if unit:
            attrs[name + "_units"] = unit
    attrs.update(extra or {})
    if os.environ.get("SLURM_JOB_ID"):  # the Slurm job that wrote the history (tests/test_slurm.py)
        attrs["slurm_job_id"] = os.environ["SLURM_JOB_ID"]
    return attrs


def history_dataset(
    records: list[dict],
    case: Case,
    status: str,
    extra_meta: dict | None = None,
    variables: dict | None = None,
    profiles: dict | None = None,
) -> xr.Dataset:
    """Build the history Dataset from per-step records (dicts of scalars).

    `profiles` maps a name to (coordinate name, coordinate values, units, long_name,
    coordinate units) for variables with dims (time, coord).
    """
    meta = dict(HISTORY_VARIABLES, **(variables or {}))
    n = len(records)
    time = np.array([r["time"] for r in records], dtype=float)
    data = {}
    for key in records[0] if records else {}:
        if key == "time" or (profiles and key in profiles):
            continue
        arr = np.array([r[key] for r in records])
        units, long_name = meta.get(key, ("", key))
        data[key] = (("time",), arr, {"units": units, "long_name": long_name})
    coords = {"time": ("time", time, {"units": "s", "long_name": "time"})}
    for key, (cname, cvals, units, long_name, cunits) in (profiles or {}).items():
        coords[cname] = (cname, np.asarray(cvals), {"units": cunits, "long_name": cname})
        arr = np.array([r[key] for r in records]).reshape(n, len(cvals))
        data[key] = (("time", cname), arr, {"units": units, "long_name": long_name})
    ds = xr.Dataset(data, coords=coords)
    ds.attrs = provenance_attrs(case, status, extra_meta)
    return ds


def write_history(path: Path, ds: xr.Dataset, part: str = ".nc.part"):
    """Write atomically: a killed run never leaves a truncated history.nc.

    `part`: the suffix of the file written first, so that two writers (rank 0
    and a rank that failed alone, `Run.abort_alone`) never share one."""
    path = Path(path)
    tmp = path.with_suffix(part)
    ds.to_netcdf(tmp, engine="h5netcdf")
    tmp.replace(path)
