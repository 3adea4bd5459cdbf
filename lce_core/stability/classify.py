"""What an eigenvector of the quasi-static tangent describes, and how alike two are.

A negative eigenvalue of the reduced Hessian is a direction in which the
incremental energy decreases; its eigenvector says which kind of instability
the state has lost stability to. The kind is read from the spatial structure
of the eigenvector's two fields, u and θ, each on its own:

- global buckling when u is a smooth shape spread over the body whose mid-line
  u_y is one clamped-clamped mode (that mode carries at least 80 % of its
  squared norm; `lce_core.cases.thresholds.buckling_mode`) and θ is smooth at
  the node scale, even if it is concentrated on a few nodes (the director
  turns most in the transition front, and the beam bends with it);
- director fold when θ has node-scale structure: rough (neighbouring nodes
  nearly uncorrelated, correlation below 1/4), or localised (the top 2 % of the θ
  nodes carry more than half of Σθ²) with a u that is not one beam mode; the
  nearly pointwise director balance h(θ) = 0 losing its stiffness at a node or
  a few, u only following it. A mode with θ and no u is a director mode as
  well;
- localised (pull-in, creasing, an electrode corner) when u is localised (more
  than half of |u|² on the top 2 % of the u nodes) or rough: a mesh-scale
  pattern;
- otherwise global buckling as well, with the mode number, or
  `thresholds.MIXED_MODE` where no single clamped-clamped mode carries 80 % of
  the mid-line (0 where the case has no mode numbering), and the parity about
  mid-span.

Why not the θ share of the B-norm. B is the L² mass on u and θ, which weighs
1 rad of θ like 1 Ly of displacement: an arbitrary choice of units. A global
buckle coupled to the director transition (the paper's mechanism: the
director turns where the field acts, and the beam bends with it) carries a
smooth θ field whose B-share can exceed 1/2; counted as a fold, it would be
dropped as the run's critical point. Every measure above is a ratio within
one field (shares of its own sum, correlations of its own nodal values), so
no label moves when θ is weighted against u differently; only a field below
1e-8 of the other's nodal RMS (held dofs, round-off) is taken as absent.
`director_share` (the B-norm share) is still returned for the record.

Roughness is the neighbour correlation Σ f_i·f_j / (½ Σ |f_i|² + |f_j|²) over
the pairs of nodes of each cell: 1 for a constant field, near cos(k h) for a
wave of wavenumber k on a mesh of spacing h, 0 for a value at a single node,
-1 for a checkerboard. A value on one column of nodes (a director front one
node wide) has 1/3, on quadrilaterals and on the bilayers' triangles (40 × 4
of either, measured): the threshold 1/4 calls rough only what is narrower
than that, a pattern of single nodes. Beam mode 8 on 40 × 4 cells has 0.93
(u_y on the P2 nodes) and 0.87 (θ on the P1 nodes). On
buckling-published (40 × 4 and 100 × 10, 0.3 to 3.9 kV) the θ correlation of
the relaxed operator's folds lies between -0.33 and +0.07 and their top 2 %
carry 0.14 to 0.98 of Σθ²; the step tangent's beam modes whose θ is spread
over the beam (top 2 % carrying at most 0.53) have +0.55 to +1.00, and its
mode 1 while the director front crosses the 100 × 10 mesh at 3 kV (top 2 %
carrying 0.75 to 0.88) +0.46 to +0.57.

What the shapes cannot tell apart: a u that is the elastic response to a
director fold from a u that buckles. Where u is one beam mode, the θ decides:
rough, a fold (a node-by-node pattern is the mesh's, and would put a critical
point or a growth onset wherever the mesh puts its nodes); otherwise a buckle.
On buckling-published (100 × 10) at 3 kV several of the lowest modes of the
step tangent, and from 0.8 kV on negative modes of the relaxed rate operator,
have a mid-line 85 to 98 % one mode and a θ of correlation -0.33 to +0.26:
folds, but for the few above 1/4. (With u alone deciding, the relaxed
operator's first such mode, at 795 V, was taken for the onset of buckling.)
A coupled buckle whose director front the mesh resolves worse than one node
column could be called a fold.

Two eigenvectors are compared by their B-overlap |v·Bw| / (‖v‖_B ‖w‖_B), the
cosine of the angle between the (u, θ) shapes: 1 for the same mode, 0 for
B-orthogonal ones (distinct eigenvectors of the pencil are).
"""

from __future__ import annotations

import math

import numpy as np

from lce_core.cases.thresholds import REPORTED_COEFFICIENTS, buckling_mode
from lce_core.stability.modes import as_function

INSTABILITIES = ("none", "buckling", "pullin", "director-fold")

