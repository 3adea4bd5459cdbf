"""The operator whose inertia and eigenpairs decide stability: the quasi-static tangent.

One backward-Euler step with the Maxwell branches condensed at the quadrature
points is a stationary point of an incremental functional Π_Δt(u, p, θ, φ);
the Newton tangent is its Hessian plus terms that always stabilise: the
Newmark mass ρ/(βΔt²), the director viscosity γ1/Δt and the Kelvin-Voigt
term η0/Δt. Those grow without bound as Δt → 0 and come from no energy, so
the state is assessed without them (the solver zeroes their Constants while
it assembles this tangent); the branches stay in at the step's actual Δt,
which is how the ramp rate enters the spectrum (relaxed branches at slow
ramps give a softer tangent).

Saddle point. The p block is -M_p/K (three-field: -M_p/K once the cell-local
J̃ is eliminated, see `saddle_negatives`) and the φ block
-∫∇δφ·(J F⁻¹ D_n F⁻ᵀ)∇Δφ, both negative definite, and p and φ do not couple.
By Sylvester's law of inertia on the Schur complement, the full tangent has
n_p + n_φ,free negative eigenvalues plus those of the Hessian reduced on
(u, θ) (p and φ eliminated, i.e. at fixed electrode potentials). So

    unstable count = negatives of LDLᵀ(tangent) - n_p - n_φ,free,

and the reduced Hessian's lowest eigenpairs are those of the pencil
(tangent, B) with B the L² mass on the u and θ dofs and zero on p, φ and
Dirichlet dofs (their eigenvalues are infinite and drop out of a
shift-invert solve).

Symmetry. The equilibrium terms are the Hessian of one functional and are
symmetric, but the condensed branch tangent is not (backward Euler on eq 75
is not an incremental potential), so the assembled tangent is slightly
non-symmetric. Stability in the energy sense asks whether the second
variation δwᵀ A δw can be negative, and that quadratic form sees only the
symmetric part (A + Aᵀ)/2; it is what is factorised and solved, and the
relative size of the skew part is recorded with every assessment.
"""

from __future__ import annotations

import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem import petsc as fem_petsc
from petsc4py import PETSc


def mass_matrix(solver):
    """B = ∫ (δu·Δu + δθ Δθ) dx; zero rows and columns on p, φ and Dirichlet dofs."""
    s = solver
    v, dw = ufl.TestFunction(s.W), ufl.TrialFunction(s.W)
    vs, ws = ufl.split(v), ufl.split(dw)
    m = (ufl.inner(ws[0], vs[0]) + ws[2] * vs[2]) * ufl.dx(domain=s.msh)
    full = fem_petsc.assemble_matrix(fem.form(m, jit_options=s.jit), bcs=s.bcs, diag=0.0)
    full.assemble()
    # The mixed cell tensor gives B the whole tangent's pattern, nearly five times its
    # nonzeros (u-p, u-φ, θ-φ and cross-component entries are stored zeros). Every
    # shift-invert application and every B-inner product multiplies by B, so it is
    # rebuilt from its nonzero entries only.
    indptr, cols, vals = full.getValuesCSR()
    keep = vals != 0.0
    kept_before = np.concatenate([[0], np.cumsum(keep)]).astype(indptr.dtype)
    B = PETSc.Mat().createAIJ(full.getSizes(), csr=(kept_before[indptr], cols[keep], vals[keep]), comm=solver.comm)
    B.assemble()
    full.destroy()
    return B


