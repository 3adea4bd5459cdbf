"""Uniaxial tension validation (Section 7.1, Fig 5): plane stress, no field.

Left end u = 0; right end pulled, u_x = (λ - 1) Lx at a constant engineering
strain rate, u_y = 0 (grips). The engineering stress is the reaction force on
the pulled end over the reference cross-section Ly (per unit thickness).
"""

import copy

from lce_core.cases import tables
from lce_core.cases.base import Fix, Setup, everywhere, on_x


class Uniaxial(Setup):
    name = "uniaxial"
    plane_stress = True
    electric = False
    clamped_ends = ("left", "right")  # the grips

    @classmethod
    def preset(cls, preset, values):
        # the Fig 5 sample: Table 2's six branches under both presets; η0 is not in
        # Table 1 (see docs/cases.md)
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

    def fixes(self):
        pull = lambda t: (self.load_value(t) - 1.0) * self.lx  # noqa: E731
        right = on_x(self.lx)
        return self.clamp(on_x(0.0)) + [
            Fix("u", right, pull, component=0, name="grip"),
            Fix("u", right, component=1),
            Fix("phi", everywhere),
        ]

    def probe_points(self):
        return {"lambda1": (0.5 * self.lx, 0.5 * self.ly), "theta": (0.5 * self.lx, 0.5 * self.ly)}

    def extra_history(self, solver):
        force = solver.reaction("grip")
        sc = solver.scales
        return {"stretch": self.load_value(solver.t), "engineering_stress": force * sc.stress / self.ly}

    def history_variables(self):
        return {
            "stretch": ("1", "imposed stretch λ = L/Lx"),
            "engineering_stress": ("Pa", "reaction force over the reference cross-section"),
        }