LOCAL_NODES = 0.02  # "a few nodes": the top 2 % of a field's nodes (at least 4) ...
LOCAL_SHARE = 0.5  # ... carrying more than half of its Σ|f|²: localised
ROUGH = 0.25  # neighbour correlation below this: a node-scale pattern (a front one node wide has 1/3)
ABSENT = 1e-8  # a field with a nodal RMS below this fraction of the other's is not there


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
        self._pairs = {}

    def classify(self, vec) -> dict:
        """Kind of instability an eigenvector describes (see the module docstring):
        instability (one of INSTABILITIES but "none"), mode, parity, location (x, y)
        of its largest amplitude, director_share, local_share, mode_coefficients."""
        m = self.measures(vec)
        u_there, theta_there = m["u_rms"] > ABSENT * m["theta_rms"], m["theta_rms"] > ABSENT * m["u_rms"]
        mode, coef = 0, np.zeros(REPORTED_COEFFICIENTS)
        if m["profile"] is not None and u_there:
            mode, coef = buckling_mode(*m["profile"])
        u_global = u_there and m["local_share"] <= LOCAL_SHARE and m["u_correlation"] >= ROUGH
        theta_rough = theta_there and m["theta_correlation"] < ROUGH
        theta_localised = theta_there and m["theta_local"] > LOCAL_SHARE
        if u_global and mode >= 1 and not theta_rough:
            kind = "buckling"  # one beam mode; a θ on a few nodes but smooth there is a director front
        elif theta_rough or theta_localised or not u_there:
            kind = "director-fold"
        elif not u_global:
            kind = "pullin"
        else:
            kind = "buckling"
        parity = math.nan
        if kind == "buckling" and m["profile"] is not None:
            uy = m["profile"][1]
            parity = float(np.dot(uy, uy[::-1]) / max(np.dot(uy, uy), 1e-300))
        return {
            "instability": kind,
            "mode": int(mode) if kind == "buckling" else 0,
            "parity": parity,
            "location": m["theta_peak"] if kind == "director-fold" else m["u_peak"],
            "director_share": m["director_share"],
            "local_share": m["local_share"],
            "mode_coefficients": np.asarray(coef),
        }

    def measures(self, vec) -> dict:
        """The shape measures `classify` decides on, each within one field:

        director_share (θ part of the B-norm, not used to decide), local_share and
        theta_local (share of Σ|u|², Σθ² on the top LOCAL_NODES of the nodes),
        u_correlation and theta_correlation (neighbour correlations), u_rms and
        theta_rms (nodal, to tell a field that is absent), u_peak and theta_peak
        ((x, y) of the largest |u|, |θ|), profile ((x, u_y) along the case's
        mid-line, None where it has no mode numbering)."""
        s = self.solver
        comm = s.comm
        nown = s.owned_size()
        Bx = self.B.createVecLeft()
        self.B.mult(vec, Bx)
        x, bx = vec.getArray(readonly=True), Bx.getArray(readonly=True)
        # vec is in PETSc (owned) layout, which is the owned part of the local layout
        u_own, th_own = s.u_map[s.u_map < nown], s.theta_map[s.theta_map < nown]
        norm_u = comm.allreduce(float(np.dot(x[u_own], bx[u_own])))
        norm_th = comm.allreduce(float(np.dot(x[th_own], bx[th_own])))
        Bx.destroy()
        w = as_function(s, vec)  # ghost values filled: the cells' node pairs need them
        u = w.x.array[s.u_map].reshape(-1, 2)
        th = w.x.array[s.theta_map].reshape(-1, 1)
        u_local, u_peak, u_sq = self._localisation(s.Vu, u)
        th_local, th_peak, th_sq = self._localisation(s.V1, th)
        n_u = comm.allreduce(s.Vu.dofmap.index_map.size_local)
        n_th = comm.allreduce(s.V1.dofmap.index_map.size_local)
        profile = s.setup.mode_profile(s, w)
        return {
            "director_share": norm_th / max(norm_u + norm_th, 1e-300),
            "local_share": u_local,
            "theta_local": th_local,
            "u_correlation": self._correlation(s.Vu, u),
            "theta_correlation": self._correlation(s.V1, th),
            "u_rms": math.sqrt(u_sq / max(n_u, 1)),
            "theta_rms": math.sqrt(th_sq / max(n_th, 1)),
            "u_peak": u_peak,
            "theta_peak": th_peak,
            "profile": profile,
        }

    def _localisation(self, V, f):
        """(share of Σ|f|² on the top LOCAL_NODES of the nodes, (x, y) of the largest |f|,
        Σ|f|²) of a nodal field f (nodes × components) on V, over all ranks."""
        comm = self.solver.comm
        n_owned = V.dofmap.index_map.size_local
        amp = np.sum(f[:n_owned] ** 2, axis=1)
        amp_all = np.concatenate(comm.allgather(amp))  # a few 10^4 nodes at most
        X_all = np.concatenate(comm.allgather(self._coordinates(V)[:n_owned]))
        total = float(amp_all.sum())
        if amp_all.size == 0:
            return 0.0, (math.nan, math.nan), 0.0
        top = max(4, int(math.ceil(LOCAL_NODES * amp_all.size)))
        share = float(np.sort(amp_all)[::-1][:top].sum() / max(total, 1e-300))
        return share, tuple(X_all[int(np.argmax(amp_all))]), total

    def _correlation(self, V, f) -> float:
        """Neighbour correlation Σ f_i·f_j / (½ Σ |f_i|² + |f_j|²) over the node pairs of
        the owned cells (1 smooth, 0 a single node, -1 a checkerboard; 1 for f = 0)."""
        i, j = self._cell_pairs(V)
        a, b = f[i], f[j]
        num = self.solver.comm.allreduce(float(np.sum(a * b)))
        den = self.solver.comm.allreduce(float(0.5 * np.sum(a * a + b * b)))
        return num / den if den > 0 else 1.0

    def _cell_pairs(self, V):
        """Local node indices (i, j) of every pair of nodes of each owned cell, tabulated once
        (an edge shared by two cells counts twice; in a ratio that does not matter)."""
        key = id(V)
        if key not in self._pairs:
            msh = self.solver.msh
            cells = V.dofmap.list[: msh.topology.index_map(msh.topology.dim).size_local]
            a, b = np.triu_indices(cells.shape[1], 1)
            self._pairs[key] = (cells[:, a].ravel(), cells[:, b].ravel())
        return self._pairs[key]

    def _coordinates(self, V):
        """(x, y) of a space's dofs, tabulated once (the mesh does not move in the reference frame)."""
        key = id(V)
        if key not in self._dof_xy:
            self._dof_xy[key] = V.tabulate_dof_coordinates()[:, :2]
        return self._dof_xy[key]
