"""The weak forms of one simulation (Section 6, App. E).

The equilibrium equations E.1-E.4 are the first variation of one functional
Π = ∫ [ψ_eq + ψ_anis + ψ_Frank + Ω + ψ_vol,mixed] (electric enthalpy Ω with φ
as unknown). Added to it: the Maxwell branches' stress Σ S_i and condensed
tangent Σ A_i from quadrature-point data (`lce_core.fem.branches`), the inertia
ρ·a (Newmark), the Kelvin-Voigt stress ∂Φ/∂Ḟ (eq 53) and the director
rotational viscosity γ1 θ̇ (a regularisation beyond the paper), the last two
as rate derivatives of dissipation potentials.

Three-field (`numerics.formulation: three-field`, Hu-Washizu / Simo-Taylor-
Pister): ψ_vol,mixed becomes K/2 (J̃-1)² - p (J - J̃) with p and J̃
discontinuous (`state.volume_element`), and F̃ (det F̃ = J̃;
`kinematics.modified_deformation_gradient`: in plane strain (J̃/J)^{1/2} on
the in-plane block, F̃33 = 1) replaces F in every equilibrium term: ψ_eq,
ψ_anis, ψ_gent, ψ_Frank and Ω. Π stays one functional and UFL
differentiates it in (u, p, θ, φ, J̃).

In plane strain Ω = -(J/2) F⁻ᵀe_R·𝔻F⁻ᵀe_R and ψ_Frank = (K_F/2) J |F⁻ᵀ∇θ|²
are invariant under an in-plane dilation F → αF (J → α²J, F⁻ᵀ → F⁻ᵀ/α):
they depend on F only through its in-plane shape F/√J, which F̃ shares, so
Ω(F̃) = Ω(F) and ψ_Frank(F̃) = ψ_Frank(F) exactly. What F̃ changes is the
isochoric part the elastic energies see: F̄33 = J̃^{-1/3} instead of
J^{-1/3}, so a point of a cell can no longer trade det F for out-of-plane
shape at no volumetric cost.

The Maxwell branches see F̃ too (`branch_arguments`): a branch's energy is
ψ_neq(F̃ Fv⁻¹, θ), so its elastic part has the isochoric factor J̃^{-1/3} of the
equilibrium branch and a point cannot relax a branch by thinning inside its
cell either. The branches enter as a stress S = ∂ψ_neq/∂g and a condensed
tangent A at the points, g = (F̃11, F̃12, F̃21, F̃22, F̃33, θ); since F̃ is not
linear in (u, J̃), the consistent tangent of ∫ S·δg is A[dg]·δg + S·d(δg)[dw],
and the second term, zero in two-field (g linear in u), is what makes Newton
quadratic and the stability tangent exact here. The Kelvin-Voigt damping and
the inertia stay on F: they are rates of the motion, not energies of the
volume.
"""

from __future__ import annotations

import time

import ufl
from dolfinx import fem

from lce_core.model.kinematics import gradient3

# the terms of MaterialModel.equilibrium_terms, then ψ_vol, kinetic energy and KV dissipation
ENERGY_NAMES = ("psi_eq", "psi_anis", "psi_gent", "psi_frank", "omega_elec", "psi_vol", "kinetic", "dissipation_kv")


