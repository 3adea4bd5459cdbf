"""Field output for ParaView (VTK .pvd and/or VTX .bp) and the snapshots for figure panels.

Every field is written on degree-1 Lagrange, the space of the mesh geometry:
VTKFile writes point data only for such functions, and one space for all
fields keeps the two formats identical. Coordinates and values are SI except
θ [deg].
"""

from __future__ import annotations

from pathlib import Path

import basix.ufl
import numpy as np
from dolfinx import fem, io

from lce_core.params import Output

FIELD_FORMATS = Output.spec("field_format").choices


class FieldWriter:
    """Displacement [m], director n, θ [deg] and φ [V] at the written steps, with their times [s].

    `field_format`: "vtk" writes DIR/fields.pvd (one .pvtu per step with a
    .vtu piece per rank), "vtx" writes DIR/fields.bp (ADIOS2 BP4), "both" both.
    `extra` maps a name to a Function on the mesh (scalar or 2-vector, any
    Lagrange degree) that the caller keeps up to date, e.g. a critical
    eigenvector; it is interpolated on degree 1 and written with the others.
    """

    def __init__(
        self, solver, out_dir: str | Path, field_format: str = "vtk", extra: dict | None = None, name: str = "fields"
    ):
        if field_format not in FIELD_FORMATS:
            raise ValueError(f"field_format must be one of {', '.join(FIELD_FORMATS)}, got {field_format!r}")
        msh = solver.msh
        self.solver = solver
        S = fem.functionspace(msh, basix.ufl.element("Lagrange", msh.basix_cell(), 1))
        V = fem.functionspace(msh, basix.ufl.element("Lagrange", msh.basix_cell(), 1, shape=(2,)))
        self.u = fem.Function(V, name="displacement")
        self.n = fem.Function(V, name="director")
        self.theta = fem.Function(S, name="theta")
        self.phi = fem.Function(S, name="phi")
        self.extra = []
        for label, f in (extra or {}).items():
            shape = f.ufl_shape
            if shape not in ((), (2,)):
                raise ValueError(f"extra field {label!r} must be scalar or a 2-vector, has shape {shape}")
            self.extra.append((fem.Function(S if shape == () else V, name=label), f))
        functions = [self.u, self.n, self.theta, self.phi] + [g for g, _ in self.extra]
        out = Path(out_dir)
        self._writers = []  # (write(t), close()) per format
        if field_format in ("vtx", "both"):
            vtx = io.VTXWriter(msh.comm, str(out / f"{name}.bp"), functions, engine="BP4")
            self._writers.append((vtx.write, vtx.close))
        if field_format in ("vtk", "both"):
            vtk = io.VTKFile(msh.comm, str(out / f"{name}.pvd"), "w")
            self._writers.append((lambda t: vtk.write_function(functions, t), vtk.close))
        self._last_t = None
        self.snapshots = [] if msh.comm.size == 1 else None  # matplotlib panels (serial runs)

    def write(self, t: float):
        """Write the current state at time t [s]; a repeated t (the final write) is skipped."""
        if t == self._last_t:
            return
        self._last_t = t
        s = self.solver
        sc = s.scales
        self.u.interpolate(s.displacement())
        self.u.x.array[:] *= sc.length
        self.theta.interpolate(s.director_angle())
        th = self.theta.x.array.copy()
        # same mesh, both degree 1: the vector space's dofs are blocks of the scalar space's
        self.n.x.array[0::2] = np.cos(th)
        self.n.x.array[1::2] = np.sin(th)
        self.theta.x.array[:] = np.degrees(th)
        phi = s.potential()
        phi.x.array[:] *= sc.potential
        self.phi.interpolate(phi)
        for g, f in self.extra:
            g.interpolate(f)
        # The solver's mesh is in units of Ly; the files get it in metres, like the
        # displacement, so that ParaView's "Warp By Vector" needs no scale factor.
        x = s.msh.geometry.x
        x_solver = x.copy()
        x *= sc.length
        try:
            for write, _ in self._writers:
                write(t)
        finally:
            x[:] = x_solver
        if self.snapshots is not None:
            lv = s.setup.load_value(t)
            self.snapshots.append(
                (
                    t,
                    lv * sc.potential if s.setup.electric else lv,
                    self.u.x.array.reshape(-1, 2).copy(),
                    self.theta.x.array.copy(),
                )
            )

    def write_snapshots(self, path):
        """Deformed vertex positions and θ at the written steps, for figure panels."""
        if not self.snapshots:
            return
        import xarray as xr

        V = self.theta.function_space
        X = V.tabulate_dof_coordinates()[:, :2] * self.solver.scales.length
        cells = V.dofmap.list.copy()
        if cells.shape[1] == 4:
            cells = cells[:, [0, 1, 3, 2]]  # dolfinx quad order → polygon order
        t, load, u, th = zip(*self.snapshots)
        u = np.array(u)
        ds = xr.Dataset(
            {
                "x": (("snapshot", "vertex"), X[None, :, 0] + u[:, :, 0], {"units": "m", "long_name": "deformed x"}),
                "y": (("snapshot", "vertex"), X[None, :, 1] + u[:, :, 1], {"units": "m", "long_name": "deformed y"}),
                "theta": (("snapshot", "vertex"), np.array(th), {"units": "deg", "long_name": "director angle"}),
                "cells": (("cell", "corner"), cells, {"long_name": "vertex indices of each cell"}),
                "time": (("snapshot",), np.array(t), {"units": "s", "long_name": "time"}),
                "load": (
                    ("snapshot",),
                    np.array(load),
                    {"units": "V" if self.solver.setup.electric else "1", "long_name": "applied load"},
                ),
            }
        )
        ds.to_netcdf(path, engine="h5netcdf")

    def close(self):
        for _, close in self._writers:
            close()
