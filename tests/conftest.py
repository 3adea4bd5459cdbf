import shutil
import sys
from pathlib import Path

import dolfinx_solver  # noqa: F401  (must precede dolfinx/petsc4py)
import numpy as np
import pytest
from dolfinx import fem, mesh
from mpi4py import MPI


@pytest.fixture(scope="session")
def unit_mesh():
    return mesh.create_unit_square(MPI.COMM_SELF, 1, 1, mesh.CellType.quadrilateral)


def eval_at_point(msh, expr, jit_options=None):
    """Compile `expr` once; returns a callable giving its value at the cell centre."""
    e = fem.Expression(expr, np.array([[0.5, 0.5]]), jit_options=jit_options or {"cffi_extra_compile_args": ["-O1"]})
    cells = np.array([0], dtype=np.int32)
    return lambda: e.eval(msh, cells).reshape(-1).copy()


def snakemake():
    """The snakemake installed with this interpreter, else the one on PATH. It is a
    dependency of lce_core (pyproject.toml), so a missing one fails the test that
    needs it, naming the cause, instead of skipping it."""
    exe = Path(sys.executable).parent / "snakemake"
    found = str(exe) if exe.exists() else shutil.which("snakemake")
    if found is None:
        pytest.fail("snakemake is not installed, and lce_core depends on it: pip install -e '.[test]'")
    return found


def mpirun():
    """The MPI launcher installed with this interpreter, else the one on PATH (None: none)."""
    exe = Path(sys.executable).parent / "mpirun"
    return str(exe) if exe.exists() else shutil.which("mpirun")