def saddle_negatives(solver) -> int:
    """n_p + n_φ,free over all ranks: the negatives a stable state's tangent has.

    Three-field: p and J̃ share one discontinuous space, and their block is
    [[0, M], [M, K M + ...]] (M the mass matrix of that space; the dots are
    the J̃-curvature of the elastic energies of F̃, of order μ0 and of either
    sign, and their coupling to u; in plane strain Ω and ψ_Frank do not
    depend on J̃). While K ≫ μ0 (K = 1000 μ0) the J̃ block stays positive
    definite, and eliminating J̃ first (no negatives) leaves the
    two-field structure with the p block -M (K M + ...)⁻¹ M, negative
    definite: each (p, J̃) pair owes exactly one negative, so the count is
    again the p dofs of sub-space 1 plus the free φ dofs, and J̃ owes none.
    """
    s = solver
    nown = s.owned_size()
    constrained = np.zeros(nown, dtype=bool)
    for bc in s.bcs:
        dofs, first_ghost = bc.dof_indices()
        constrained[dofs[:first_ghost]] = True
    count = 0
    for i in (1, 3):  # p, φ
        dofs = s.W.sub(i).collapse()[1]
        dofs = np.asarray(dofs)[np.asarray(dofs) < nown]
        count += int(np.count_nonzero(~constrained[dofs]))
    return s.comm.allreduce(count)


class SymmetricTangent:
    """The symmetric part of an operator assembled on a solver's mixed space, with the
    pencil's mass B and the negatives n_p + n_φ,free the saddle point owes (see the
    module docstring). Subclasses say which operator (`_assemble_into`)."""

    def __init__(self, solver):
        self.solver = solver
        self.A = solver.create_tangent_matrix()
        self.B = mass_matrix(solver)
        self.saddle_negatives = saddle_negatives(solver)
        self._S = self._T = None

    def _assemble_into(self, A):
        raise NotImplementedError

    def assemble(self):
        """(S, asymmetry): S = (A + Aᵀ)/2 of the operator at the solver's state, and
        ‖A - Aᵀ‖_F / ‖A + Aᵀ‖_F."""
        self._assemble_into(self.A)
        # One matrix object for every state, with the (structurally symmetric) pattern
        # of the form: the factorisations reuse their symbolic analysis.
        if self._S is None:
            self._T = self.A.transpose(PETSc.Mat())
            self._S = self.A.copy()
        else:
            self.A.transpose(self._T)
            self.A.copy(self._S, PETSc.Mat.Structure.SAME_NONZERO_PATTERN)
        S, T = self._S, self._T
        S.axpy(1.0, T, PETSc.Mat.Structure.SAME_NONZERO_PATTERN)  # A + Aᵀ
        total = S.norm(PETSc.NormType.FROBENIUS)
        T.axpy(-1.0, self.A, PETSc.Mat.Structure.SAME_NONZERO_PATTERN)  # Aᵀ - A
        asym = T.norm(PETSc.NormType.FROBENIUS) / total if total > 0 else 0.0
        S.scale(0.5)
        S.setOption(PETSc.Mat.Option.SYMMETRIC, True)
        return S, asym

    def destroy(self):
        for obj in (self.A, self.B, self._S, self._T):
            if obj is not None:
                obj.destroy()


class QuasiStaticTangent(SymmetricTangent):
    """The consistent tangent without inertia and viscous regularisation, the branches
    condensed over one step of `dt` from the current (committed) state (None: the last
    step's): the tangent of the next load increment.

    A fixed `dt` (the run's nominal step) makes every assessment of a run, the
    bisection's short sub-steps included, ask the same question; the branches'
    relaxation over Δt is what softens it at slow ramps. It is the rate operator
    𝒦(1/Δt) with the dashpots dropped (`RateTangent`): its count says which modes
    grow faster than one e-fold per nominal step, a step-resolution flag.
    """

    def __init__(self, solver, dt: float | None = None):
        super().__init__(solver)
        self.dt = dt

    def _assemble_into(self, A):
        self.solver.assemble_quasi_static_tangent(A, self.dt)


class RateTangent(SymmetricTangent):
    """The rate operator 𝒦(s) at the committed state (`LCESolver.assemble_rate_operator`);
    `s` [1/s] may be changed between assemblies (inf: the instantaneous operator)."""

    def __init__(self, solver, s: float):
        super().__init__(solver)
        self.s = s

    def _assemble_into(self, A):
        self.solver.assemble_rate_operator(A, self.s)
