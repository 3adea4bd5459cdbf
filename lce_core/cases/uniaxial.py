"""Uniaxial tension validation (Section 7.1, Fig 5): plane stress, no field.

Left end u = 0; right end pulled, u_x = (λ - 1) Lx at a constant engineering
strain rate, u_y = 0 (grips). The engineering stress is the reaction force on
the pulled end over the reference cross-section Ly (per unit thickness).
"""

import copy

import numpy as np
from dolfinx import fem

from lce_core.cases import tables
from lce_core.cases.base import Setup


class Uniaxial(Setup):
    name = "uniaxial"
    plane_stress = True
    electric = False

    @classmethod
    def preset(cls, preset, values):
        # the Fig 5 sample: Table 2's six branches under both presets; η0 is not in
        # Table 1 (see README)
        values["material"].update(r=5.5, theta0=45.0, eta0=1.0e4, branches=copy.deepcopy(tables.PAPER_BRANCHES))
        values["geometry"] = {
            "Lx": 15e-3,
            "aspect_ratio": 5.0,
            "nx": 20,
            "ny": 4,
            "cell": "quadrilateral",
            "electrode_height": 0.5,
            "grading": 1.0,
        }
        values["loading"] = {"strain_rate": 0.01, "stretch_max": 2.5, "steps": 150}
        values["numerics"]["inertia"] = False
        return values

    @classmethod
    def duration(cls, case):
        return (case.loading["stretch_max"] - 1.0) / case.loading["strain_rate"]

    @classmethod
    def thresholds(cls, ds, load):
        return {"stress_at_final_stretch_Pa": float(ds["engineering_stress"].values[-1])}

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
            fem.dirichletbc(zero, self.dofs_on(Wphi, msh, everywhere), Wphi),
        ]

    def on_load(self, solver, t):
        self.pull.value = (self.load_value(t) - 1.0) * self.lx

    def probe_points(self):
        return {"lambda1": (0.5 * self.lx, 0.5 * self.ly), "theta": (0.5 * self.lx, 0.5 * self.ly)}

    def extra_history(self, solver):
        force = solver.reaction(self.right_x_dofs)
        sc = solver.scales
        return {"stretch": self.load_value(solver.t), "engineering_stress": force * sc.stress / self.ly}

    def history_variables(self):
        return {
            "stretch": ("1", "imposed stretch λ = L/Lx"),
            "engineering_stress": ("Pa", "reaction force over the reference cross-section"),
        }
