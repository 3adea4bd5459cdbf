"""The unknowns of one simulation and everything a step changes.

Mixed space: u (degree `numerics.u_degree`, vector; on triangles in three-field
P2 with the cubic bubble, `displacement_element`), p, θ, φ (degree 1) and, in
plane stress, F33 (degree 1). With `numerics.formulation: three-field` p is
discontinuous and a volume ratio J̃ in the same space comes last (see
`volume_element`). `MixedState` holds the current iterate `w`, the last
accepted state `w_n`, the Newmark vectors (u_n, v_n, a_n) and the rate of the
last step (for the predictor), and commits, rolls back and copies them.

The order of the fields is fixed (u, p, θ, φ [, F33] [, J̃]): p is sub-space 1
in both formulations (the stability count reads it there) and J̃ is last, so
the boundary conditions and the maps of the other fields do not move.
"""

from __future__ import annotations

import basix.ufl
import numpy as np
import ufl
from dolfinx import fem

from lce_core.fem.imperfection import initial_director
from lce_core.fem.timeint import Newmark
from lce_core.model.kinematics import deformation_gradient, modified_deformation_gradient

FIELDS = ("u", "p", "theta", "phi", "F33", "Jt")
FORMULATIONS = ("two-field", "three-field")


def volume_element(cell):
    """The discontinuous space of p and J̃ in the three-field formulation.

    Quadrilaterals: P1-disc, the linear polynomials 1, X, Y per cell (basix
    "DPC", degree 1, on the reference cell; 3 dofs). Q2/P1-disc is the
    classical inf-sup stable pair (Boffi, Brezzi & Fortin, Mixed Finite Element
    Methods, §8.6), and the pressure keeps first-order accuracy. "DG" degree 1
    on a quadrilateral is Q1-disc (4 dofs, with the bilinear XY mode), which is
    not stable with Q2: one spurious mode, and β_h falls like h (0.30, 0.17,
    0.087 at h = 1/4, 1/8, 1/16 on the unit square; `lce_core.fem.infsup`).
    The bilayer meshes are affine (graded rectangles), where the mapped DPC
    space is the physical P1.

    Triangles: P1-disc ("DG" 1), with u in P2 enriched by the cubic bubble
    (`displacement_element`): the Crouzeix–Raviart pair P2+/P1-disc, stable
    on every shape-regular mesh. With P0 (one value a cell, the stable P2/P0
    pair) the linear part of det F in a P2 triangle is free of volumetric
    energy, and the bending bilayer collapsed in exactly that mode: a row of
    triangles above the embedded electrode at det F = 0.40 with J̃ = 0.997.
    Plain P2/P1-disc is not stable: on the 'right'-diagonal meshes of the
    bilayers it has spurious pressure modes at the corners and β_h = O(h) on
    the rest (`lce_core.fem.infsup`, tests/test_infsup.py).

    A discontinuous p constrains J cell by cell: with J̃ in the same space the
    constraint ∫ δp (J - J̃) = 0 makes J̃ the cell-wise L² projection of J, and
    every term that sees the volume sees J̃. A continuous p (two-field) only
    constrains the projection of J on the continuous degree-1 space.
    """
    family = {basix.CellType.quadrilateral: "DPC", basix.CellType.triangle: "DG"}.get(cell)
    if family is not None:
        return basix.ufl.element(family, cell, 1)
    raise ValueError(f"three-field formulation: no pressure space for cell {cell}")


def displacement_element(cell, degree, three_field):
    """The vector element of u: Lagrange of `degree`, or on triangles in the
    three-field formulation at degree 2, P2 ⊕ cubic bubble (P2+).

    P2+/P1-disc is the Crouzeix–Raviart element (RAIRO Anal. Numér. R-3 (1973)
    33–75; Boffi, Brezzi & Fortin, ch. 8): write q = q0 + q1, q0 the cell
    means; P2 controls q0 (P2/P0 is stable) and the bubble b = λ1λ2λ3
    controls q1, since v = b ∇q1 on a cell gives ∫ q1 div v = -∫ b |∇q1|².
    The pair is inf-sup stable with β_h bounded below as h → 0 (0.387 on
    the unit square's 'right' meshes at every h). basix's bubble dof is the value at
    the centroid, so every u dof is a displacement at a point (the P2 nodes
    and the centroids): dof coordinates, nodal maps and interpolation to
    Lagrange spaces behave as for P2. Degree ≥ 3 contains the cubic bubble
    already (P3/P1-disc ⊃ P2+/P1-disc); quadrilaterals keep Q2 (Q2/P1-disc is
    stable, `volume_element`).
    """
    if three_field and cell == basix.CellType.triangle and degree == 2:
        scalar = basix.ufl.enriched_element(
            [basix.ufl.element("Lagrange", cell, 2), basix.ufl.element("Bubble", cell, 3)]
        )
        return basix.ufl.blocked_element(scalar, shape=(2,))
    return basix.ufl.element("Lagrange", cell, degree, shape=(2,))


