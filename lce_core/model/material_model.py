"""The constitutive model, written once (eqs 53-69).

`MaterialModel` gives every energy and dissipation potential of the paper's
model from the kinematics; the finite-element forms (`lce_core.fem.forms`) and
the material-point driver (`lce_core.calibrate.material_point`) take their stresses,
torques and tangents from it by differentiation. The Maxwell branches run a
closed-form C version of `branch_energy` (`lce_core/model/branches.c`, for speed),
which tests/test_viscous.py holds to this one with its first and second
derivatives.
"""

from __future__ import annotations

import ufl

from lce_core.model import energy
from lce_core.model.kinematics import director


class MaterialModel:
    """Energies per unit reference volume, nondimensional (stress scale μ0).

    `c` holds the material constants as `fem.Constant`s (`MaterialConstants`),
    so one compiled kernel serves every parameter value of a sweep.
    """

    def __init__(self, constants):
        self.c = constants

    def equilibrium_terms(self, F, theta, grad_theta=None, e_R=None) -> dict:
        """The terms of the equilibrium free energy and electric enthalpy.

        ψ_eq (eq 57), ψ_anis (eq 60), the optional Gent term; with ∇θ the Frank energy (eq 67) and with
        the reference field e_R = -∇φ the electric enthalpy Ω (Legendre
        transform of eq 68). Gradient terms are absent at a material point.

        n0 = n(θ0(x)), θ0(x) = `c.reference_angle`. With a director imperfection
        (a texture δθ0(x)) the network's energies are minimal at θ = θ0(x), but
        the Frank energy (eq 67) measures the distortion of n itself, so the
        texture carries a Frank torque K_F ∇²δθ0 at zero load (the nematic
        elasticity does not know the crosslinking texture). It is of order
        K_F ε/(μ L²): 2e-10 of the residual for 2° in mode 2 on the Fréedericksz
        sample.
        """
        c = self.c
        n, n0 = director(theta), director(c.reference_angle)
        terms = {
            "psi_eq": energy.psi_semisoft(F, n, n0, 1.0, c.mua_ratio, c.r, c.a0, c.ap, c.m),
            "psi_anis": energy.psi_anisotropic(F, n0, c.k1, c.k2),
            # beyond the paper, 0 unless material.gent_Jm > 0
            "psi_gent": energy.psi_gent_stiffening(F, c.gent_inv_Jm),
        }
        if grad_theta is not None:
            terms["psi_frank"] = energy.psi_frank(F, grad_theta, c.KF)
        if e_R is not None:
            terms["omega_elec"] = energy.omega_electric(F, n, e_R, c.eps_perp, c.eps_par)
        return terms

    def volumetric_mixed(self, F, p):
        """-p (J - 1) - p²/(2K): the mixed form of ψ_vol (eq 58, E.4)."""
        return energy.psi_volumetric_mixed(F, p, self.c.K)

    def volumetric_three_field(self, F, p, Jt):
        """K/2 (J̃-1)² - p (J - J̃): the Hu-Washizu form of ψ_vol (three-field)."""
        return energy.psi_volumetric_three_field(F, p, Jt, self.c.K)

    def volumetric(self, F):
        """ψ_vol = K/2 (J - 1)² (eq 58), p eliminated."""
        return energy.psi_volumetric(F, self.c.K)

    def branch_energy(self, Fe, theta):
        """ψ̂(Fe, θ): a non-equilibrium branch's energy per unit modulus μ_(i) (eq 59)."""
        c = self.c
        n0 = director(c.reference_angle)
        return energy.psi_semisoft(Fe, director(theta), n0, 1.0, c.mua_ratio, c.r, c.a0, c.ap, c.m)

    def kelvin_voigt_potential(self, F, F_dot):
        """Dissipation potential of the Kelvin-Voigt damper, Φ = η0 J/2 D:D, D = sym(Ḟ F⁻¹).

        Its rate derivative ∂Φ/∂Ḟ = η0 J D F^{-T} is the stress of eq 53 and
        2Φ = Ḟ:∂Φ/∂Ḟ the dissipated power.
        """
        D = ufl.sym(F_dot * ufl.inv(F))
        return 0.5 * self.c.eta0 * ufl.det(F) * ufl.inner(D, D)

    def kelvin_voigt_stress(self, F, F_dot):
        """P_kv = ∂Φ/∂Ḟ at fixed F (eq 53)."""
        rate = ufl.variable(F_dot)
        return ufl.diff(self.kelvin_voigt_potential(F, rate), rate)

    def rotational_potential(self, theta_dot):
        """γ1/2 θ̇²: director rotational viscosity (beyond the paper; see `forms`)."""
        return 0.5 * self.c.gamma_rot * theta_dot**2
