"""What a run records of its state: probes, energies, the smallest J, reactions.

Values are nondimensional unless said otherwise; `integrals` returns SI
(J/m and W/m per unit thickness).
"""

from __future__ import annotations

import math

import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem import petsc as fem_petsc
from dolfinx.mesh import compute_midpoints
from mpi4py import MPI
from petsc4py import PETSc

from lce_core.fem.forms import ENERGY_NAMES
from lce_core.fem.probes import PointProbe
from lce_core.model.kinematics import block_det


class Observables:
    def __init__(self, state, forms, branches, qd, probe_points: dict, scales, comm, jit_options):
        self.state, self.forms, self.branches, self.qd = state, forms, branches, qd
        self.scales, self.comm = scales, comm
        self.probe_names = list(probe_points)
        self.probe = PointProbe(state.W.mesh, [probe_points[k] for k in self.probe_names])
        self._extra_probe_key = None
        # fixed by the reference mesh (total Lagrangian), tabulated once on every rank:
        # reference weight × |det J| of the cell map per point (the energy kernel's last entry)
        self._measure = qd.weights() * qd.evaluate(forms.energy_expr)[:, -1]
        self._on_boundary = self._boundary_cells(jit_options)

    def integrals(self):
        """Energies [J/m] and dissipation powers [W/m] per unit thickness."""
        vals = self.qd.evaluate(self.forms.energy_expr)
        wq = self._measure
        out = {k: float(np.dot(wq, vals[:, i])) for i, k in enumerate(ENERGY_NAMES)}
        out["psi_neq"] = float(np.dot(wq, self.qd.read(self.branches.psi, ())))
        out["dissipation_neq"] = float(np.dot(wq, self.qd.read(self.branches.dissipation, ())))
        out = {k: self.comm.allreduce(v, op=MPI.SUM) for k, v in out.items()}
        s = self.scales
        e_scale = s.stress * s.length**2
        return {k: v * (e_scale / s.time if k.startswith("dissipation") else e_scale) for k, v in out.items()}

    def _cell_centre(self, point):
        """Nondimensional centre of the cell that holds owned quadrature point `point`."""
        msh = self.state.W.mesh
        cell = self.qd.cells[point // len(self.qd.points)]
        return compute_midpoints(msh, msh.topology.dim, np.array([cell], dtype=np.int32))[0, :2]

    def min_jacobian(self, volume_ratio=False):
        """Global (min J, nondimensional centre of its cell) over the quadrature points,
        of the last pointwise update; with `volume_ratio` also J̃ at that point
        (three-field; NaN in the two-field formulation)."""
        J = self.point_jacobians()
        local = (math.inf, np.full(2, np.nan), math.nan)
        if J.size:
            i = int(np.argmin(J))
            Jt = self.volume_ratio()
            local = (float(J[i]), self._cell_centre(i), math.nan if Jt is None else float(Jt[i]))
        out = min(self.comm.allgather(local), key=lambda item: item[0])
        return out if volume_ratio else out[:2]

    def point_jacobians(self):
        """det F at the owned quadrature points: from the branch arguments g of the last
        pointwise update in two-field, where g holds F; in three-field g holds F̃
        (det F̃ = J̃), so det F is evaluated from the iterate."""
        if self.forms.det_f_expr is None:
            return block_det(self.branches.g)
        return self.qd.evaluate(self.forms.det_f_expr).reshape(-1)

    def localisation(self):
        """Global (min ρ, nondimensional centre of its cell, whether the cell has a facet on
        the boundary), ρ = det F at a quadrature point / the mean det F of its cell.

        The mean is the cell's volume ratio (in three-field also the mean of
        J̃, whose space holds the constants). A deformation the element
        resolves varies by O(h |∇J|) inside a cell, so ρ stays near 1; a
        pattern that has localised to the mesh scale (a crease nucleating at a
        free surface, a pull-in, an intra-cell mode the energy does not see)
        sends ρ towards 0. ρ does not use J̃, so both formulations are judged
        alike. A cell whose mean is not positive has collapsed: ρ = 0 there.
        """
        nq = len(self.qd.points)
        J = self.point_jacobians().reshape(-1, nq)
        local = (math.inf, np.full(2, np.nan), False)
        if J.size:
            w = self._measure.reshape(-1, nq)
            mean = (w * J).sum(axis=1) / w.sum(axis=1)
            with np.errstate(all="ignore"):
                rho = np.where(mean[:, None] > 0.0, J / mean[:, None], 0.0)
            i = int(np.argmin(rho))
            local = (float(rho.flat[i]), self._cell_centre(i), bool(self._on_boundary[i // nq]))
        return min(self.comm.allgather(local), key=lambda item: item[0])

    def _boundary_cells(self, jit_options):
        """Per owned cell: whether one of its facets lies on the boundary of the domain.

        ∫ v ds over piecewise constants is positive exactly on such cells; the
        reverse scatter adds what a rank assembled on its ghost copy of a cell
        to the owner's (`exterior_facet_indices` lists owned facets only).
        """
        msh = self.state.W.mesh
        V0 = fem.functionspace(msh, ("DG", 0))
        b = fem_petsc.assemble_vector(fem.form(ufl.TestFunction(V0) * ufl.ds(domain=msh), jit_options=jit_options))
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        dofs = V0.dofmap.list[self.qd.cells, 0]
        out = b.array[dofs] > 0.0
        b.destroy()
        return out

    def volume_ratio(self):
        """J̃ at the owned quadrature points (three-field), None in the two-field formulation."""
        if self.forms.jt_expr is None:
            return None
        return self.qd.evaluate(self.forms.jt_expr).reshape(-1)

    def min_volume_ratio(self) -> float:
        """Smallest J̃ over the quadrature points (three-field; NaN in the two-field formulation)."""
        Jt = self.volume_ratio()
        if Jt is None:
            return math.nan
        return self.comm.allreduce(float(Jt.min()) if Jt.size else math.inf, op=MPI.MIN)

    def probes(self):
        """λ1 = F11 at the λ1 probe, θ [deg] at the θ probe."""
        theta = self.probe.values(self.state.director_angle())[self.probe_names.index("theta"), 0]
        return {"lambda1": float(self.probe_gradient("lambda1")[0, 0]), "theta": math.degrees(float(theta))}

    def probe_gradient(self, name):
        """In-plane F = I + Grad u (2x2) at a named probe point (central differences)."""
        u = self.state.displacement()
        i = self.probe_names.index(name)
        gx, gy = self.probe.gradient(u, 0, i), self.probe.gradient(u, 1, i)
        return np.eye(2) + np.stack([gx, gy], axis=1)

    def probe_displacements(self, names):
        """Nondimensional u (len(names), 2) at named probe points."""
        vals = self.probe.values(self.state.displacement())
        return np.array([vals[self.probe_names.index(n)] for n in names])

    def displacement_at(self, points, w=None):
        """Nondimensional u at arbitrary points (N, 2), of the state or of `w`."""
        key = np.asarray(points, dtype=float).tobytes()
        if self._extra_probe_key != key:
            self._extra_probe = PointProbe(self.state.W.mesh, points)
            self._extra_probe_key = key
        return self._extra_probe.values(self.state.displacement(w))

    def reaction(self, dofs) -> float:
        """Σ of the unconstrained residual over mixed-space dofs: the reaction on them."""
        b = fem_petsc.assemble_vector(self.forms.residual)
        # what a rank assembled on its ghost dofs belongs to their owners
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        dofs = np.asarray(dofs)
        force = self.comm.allreduce(float(b.array[dofs[dofs < self.state.owned_size]].sum()))
        b.destroy()
        return force
