"""Field files: the VTK series read back with VTK's own XML readers (those ParaView uses), on 1 and 2 ranks.

meshio is no alternative here: it rejects the VTU 2.2 files that dolfinx writes.
"""

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from conftest import mpirun
from dolfinx import fem
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkIOXML import vtkXMLPUnstructuredGridReader

from lce_core.params.case import ParameterError, load_case
from lce_core.run.fields import FieldWriter
from lce_core.run.runner import EXIT_OK, run_case
from lce_core.solve.solver import LCESolver

ROOT = Path(__file__).resolve().parent.parent
CANONICAL = ROOT / "config" / "cases" / "freedericksz-published.yaml"
# 10×4 quads, fields at steps 0, 2, 4, 6 (the final write at step 6 is the same time)
SMALL = {"loading.steps": 6, "loading.phi_max": 3000.0, "output.field_every": 2, "output.field_format": "both"}
FIELDS = {"displacement": 3, "director": 3, "theta": 1, "phi": 1}  # VTK pads 2-vectors to 3 components
# with the stability analysis on (every case's default), the critical eigenvector, zero until found
MODE_FIELDS = {"critical_mode_u": 3, "critical_mode_theta": 1}


def _history(d):
    with xr.open_dataset(Path(d) / "history.nc", engine="h5netcdf") as ds:
        return ds.load()


def read_series(pvd):
    """[(time, pieces, points, {name: array})] of a .pvd series; points owned by no other piece only."""
    pvd = Path(pvd)
    series = []
    for entry in ET.parse(pvd).getroot().iter("DataSet"):
        pvtu = pvd.parent / entry.get("file")
        pieces = len(ET.parse(pvtu).getroot().findall("./PUnstructuredGrid/Piece"))
        reader = vtkXMLPUnstructuredGridReader()
        reader.SetFileName(str(pvtu))
        reader.Update()
        grid = reader.GetOutput()
        pd = grid.GetPointData()
        arrays = {pd.GetArrayName(i): vtk_to_numpy(pd.GetArray(i)) for i in range(pd.GetNumberOfArrays())}
        # each piece repeats the points of its ghost cells, flagged in vtkGhostType
        owned = arrays.pop("vtkGhostType") == 0
        arrays.pop("vtkOriginalPointIds", None)
        points = vtk_to_numpy(grid.GetPoints().GetData())[owned]
        series.append((float(entry.get("timestep")), pieces, points, {k: v[owned] for k, v in arrays.items()}))
    return series


def check_series(series, hist, case, every, ranks):
    """Names, shapes, times and values of a Fréedericksz series against its history."""
    g = case.geometry
    Lx, Ly = g["Lx"], case.Ly
    written = hist["time"].values[::every]
    assert [t for t, *_ in series] == pytest.approx(written, rel=1e-12, abs=1e-15)
    n_points = (g["nx"] + 1) * (g["ny"] + 1)
    for k, (t, pieces, X, a) in enumerate(series):
        assert pieces == ranks
        assert set(a) == set(FIELDS) | set(MODE_FIELDS)
        for name, ncomp in (FIELDS | MODE_FIELDS).items():
            assert a[name].shape == ((n_points, ncomp) if ncomp > 1 else (n_points,)), name
        assert len(np.unique(X.round(12), axis=0)) == n_points  # no point twice
        assert X[:, 0].max() == pytest.approx(Lx) and X[:, 1].max() == pytest.approx(Ly)  # metres
        tol = 1e-6 * Ly
        top, bottom = np.isclose(X[:, 1], Ly, atol=tol), np.isclose(X[:, 1], 0.0, atol=tol)
        phi = float(hist["phi"].values[k * every])
        assert top.sum() == g["nx"] + 1
        assert np.allclose(a["phi"][top], phi, rtol=1e-12) and np.allclose(a["phi"][bottom], 0.0, atol=1e-9)
        th = np.radians(a["theta"])
        assert np.allclose(a["director"], np.stack([np.cos(th), np.sin(th), 0 * th], axis=1), atol=1e-12)
    _, _, X, a = series[0]
    assert np.allclose(a["theta"], case.material["theta0"], rtol=1e-12)
    assert np.all(a["displacement"] == 0.0)
    # mean extension along the mid-line against λ1 of the history: u is in metres
    _, _, X, a = series[-1]
    mid = np.isclose(X[:, 1], Ly / 2, atol=1e-6 * Ly)
    left, right = mid & np.isclose(X[:, 0], 0.0, atol=1e-6 * Ly), mid & np.isclose(X[:, 0], Lx, atol=1e-6 * Ly)
    strain = (a["displacement"][right, 0] - a["displacement"][left, 0])[0] / Lx
    assert strain == pytest.approx(float(hist["lambda1"].values[-1]) - 1.0, rel=0.02)
    assert strain > 1e-3


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("fields1")
    case = load_case(CANONICAL, SMALL)
    code, status = run_case(case, out)
    assert code == EXIT_OK, status
    return out, case