class Forms:
    """Compiled residual R, tangent ∂R/∂w and the pointwise expressions of one problem.

    `state`: a `MixedState`; `model`: a `MaterialModel`; `branches`: the
    `ViscousBranches`; `dt`: the step Constant; `qd`: the `QuadratureData` of
    the integrals (`dx` uses its degree).
    """

    def __init__(self, state, model, branches, qd, dt, case, jit):
        self.state, self.model, self.qd, self.dt = state, model, qd, dt
        self.dx = ufl.Measure("dx", domain=state.W.mesh, metadata={"quadrature_degree": qd.degree})
        mat = case.material
        w, dx = state.w, self.dx
        v, dw = ufl.TestFunction(state.W), ufl.TrialFunction(state.W)
        u, p, theta, phi, _ = state.split()
        F = state.deformation_gradient()
        self.Jt = Jt = state.volume_ratio()  # None: two-field
        if Jt is None:
            F_vol, psi_vol = F, model.volumetric_mixed(F, p)
        else:
            F_vol, psi_vol = state.modified_deformation_gradient(), model.volumetric_three_field(F, p, Jt)
        terms = model.equilibrium_terms(F_vol, theta, gradient3(ufl.grad(theta)), -gradient3(ufl.grad(phi)))
        Pi = sum(terms.values()) + psi_vol
        R = ufl.derivative(Pi * dx, w, v)
        dF = ufl.derivative(F, w, v)
        self.F_dot = (F - state.previous_deformation_gradient()) / dt  # backward difference
        R_rate = []  # the inertia and the dashpots: what the rate operator scales by s² and s
        if case.numerics["inertia"] and mat["density"] > 0:
            a = state.newmark.acceleration(u, state.u_n, state.v_n, state.a_n, dt)
            R_rate.append(model.c.rho * ufl.inner(a, ufl.split(v)[0]) * dx)
        if mat["eta0"] > 0:
            R_rate.append(ufl.inner(model.kelvin_voigt_stress(F, self.F_dot), dF) * dx)
        if mat["rotational_viscosity"] > 0:
            # lets θ pass folds of the pointwise balance h(θ) = 0 in finite time
            rate = ufl.variable((theta - state.split(state.w_n)[2]) / dt)
            R_rate.append(ufl.diff(model.rotational_potential(rate), rate) * ufl.split(v)[2] * dx)
        for r in R_rate:
            R += r
        self._rate_jacobian_ufl = None
        if R_rate:
            self._rate_jacobian_ufl = ufl.derivative(R_rate[0], w, dw)
            for r in R_rate[1:]:
                self._rate_jacobian_ufl += ufl.derivative(r, w, dw)
        self._rate_jacobian = None
        g = self.branch_arguments()
        J = ufl.derivative(R, w, dw)
        dg = ufl.derivative(g, w, v)
        R += ufl.inner(branches.stress, dg) * dx
        J_branches = ufl.inner(branches.tangent * ufl.derivative(g, w, dw), dg) * dx
        if Jt is not None:  # g(F̃) is nonlinear in w: S also meets the second variation of g
            J_branches += ufl.inner(branches.stress, ufl.derivative(dg, w, dw)) * dx
        J += J_branches
        self._branch_jacobian_ufl, self._jit = J_branches, jit
        self._branch_jacobian = None
        t0 = time.perf_counter()
        self.residual = fem.form(R, jit_options=jit)
        self.jacobian = fem.form(J, jit_options=jit)
        self.g_expr = qd.expression(g, jit)
        self.energy_expr = self._energy_expression(terms, F, jit)
        self.jt_expr = None if Jt is None else qd.expression(Jt, jit)  # J̃ at the points (three-field)
        # det F at the points: from g in two-field; in three-field g holds F̃, whose det is J̃
        self.det_f_expr = None if Jt is None else qd.expression(ufl.det(F), jit)
        self.compile_time = time.perf_counter() - t0

    @property
    def rate_jacobian(self):
        """The tangent of the inertia and dashpot terms alone (None without any), compiled when
        first asked for: at w = w_n and Δt = 1 it is D + M of the rate operator, split by its
        Constants (ρ for M; η0, γ1 for D)."""
        if self._rate_jacobian is None and self._rate_jacobian_ufl is not None:
            t0 = time.perf_counter()
            self._rate_jacobian = fem.form(self._rate_jacobian_ufl, jit_options=self._jit)
            self.compile_time += time.perf_counter() - t0
        return self._rate_jacobian

    @property
    def branch_jacobian(self):
        """The Maxwell branches' part of the tangent alone (Σ_i A_i and, in three-field,
        the branch stress on the second variation of g), compiled when first asked for:
        the rate operator assembles it for each s on top of parts that do not depend on s."""
        if self._branch_jacobian is None:
            t0 = time.perf_counter()
            self._branch_jacobian = fem.form(self._branch_jacobian_ufl, jit_options=self._jit)
            self.compile_time += time.perf_counter() - t0
        return self._branch_jacobian

    def branch_arguments(self, w=None):
        """g = (F11, F12, F21, F22, F33, θ), the arguments of the branch energies: from F
        in two-field, from F̃ in three-field (see the module notes)."""
        F = self.state.modified_deformation_gradient(w) if self.Jt is not None else self.state.deformation_gradient(w)
        theta = self.state.split(w)[2]
        return ufl.as_vector([F[0, 0], F[0, 1], F[1, 0], F[1, 1], F[2, 2], theta])

    def _energy_expression(self, terms, F, jit):
        """Pointwise energy densities (ENERGY_NAMES) and |det J| of the cell map (one kernel)."""
        c, s = self.model.c, self.state
        vals = [terms[k] for k in ENERGY_NAMES[:5]]
        if self.Jt is None:
            vals.append(self.model.volumetric(F))
        else:  # ∫ p (J - J̃) = 0 at a solution: the constraint holds in p's space
            vals.append(0.5 * c.K * (self.Jt - 1.0) ** 2)
        vals.append(0.5 * c.rho * ufl.dot(s.v_n, s.v_n))
        vals.append(2.0 * self.model.kelvin_voigt_potential(F, self.F_dot))
        vals.append(abs(ufl.JacobianDeterminant(s.W.mesh)))
        return self.qd.expression(ufl.as_vector(vals), jit)