class MixedState:
    def __init__(self, msh, case, plane_stress: bool):
        num = case.numerics
        self.plane_stress = plane_stress
        self.three_field = num.get("formulation", "two-field") == "three-field"
        self.inertia = bool(num["inertia"])
        cell = msh.basix_cell()
        Pu = displacement_element(cell, num["u_degree"], self.three_field)
        P1 = basix.ufl.element("Lagrange", cell, 1)
        Pp = volume_element(cell) if self.three_field else P1
        elements = [Pu, Pp, P1, P1] + ([P1] if plane_stress else []) + ([Pp] if self.three_field else [])
        self.W = fem.functionspace(msh, basix.ufl.mixed_element(elements))
        self.jt_index = len(elements) - 1 if self.three_field else None
        self.w = fem.Function(self.W, name="state")
        self.w_n = fem.Function(self.W)
        self.Vu, self.u_map = self.collapse(0)
        self.V1, self.theta_map = self.collapse(2)
        self.phi_map = self.collapse(3)[1]
        self.u_n = fem.Function(self.Vu)
        self.v_n = fem.Function(self.Vu)
        self.a_n = fem.Function(self.Vu)
        self.newmark = Newmark(num["newmark_beta"], num["newmark_gamma"])
        self.rate = None
        # θ(t = 0) = θ0(x): θ0 plus the texture of a director imperfection, the reference director n0
        self.w.x.array[self.theta_map] = initial_director(case, self.V1)
        if plane_stress:
            self.w.x.array[self.collapse(4)[1]] = 1.0
        if self.three_field:  # J̃ = 1 (interpolated: the DPC dofs need not be values)
            Vj, self.jt_map = self.collapse(self.jt_index)
            one = fem.Function(Vj)
            one.interpolate(lambda x: np.ones(x.shape[1]))
            self.w.x.array[self.jt_map] = one.x.array
        self.w.x.scatter_forward()
        self.w_n.x.array[:] = self.w.x.array

    def collapse(self, i):
        """(collapsed subspace, its dofs in the mixed space) of field i."""
        V, dofs = self.W.sub(i).collapse()
        return V, np.asarray(dofs, dtype=np.int64).ravel()

    @property
    def owned_size(self) -> int:
        """Dofs this rank owns: the PETSc layout of a vector on the mixed space."""
        return self.W.dofmap.index_map.size_local * self.W.dofmap.index_map_bs

    @property
    def global_size(self) -> int:
        return self.W.dofmap.index_map.size_global * self.W.dofmap.index_map_bs

    # -- UFL views --------------------------------------------------------
    def split(self, w=None):
        """(u, p, θ, φ, F33 or None) of the iterate (or of another Function on W)."""
        parts = ufl.split(self.w if w is None else w)
        return (*parts[:4], parts[4] if self.plane_stress else None)

    def volume_ratio(self, w=None):
        """J̃ of the iterate (or of another Function on W): None in the two-field formulation."""
        if not self.three_field:
            return None
        return ufl.split(self.w if w is None else w)[self.jt_index]

    def modified_deformation_gradient(self, w=None):
        """F̃ (`kinematics.modified_deformation_gradient`), None in the two-field formulation."""
        Jt = self.volume_ratio(w)
        if Jt is None:
            return None
        return modified_deformation_gradient(self.deformation_gradient(w), Jt, plane_strain=not self.plane_stress)

    def deformation_gradient(self, w=None):
        u, *_, F33 = self.split(w)
        return deformation_gradient(ufl.grad(u), F33)

    def previous_deformation_gradient(self):
        """F of the last accepted step."""
        F33 = self.split(self.w_n)[4]
        return deformation_gradient(ufl.grad(self.u_n), F33)

    # -- steps ------------------------------------------------------------
    def predict(self, dt):
        """Linear extrapolation of the last step: Newton starts O(Δt²) off."""
        if self.rate is not None:
            self.w.x.array[:] = self.w_n.x.array + dt * self.rate
            self.w.x.scatter_forward()

    def commit(self, dt):
        """Accept the iterate as the state at t + Δt (Newmark update, w_n ← w)."""
        u_new = self.w.x.array[self.u_map]
        u_n, v_n, a_n = self.u_n.x.array, self.v_n.x.array, self.a_n.x.array
        if self.inertia:
            a_new = self.newmark.acceleration(u_new, u_n, v_n, a_n, dt)
            v_n[:] = self.newmark.velocity(a_new, v_n, a_n, dt)
            a_n[:] = a_new
        else:
            v_n[:] = (u_new - u_n) / dt
        u_n[:] = u_new
        self.rate = (self.w.x.array - self.w_n.x.array) / dt
        self.w_n.x.array[:] = self.w.x.array

    def rollback(self):
        self.w.x.array[:] = self.w_n.x.array

    def shift(self, dw):
        """w ← w + δw on the iterate and its committed copies (w_n, whose θ is the θ_n of
        the director viscosity and the rates; the Newmark u_n), v_n and a_n unchanged:
        no velocity or acceleration is created."""
        self.w.x.array[:] += dw
        self.w_n.x.array[:] += dw
        self.u_n.x.array[:] += dw[self.u_map]
        self.w.x.scatter_forward()

    def save(self) -> dict:
        out = {k: getattr(self, k).x.array.copy() for k in ("w", "w_n", "u_n", "v_n", "a_n")}
        out["rate"] = None if self.rate is None else self.rate.copy()
        return out

    def restore(self, saved: dict):
        for k in ("w", "w_n", "u_n", "v_n", "a_n"):
            getattr(self, k).x.array[:] = saved[k]
        self.w.x.scatter_forward()
        self.rate = None if saved["rate"] is None else saved["rate"].copy()

    # -- fields on their own spaces ----------------------------------------
    def displacement(self, w=None):
        """u of the iterate (or of another Function `w` on W) on its own space."""
        u = fem.Function(self.Vu)
        u.x.array[:] = (self.w if w is None else w).x.array[self.u_map]
        return u

    def director_angle(self):
        th = fem.Function(self.V1)
        th.x.array[:] = self.w.x.array[self.theta_map]
        return th

    def potential(self):
        """φ (nondimensional) on the degree-1 space."""
        phi = fem.Function(self.V1)
        phi.x.array[:] = self.w.x.array[self.phi_map]
        return phi
