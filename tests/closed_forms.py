"""Closed-form constitutive relations of Appendix C, for checking the energy derivatives.

The solver never uses these: it differentiates the energies of `lce_core.energy`.
Tests evaluate both at random admissible states; agreement catches sign and
factor slips in either. Notes from re-deriving them:
- C.6 labels the branch stress "elastic" but multiplies by F^{-T}: it is
  ∂ψ_i(F Fv^{-1})/∂F, the branch's share of the total P (Fe^{-T}Fv^{-T} = F^{-T}).
- m_Elec (C.21) is ∂ψ_elec/∂n at fixed d_R; at fixed e_R the derivative of the
  electric enthalpy differs from it by a multiple of n, so only the torques
  h = -m·Un (D.4) agree, which is all the model uses.
- With r_⊥ = 1 (it cancels in K̄), k = 1/r - 1 (eq 62).
"""

import ufl

from lce_core.model.energy import nematic_tensor, permittivity, semisoft_norm, semisoft_parameter
from lce_core.model.kinematics import isochoric, rotated_director, shape_tensor

I3 = ufl.Identity(3)


def dev(A):
    """𝔸 : A = A - tr(A)/3 I (C.7)."""
    return A - ufl.tr(A) / 3.0 * I3


def semisoft_bracket(F, n, n0, mua_ratio, r, a0, ap, m):
    """[ḡ0 K̄0 - (m/a0) ‖n̄_F‖² ā_t² B̄0 + ā Z̄0] of C.6/C.11 (per unit modulus)."""
    Fb = isochoric(F)
    K = nematic_tensor(Fb, n, n0, r)
    g0 = 1.0 + 4.0 * mua_ratio * (ufl.tr(K) - 3.0)  # C.8
    abar, a_t = semisoft_parameter(Fb, a0, ap, m)
    B = Fb * Fb.T
    Z = ufl.outer(n, n) * Fb * (I3 - ufl.outer(n0, n0)) * Fb.T  # C.14
    return g0 * dev(K) - (m / a0) * semisoft_norm(Fb, n, n0) * a_t**2 * dev(B) + abar * dev(Z)


def P_semisoft(F, n, n0, mu, mua_ratio, r, a0, ap, m):
    """C.11 without the pressure term (μ = μ0), or C.6 with F → Fe inside the bracket."""
    return mu * semisoft_bracket(F, n, n0, mua_ratio, r, a0, ap, m) * ufl.inv(F).T


def P_branch(F, Fv, n, n0, mu, mua_ratio, r, a0, ap, m):
    """C.6: branch contribution to P, μ_i [bracket(Fe)] F^{-T}."""
    Fe = F * ufl.inv(Fv)
    return mu * semisoft_bracket(Fe, n, n0, mua_ratio, r, a0, ap, m) * ufl.inv(F).T


def mandel_branch(F, Fv, n, n0, mu, mua_ratio, r, a0, ap, m):
    """C.9: M(i) = μ_i Feᵀ [bracket(Fe)] Fe^{-T}."""
    Fe = F * ufl.inv(Fv)
    return mu * Fe.T * semisoft_bracket(Fe, n, n0, mua_ratio, r, a0, ap, m) * ufl.inv(Fe).T


def P_anisotropic(F, n0, k1, k2):
    """C.15: 2 k1 (Ī4 - 1) exp[k2 (Ī4 - 1)²] N̄0 F^{-T}."""
    Fb = isochoric(F)
    a = Fb * n0
    I4 = ufl.dot(a, a)
    return 2.0 * k1 * (I4 - 1.0) * ufl.exp(k2 * (I4 - 1.0) ** 2) * dev(ufl.outer(a, a)) * ufl.inv(F).T


def P_frank(F, theta, grad_theta, KF):
    """C.16 with H = Un ⊗ ∇θ (D.1)."""
    J = ufl.det(F)
    Fi = ufl.inv(F)
    H = ufl.outer(rotated_director(theta), grad_theta)
    G = H * Fi
    return 0.5 * J * KF * (ufl.inner(G, G) * I3 - 2.0 * Fi.T * H.T * H * Fi) * Fi.T


def electric_displacement(F, n, e_R, eps_perp, eps_par):
    """d_R = J F^{-1} 𝔻_n F^{-T} e_R (B.7, eq 79)."""
    Fi = ufl.inv(F)
    return ufl.det(F) * Fi * permittivity(n, eps_perp, eps_par) * Fi.T * e_R


def P_maxwell(F, n, e_R, eps_perp, eps_par):
    """C.17 evaluated with d_R from B.7."""
    J = ufl.det(F)
    Dinv = ufl.inv(permittivity(n, eps_perp, eps_par))
    Fd = F * electric_displacement(F, n, e_R, eps_perp, eps_par)
    return (1.0 / J) * (Dinv * ufl.outer(Fd, Fd) - 0.5 * ufl.inner(Dinv, ufl.outer(Fd, Fd)) * I3) * ufl.inv(F).T


def sigma_frank(F, grad_theta, KF):
    """D.5: σ_Frank = J K_F F^{-1} F^{-T} ∇θ."""
    Fi = ufl.inv(F)
    return ufl.det(F) * KF * Fi * Fi.T * grad_theta


def m_semisoft(F, n, n0, mu, mua_ratio, r, a0, ap, m):
    """m_EQ (C.21, μ = μ0) or one term of m_NEQ (F → Fe, μ = μ_i)."""
    Fb = isochoric(F)
    K = nematic_tensor(Fb, n, n0, r)
    g0 = 1.0 + 4.0 * mua_ratio * (ufl.tr(K) - 3.0)
    abar, _ = semisoft_parameter(Fb, a0, ap, m)
    k = 1.0 / r - 1.0
    return k * mu * g0 * Fb * shape_tensor(n0, r) * Fb.T * n + mu * abar * Fb * (I3 - ufl.outer(n0, n0)) * Fb.T * n


def m_electric(F, n, e_R, eps_perp, eps_par):
    """m_Elec = ε̃ J^{-1} (F d_R ⊗ F d_R) n, ε̃ = (ε_a - ε_c)/(ε_a ε_c) (C.21, eq 69)."""
    eps_t = (eps_perp - eps_par) / (eps_perp * eps_par)
    Fd = F * electric_displacement(F, n, e_R, eps_perp, eps_par)
    return eps_t / ufl.det(F) * ufl.outer(Fd, Fd) * n


def torque(m_total, theta):
    """h = -m · Un (D.4)."""
    return -ufl.dot(m_total, rotated_director(theta))
