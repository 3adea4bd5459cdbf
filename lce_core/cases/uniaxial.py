"""Uniaxial tension validation (Section 7.1, Fig 5): plane stress, no field.

Left end u = 0; right end pulled, u_x = (λ - 1) Lx at a constant engineering
strain rate, u_y = 0 (grips). The engineering stress is the reaction force on
the pulled end over the reference cross-section Ly (per unit thickness).
"""
import numpy as np
from dolfinx import fem
from dolfinx.fem import petsc as fem_petsc

from .base import Setup


class Uniaxial(Setup):
    plane_stress = True
    electric = False

    def boundary_conditions(self, W, msh, load):
        tol = 1e-8
        lx = self.lx
        self.pull = fem.Constant(msh, 0.0)
        zero = fem.Constant(msh, 0.0)
        Wu, Wphi = W.sub(0), W.sub(3)
        left = lambda x: np.isclose(x[0], 0.0, atol=tol)  # noqa: E731
        right = lambda x: np.isclose(x[0], lx, atol=tol)  # noqa: E731
        everywhere = lambda x: np.ones(x.shape[1], dtype=bool)  # noqa: E731
        self.right_x_dofs = self.dofs_on(Wu.sub(0), msh, right)
        return self.clamp(W, msh, left) + [
                fem.dirichletbc(self.pull, self.right_x_dofs, Wu.sub(0)),
                fem.dirichletbc(zero, self.dofs_on(Wu.sub(1), msh, right), Wu.sub(1)),
                fem.dirichletbc(zero, self.dofs_on(Wphi, msh, everywhere), Wphi)]

    def on_load(self, solver, t):
        self.pull.value = (self.load_value(t) - 1.0) * self.lx

    def probe_points(self):
        return {"lambda1": (0.5 * self.lx, 0.5 * self.ly), "theta": (0.5 * self.lx, 0.5 * self.ly)}

    def extra_history(self, solver):
        b = fem_petsc.assemble_vector(solver.F_form)      # unconstrained residual = reaction
        b.ghostUpdate()
        nloc = solver.W.dofmap.index_map.size_local * solver.W.dofmap.index_map_bs
        dofs = self.right_x_dofs[self.right_x_dofs < nloc]
        force = solver.comm.allreduce(float(b.array[dofs].sum()))
        b.destroy()
        sc = solver.scales
        return {"stretch": self.load_value(solver.t), "engineering_stress": force * sc.stress / self.ly}

    def history_variables(self):
        return {"stretch": ("1", "imposed stretch λ = L/Lx"),
                "engineering_stress": ("Pa", "reaction force over the reference cross-section")}
