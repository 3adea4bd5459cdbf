"""Point probes that work the same on one rank and on many."""

from __future__ import annotations

import numpy as np
from dolfinx import geometry
from mpi4py import MPI


class PointProbe:
    """Evaluate Functions at fixed points; the value comes from the lowest rank owning it.

    `gradient_x` gives ∂f/∂x by a central difference of half-width δ, i.e. the
    mean of the one-sided derivatives where the point lies on a cell edge
    (the published probes sit on mesh vertices, where F is discontinuous).
    """

    def __init__(self, msh, points, delta=1e-6):
        self.msh = msh
        self.comm = msh.comm
        self.delta = delta
        self.tree = geometry.bb_tree(msh, msh.topology.dim)
        self._cache = {}
        self.points = np.asarray(points, dtype=float).reshape(-1, 2)

    def _locate(self, pts):
        key = pts.tobytes()
        if key not in self._cache:
            p3 = np.zeros((len(pts), 3))
            p3[:, :2] = pts
            cand = geometry.compute_collisions_points(self.tree, p3)
            coll = geometry.compute_colliding_cells(self.msh, cand, p3)
            nloc = self.msh.topology.index_map(self.msh.topology.dim).size_local
            cells = np.full(len(pts), -1, dtype=np.int32)
            for i in range(len(pts)):
                owned = [c for c in coll.links(i) if c < nloc]
                if owned:
                    cells[i] = owned[0]
            self._cache[key] = (p3, cells)
        return self._cache[key]

    def _eval(self, f, pts):
        p3, cells = self._locate(pts)
        vs = f.function_space.value_size if hasattr(f.function_space, "value_size") else 1
        vals = np.zeros((len(pts), vs))
        found = cells >= 0
        if np.any(found):
            vals[found] = f.eval(p3[found], cells[found]).reshape(int(found.sum()), -1)
        rank = self.comm.rank
        owner = np.where(found, rank, self.comm.size).astype(np.int32)
        min_owner = np.empty_like(owner)
        self.comm.Allreduce(owner, min_owner, op=MPI.MIN)
        mine = (min_owner == rank)[:, None]
        out = np.empty_like(vals)
        self.comm.Allreduce(np.ascontiguousarray(np.where(mine, vals, 0.0)), out, op=MPI.SUM)
        if np.any(min_owner == self.comm.size):
            raise ValueError("probe point outside the mesh")
        return out

    def values(self, f):
        """f at the points, shape (npoints, value_size)."""
        return self._eval(f, self.points)

    def gradient(self, f, axis, index):
        """∂f/∂x_axis at point `index` by a central difference."""
        d = np.zeros(2)
        d[axis] = self.delta
        p = self.points[index : index + 1]
        plus, minus = self._eval(f, p + d), self._eval(f, p - d)
        return ((plus - minus) / (2.0 * self.delta))[0]
