"""What an eigenvector of the quasi-static tangent describes, and how alike two are.

A negative eigenvalue of the reduced Hessian is a direction in which the
incremental energy decreases; its eigenvector says which kind of instability
the state has lost stability to:

- director fold: most of its B-norm in θ; the nearly pointwise director
  balance h(θ) = 0 losing its stiffness at a node (or a few), a director
  transition rather than a deformation mode;
- localised (pull-in, creasing, an electrode corner): more than half of |u|²
  on the top 2 % of the nodes, a mesh-scale pattern;
- otherwise global buckling, with the case's mode number: the mid-line u_y
  projected on clamped-clamped modes (`lce_core.cases.thresholds.buckling_mode`),
  and its parity about mid-span.

Two eigenvectors are compared by their B-overlap |v·Bw| / (‖v‖_B ‖w‖_B), the
cosine of the angle between the (u, θ) shapes: 1 for the same mode, 0 for
B-orthogonal ones (distinct eigenvectors of the pencil are).
"""

from __future__ import annotations

import math

import numpy as np

from lce_core.cases.thresholds import buckling_mode
from lce_core.stability.modes import as_function

INSTABILITIES = ("none", "buckling", "pullin", "director-fold")

DIRECTOR_SHARE = 0.5  # θ part of its B-norm above this: a director fold
LOCAL_NODES = 0.02  # "a few cells": the top 2 % of the nodes ...
LOCAL_SHARE = 0.5  # ... carrying more than half of |u|²: localised


def b_overlap(B, v, w) -> float:
    """|v·Bw| / (‖v‖_B ‖w‖_B): 1 for the same mode shape, 0 for B-orthogonal ones."""
    Bw, Bv = B.createVecLeft(), B.createVecLeft()
    B.mult(w, Bw)
    B.mult(v, Bv)
    num, nv, nw = abs(v.dot(Bw)), v.dot(Bv), w.dot(Bw)
    Bw.destroy()
    Bv.destroy()
    return num / math.sqrt(max(nv * nw, 1e-300))


class ModeClassifier:
    """Classification of eigenvectors on a solver's mixed space, with the mass B of the pencil."""

    def __init__(self, solver, B):
        self.solver = solver
        self.B = B
        self._dof_xy = {}

    def classify(self, vec) -> dict:
        """Kind of instability an eigenvector describes (see the module docstring):
        instability (one of INSTABILITIES but "none"), mode, parity, location (x, y)
        of its largest amplitude, director_share, local_share, mode_coefficients."""
        s = self.solver
        comm = s.comm
        nown = s.owned_size()
        Bx = self.B.createVecLeft()
        self.B.mult(vec, Bx)
        x, bx = vec.getArray(readonly=True), Bx.getArray(readonly=True)
        # vec is in PETSc (owned) layout, which is the owned part of the local layout
        u_map, th_map = s.u_map, s.theta_map
        u_own, th_own = u_map[u_map < nown], th_map[th_map < nown]
        norm_u = comm.allreduce(float(np.dot(x[u_own], bx[u_own])))
        norm_th = comm.allreduce(float(np.dot(x[th_own], bx[th_own])))
        Bx.destroy()
        director_share = norm_th / max(norm_u + norm_th, 1e-300)
        # nodal |u|² and |θ| with their coordinates, gathered (a few 10^4 nodes at most)
        w = as_function(s, vec)
        u_nodes = w.x.array[u_map].reshape(-1, 2)
        X = self._coordinates(s.Vu)
        n_owned_nodes = s.Vu.dofmap.index_map.size_local
        amp = np.sum(u_nodes[:n_owned_nodes] ** 2, axis=1)
        amp_all = np.concatenate(comm.allgather(amp))
        X_all = np.concatenate(comm.allgather(X[:n_owned_nodes]))
        top = max(4, int(math.ceil(LOCAL_NODES * amp_all.size)))
        order = np.argsort(amp_all)[::-1]
        local_share = float(amp_all[order[:top]].sum() / max(amp_all.sum(), 1e-300))
        if director_share > DIRECTOR_SHARE:
            th = w.x.array[th_map]
            Xt = self._coordinates(s.V1)
            nt = s.V1.dofmap.index_map.size_local
            th_all = np.concatenate(comm.allgather(np.abs(th[:nt])))
            Xt_all = np.concatenate(comm.allgather(Xt[:nt]))
            where = tuple(Xt_all[int(np.argmax(th_all))]) if th_all.size else (math.nan, math.nan)
            kind = "director-fold"
        else:
            where = tuple(X_all[order[0]]) if amp_all.size else (math.nan, math.nan)
            kind = "pullin" if local_share > LOCAL_SHARE else "buckling"
        mode, parity, coef = 0, math.nan, np.zeros(4)
        profile = s.setup.mode_profile(s, w)
        if profile is not None and kind == "buckling":
            xs, uy = profile
            mode, coef = buckling_mode(xs, uy)
            parity = float(np.dot(uy, uy[::-1]) / max(np.dot(uy, uy), 1e-300))
        return {
            "instability": kind,
            "mode": int(mode),
            "parity": parity,
            "location": where,
            "director_share": director_share,
            "local_share": local_share,
            "mode_coefficients": np.asarray(coef),
        }

    def _coordinates(self, V):
        """(x, y) of a space's dofs, tabulated once (the mesh does not move in the reference frame)."""
        key = id(V)
        if key not in self._dof_xy:
            self._dof_xy[key] = V.tabulate_dof_coordinates()[:, :2]
        return self._dof_xy[key]
