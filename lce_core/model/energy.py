"""Free-energy terms of the dielectric nematic LCE (eqs 55-69).

Each function is one term of ψ_R written in the kinematic quantities; stresses,
director torques and the electric displacement follow by differentiation
(see `tests/closed_forms.py` for Appendix C, which the tests hold these
against). Arguments are UFL expressions, so the same code serves the global
weak form, quadrature-point kernels and the material-point driver.
"""

import ufl

from lce_core.model.kinematics import isochoric, shape_tensor, shape_tensor_inverse


def semisoft_parameter(Fbar, a0, ap, m):
    """ā = a0 / (m [tr(F̄ᵀF̄) - 3] + 1) + a_p (eqs 64, 66); returns (ā, ā_t)."""
    a_t = a0 / (m * (ufl.tr(Fbar.T * Fbar) - 3.0) + 1.0)
    return a_t + ap, a_t


def nematic_tensor(Fbar, n, n0, r):
    """K̄ = l^{-1} F̄ l0 F̄ᵀ (eq 61)."""
    return shape_tensor_inverse(n, r) * Fbar * shape_tensor(n0, r) * Fbar.T


def semisoft_norm(Fbar, n, n0):
    """‖n̄_F‖² = tr[(n⊗n) F̄ (I - n0⊗n0) F̄ᵀ] (eqs 63, 65)."""
    P0 = ufl.Identity(3) - ufl.outer(n0, n0)
    return ufl.dot(n, Fbar * P0 * Fbar.T * n)


def psi_semisoft(F, n, n0, mu, mua_ratio, r, a0, ap, m):
    """Modified semi-soft energy of one branch, eqs 57 and 59.

    ψ = μ/2 [(tr K̄ - 3) + 2 (μ_a/μ0) (tr K̄ - 3)²] + μ/2 ā(F̄) ‖n̄_F‖².
    With μ = μ0 this is the equilibrium term (57), since μ0 (μ_a/μ0) = μ_a; with
    μ = μ_(i) and F = Fe(i) it is the non-equilibrium term (59). F̄ is the
    isochoric part of the argument, so J-drift of Fv cannot leak in.
    """
    Fbar = isochoric(F)
    I1K = ufl.tr(nematic_tensor(Fbar, n, n0, r)) - 3.0
    abar, _ = semisoft_parameter(Fbar, a0, ap, m)
    return 0.5 * mu * (I1K + 2.0 * mua_ratio * I1K**2) + 0.5 * mu * abar * semisoft_norm(Fbar, n, n0)


def psi_anisotropic(F, n0, k1, k2):
    """ψ_anis = k1/(2 k2) (exp[k2 (Ī4 - 1)²] - 1), Ī4 = C̄ : n0⊗n0 (eq 60).

    The paper prints exp[k2(Ī4-1)² - 1]; the -1 belongs outside the exponential
    so that ψ_anis(I) = 0 (the stress C.15 is the same either way).
    k2 → 0 gives k1/2 (Ī4 - 1)², used when k2 = 0.
    """
    Fbar = isochoric(F)
    I4 = ufl.dot(n0, Fbar.T * Fbar * n0)
    x = (I4 - 1.0) ** 2
    return ufl.conditional(ufl.gt(abs(k2), 1e-14), k1 / (2.0 * k2 + 1e-300) * (ufl.exp(k2 * x) - 1.0), 0.5 * k1 * x)


def psi_volumetric_mixed(F, p, K):
    """Mixed form of ψ_vol = K/2 (J-1)² (eq 58): -p (J-1) - p²/(2K).

    Its p-variation is the penalty constraint E.4 and its F-derivative the
    -p J F^{-T} of C.11 with p = -K(J-1) at the stationary point.
    """
    J = ufl.det(F)
    return -p * (J - 1.0) - p**2 / (2.0 * K)


def psi_volumetric_three_field(F, p, Jt, K):
    """Hu-Washizu form of ψ_vol (eq 58): K/2 (J̃-1)² - p (J - J̃).

    The p-variation is the constraint J̃ = J (weakly, in the space of p), the
    J̃-variation p = -K(J̃-1) + (terms of the other energies in J̃), the
    F-derivative the -p J F^{-T} of C.11 as in the two-field form. Where the
    other energies do not depend on J̃, eliminating J̃ (J̃ = 1 - p/K) gives back
    -p(J-1) - p²/(2K) and p is the two-field pressure; otherwise the two differ
    by ∂ψ(F̃)/∂J̃ (in plane strain even without a field: F̄33 = J̃^{-1/3}).
    """
    J = ufl.det(F)
    return 0.5 * K * (Jt - 1.0) ** 2 - p * (J - Jt)


