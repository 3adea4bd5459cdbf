"""Nondimensional material constants as `fem.Constant`s.

Every physical parameter is a Constant so that one compiled kernel serves a
whole sweep; values are scaled by `Scales` (stress μ0, length Ly, potential
Ly sqrt(μ0/ε_a), time 1 s) so the discrete system is O(1).

The one field among them is the texture δθ0(x) of a director imperfection
(`lce_core.params.imperfection`): the cross-linking director is
n0 = n(θ0 + δθ0(x)), `reference_angle`. Without one it is absent and n0 is the
Constant's, the same forms as before imperfections existed.
"""

import math

from dolfinx import fem

from lce_core.params import imperfection
from lce_core.params.case import EPS0, Case


class MaterialConstants:
    def __init__(self, msh, case: Case):
        m, s = case.material, case.scales
        mu0 = m["mu0"]
        c = lambda v: fem.Constant(msh, float(v))  # noqa: E731
        self.mua_ratio = c(m["mu_a"] / mu0)
        self.r = c(m["r"])
        self.a0, self.ap, self.m = c(m["a0"]), c(m["ap"]), c(m["m"])
        self.theta0 = c(math.radians(m["theta0"]))
        self.K = c(m["bulk_ratio"])
        self.k1, self.k2 = c(m["k1"] / mu0), c(m["k2"])
        self.KF = c(m["frank"] / (mu0 * s.length**2))
        eps_scale = s.permittivity
        self.eps_perp = c(m["eps_perp"] * EPS0 / eps_scale)
        self.eps_par = c(m["eps_par"] * EPS0 / eps_scale)
        self.rho = c(m["density"] * s.length**2 / (mu0 * s.time**2))
        self.eta0 = c(m["eta0"] / (mu0 * s.time))
        self.gamma_rot = c(m["rotational_viscosity"] / (mu0 * s.time))
        # Gent stiffening (energy.psi_gent_stiffening) as 1/Jm: 0 is off, no division by zero
        self.gent_inv_Jm = c(1.0 / m["gent_Jm"] if m.get("gent_Jm", 0.0) > 0 else 0.0)
        self.branches = [(b["mu"] / mu0, b["tau"] / s.time) for b in m["branches"]]
        self.texture = self._texture(msh, case)

    @staticmethod
    def _texture(msh, case):
        """δθ0(x) [rad] on the degree-1 Lagrange space (θ's), by its nodal values: the ones
        `lce_core.fem.imperfection.initial_director` gives θ(t = 0); None without a director
        imperfection. Nodal, not pointwise: at the quadrature points θ0 + δθ0 is then the
        interpolant θ(0) is, so n = n0 there and the reference state is stress-free."""
        if not imperfection.mode_entries(case, "director"):
            return None
        texture = fem.Function(fem.functionspace(msh, ("Lagrange", 1)), name="director_texture")
        texture.interpolate(lambda x: imperfection.director_offset(case, x[0]))
        return texture

    @property
    def reference_angle(self):
        """θ0(x) of the cross-linking director n0 (UFL): θ0, plus δθ0(x) with a director imperfection."""
        return self.theta0 if self.texture is None else self.theta0 + self.texture