def test_field_format_is_validated_and_defaults_to_vtk():
    assert load_case(CANONICAL).output["field_format"] == "vtk"
    with pytest.raises(ParameterError, match=r"output.field_format must be one of vtk, vtx, both"):
        load_case(CANONICAL, {"output.field_format": "vtu"})


@pytest.mark.slow
def test_vtk_series_has_the_fields_at_the_written_times(serial):
    out, case = serial
    series = read_series(out / "fields.pvd")
    assert len(series) == 4  # steps 0, 2, 4, 6
    check_series(series, _history(out), case, every=2, ranks=1)


def vtx_steps(bp):
    """Steps in a VTX (ADIOS2 BP4) directory: md.idx is a 64-byte header and one 64-byte record per step."""
    return ((Path(bp) / "md.idx").stat().st_size - 64) // 64


@pytest.mark.slow
def test_both_formats_are_written_with_the_same_steps(serial):
    out, _ = serial
    assert vtx_steps(out / "fields.bp") == len(read_series(out / "fields.pvd")) == 4
    assert (out / "snapshots.nc").is_file()


@pytest.mark.slow
def test_the_default_run_writes_vtk_only(tmp_path):
    code, status = run_case(
        load_case(CANONICAL, {"loading.steps": 2, "loading.phi_max": 1000.0, "output.field_every": 1}), tmp_path
    )
    assert code == EXIT_OK, status
    assert (tmp_path / "fields.pvd").is_file() and not (tmp_path / "fields.bp").exists()
    assert len(read_series(tmp_path / "fields.pvd")) == 3


def test_a_caller_field_is_written_alongside(tmp_path):
    """The hook for one more field: a degree-2 vector Function, as a critical eigenvector would be."""
    case = load_case(CANONICAL, {"geometry.nx": 4, "geometry.ny": 2})
    solver = LCESolver(case)
    mode = fem.Function(solver.Vu)
    mode.interpolate(lambda x: np.stack([x[0] ** 2, -x[1]]))
    writer = FieldWriter(solver, tmp_path, "vtk", extra={"critical_mode": mode})
    writer.write(0.0)
    writer.close()
    ((_, _, X, a),) = read_series(tmp_path / "fields.pvd")
    assert set(a) == set(FIELDS) | {"critical_mode"}
    Xn = X / case.Ly  # the Function lives on the nondimensional mesh
    assert np.allclose(a["critical_mode"], np.stack([Xn[:, 0] ** 2, -Xn[:, 1], 0 * Xn[:, 0]], axis=1))


@pytest.mark.slow
@pytest.mark.mpi
def test_two_ranks_write_the_same_fields_in_two_pieces(serial, tmp_path):
    # the MPI launcher comes with the solver's wheels (MPICH's in .venv/bin): a dependency
    launcher = mpirun()
    assert launcher is not None, "no mpirun next to the interpreter or on PATH (dolfinx-solver-real installs one)"
    out1, case = serial
    sets = [a for k, v in SMALL.items() for a in ("--set", f"{k}={v}")]
    r = subprocess.run(
        [
            launcher,
            "-n",
            "2",
            sys.executable,
            "-m",
            "lce_core.cli",
            "run",
            str(CANONICAL),
            "--out",
            str(tmp_path),
            *sets,
        ],
        env=dict(os.environ, OMP_NUM_THREADS="1"),
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert vtx_steps(tmp_path / "fields.bp") == 4
    series2 = read_series(tmp_path / "fields.pvd")
    check_series(series2, _history(tmp_path), case, every=2, ranks=2)
    for (_, _, X1, a1), (_, _, X2, a2) in zip(read_series(out1 / "fields.pvd"), series2):
        o1, o2 = np.lexsort(X1.T.round(12)), np.lexsort(X2.T.round(12))
        assert np.allclose(X1[o1], X2[o2], rtol=0, atol=1e-12 * case.Ly)
        for name in FIELDS:
            scale = max(np.abs(a1[name]).max(), 1e-300)
            assert np.allclose(a1[name][o1], a2[name][o2], rtol=1e-8, atol=1e-8 * scale), name
