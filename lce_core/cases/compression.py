"""Clamped-clamped strip under imposed end shortening (plane strain, no field).

The check of the stability analysis against Euler buckling: a straight strip
of length L and thickness h, both ends clamped, the right end pushed in by
u_x = (λ - 1) L with u_y = 0. The director is held at θ0 everywhere and φ = 0,
so the strip is a plain hyperelastic solid (the `compression` preset also sets
r = 1, a0 = 0 and no branches: isotropic, incompressible). A thin strip
buckles at the end shortening ε = π²/3 (h/L)² (mode 1, symmetric); with the
mid-span transverse displacement held (`geometry.hold_midspan`), the first
mode is suppressed and it buckles antisymmetrically (mode 2, ε ≈ 2.05 times
higher). Shear deformation lowers both by a few per cent at L/h = 20.
"""

import numpy as np

from lce_core.cases.base import Fix, Setup, everywhere, on_x


class Compression(Setup):
    name = "compression"
    electric = False
    clamped_ends = ("left", "right")

    @classmethod
    def preset(cls, preset, values):
        # a plain isotropic, incompressible hyperelastic strip (θ is held, no field)
        values["material"].update(r=1.0, theta0=0.0, a0=0.0, k1=0.0, k2=0.0, eta0=0.0, density=0.0, branches=[])
        # Euler strip: L/h = 20, four Q2 cells through the thickness resolve bending.
        values["geometry"] = {
            "Lx": 20e-3,
            "aspect_ratio": 20.0,
            "nx": 80,
            "ny": 4,
            "cell": "quadrilateral",
            "electrode_height": 0.5,
            "grading": 1.0,
            "hold_midspan": False,
        }
        values["loading"] = {"strain_rate": 1e-3, "shortening": 0.012, "steps": 24}
        values["numerics"].update(inertia=False, stability="eigen")
        return values

    @classmethod
    def duration(cls, case):
        return case.loading["shortening"] / case.loading["strain_rate"]

    def load_value(self, t):
        """Imposed stretch λ = 1 - (strain rate) t."""
        return 1.0 - self.case.loading["strain_rate"] * t

    def fixes(self):
        push = lambda t: (self.load_value(t) - 1.0) * self.lx  # noqa: E731
        right = on_x(self.lx)
        out = self.clamp(on_x(0.0)) + [
            Fix("u", right, push, component=0),
            Fix("u", right, component=1),
            Fix("theta", everywhere, float(np.radians(self.case.material["theta0"])), entities="facets"),
            Fix("phi", everywhere, entities="facets"),
        ]
        if self.case.geometry["hold_midspan"]:
            out.append(Fix("u", on_x(0.5 * self.lx), component=1, entities="facets"))
        return out

    def probe_points(self):
        return {"lambda1": (0.25 * self.lx, 0.5 * self.ly), "theta": (0.25 * self.lx, 0.5 * self.ly)}

    def midline_points(self):
        x = np.linspace(0.0, self.lx, self.case.output["midline_points"])
        return np.stack([x, np.full(x.size, 0.5 * self.ly)], axis=1)

    def mode_profile(self, solver, w):
        pts = self.midline_points()
        return pts[:, 0], solver.displacement_at(pts, w)[:, 1]

    def extra_history(self, solver):
        return {
            "stretch": self.load_value(solver.t),
            "midline_amplitude": float(
                np.abs(solver.displacement_at(self.midline_points())[:, 1]).max() * self.case.Ly
            ),
        }

    def history_variables(self):
        return {
            "stretch": ("1", "imposed stretch λ = L/Lx"),
            "midline_amplitude": ("m", "max |u_y| along the mid-line y = Ly/2"),
        }