def psi_volumetric(F, K):
    """ψ_vol = K/2 (J - 1)² (eq 58), for pointwise drivers without a p field."""
    return 0.5 * K * (ufl.det(F) - 1.0) ** 2


def psi_frank(F, grad_theta, KF):
    """ψ_Frank = J K_F/2 ‖(∇n) F^{-1}‖² (eq 67).

    With H = Un⊗∇θ and |Un| = 1 (D.1) this is J K_F/2 ∇θ·C^{-1}∇θ.
    """
    J = ufl.det(F)
    Cinv = ufl.inv(F.T * F)
    return 0.5 * J * KF * ufl.dot(grad_theta, Cinv * grad_theta)


def permittivity(n, eps_perp, eps_par):
    """𝔻_n = (ε_c - ε_a) n⊗n + ε_a I (B.3)."""
    return (eps_par - eps_perp) * ufl.outer(n, n) + eps_perp * ufl.Identity(3)


def omega_electric(F, n, e_R, eps_perp, eps_par):
    """Electric enthalpy Ω = ψ_elec - e_R·d_R = -(J/2) e·𝔻_n e, e = F^{-T} e_R.

    Legendre transform of eq 68 to the potential φ as unknown: ∂Ω/∂F is the
    Maxwell stress C.17, ∂Ω/∂θ the m_Elec torque, and -∂Ω/∂e_R = d_R (eq 79).
    """
    J = ufl.det(F)
    e = ufl.inv(F).T * e_R
    return -0.5 * J * ufl.dot(e, permittivity(n, eps_perp, eps_par) * e)


def psi_gent_stiffening(F, inv_Jm):
    """Gent strain stiffening beyond the neo-Hookean part (not in the paper; nondimensional, μ0 = 1):

        ψ_G = -(Jm/2) ln(1 - (Ī1 - 3)/Jm) - (Ī1 - 3)/2,   Ī1 = tr(F̄ᵀF̄),

    with `inv_Jm` = 1/Jm; 0 switches it off (ψ_G = 0 exactly). Why this form: the
    Gent energy -(μ0 Jm/2) ln(1 - (Ī1 - 3)/Jm) models the finite extensibility
    of the network (it diverges as Ī1 - 3 → Jm) and expands as
    μ0/2 (Ī1 - 3) + μ0/(4 Jm) (Ī1 - 3)² + ...; its first term is the neo-Hookean
    energy, which the semi-soft term (57) already contains (its tr K̄ - 3 is
    Ī1 - 3 at r = 1, the nematic form of it otherwise), so it is subtracted and
    only the stiffening μ0/(4 Jm)(Ī1 - 3)² + O((Ī1 - 3)³) is added. Since Ī1 - 3
    is O(ε²) at a strain ε, that is O(ε⁴) in energy and O(ε³) in stress: the
    small-strain moduli, and the paper's model at small strain, are unchanged.
    Its stress is ∂ψ_G/∂F = (1/2) [(Ī1 - 3)/(Jm - (Ī1 - 3))] ∂Ī1/∂F. It is
    written with β = 1/Jm, Jm ln(1 - x/Jm) = ln(1 - β x)/β, behind a conditional
    on β > 0, so Jm = 0 (β = 0) divides by nothing. Past the lock (Ī1 - 3 ≥ Jm) the logarithm is
    not finite, which the Newton solver treats as a failed iterate.
    """
    Fbar = isochoric(F)
    x = ufl.tr(Fbar.T * Fbar) - 3.0
    on = ufl.gt(inv_Jm, 0.0)
    # off, the branch below is not taken; 1e-12 keeps it finite all the same (no 0/0, no log of x ≤ 0)
    beta = ufl.conditional(on, inv_Jm, 1e-12)
    return ufl.conditional(on, -0.5 * ufl.ln(1.0 - beta * x) / beta - 0.5 * x, 0.0)
