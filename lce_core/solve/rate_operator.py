"""The rate operator 𝒦(s) of a committed state, from parts assembled once per state.

    𝒦(s) = K_eq + Σ_i A_i(Δt = 1/s, Fv = Fv_n) + s D + s² M,
    D = γ1 M_θ + η0 K_KV,  M = ρ M_u

(docs/stability.md; `LCESolver.assemble_rate_operator` says what each term is).
Only the branches' part depends on s other than through the factors s and s²,
so a growth-rate bisection, which asks for 𝒦 at ten or so s of one state,
assembles the whole tangent form once (K_eq) and per s only the branches'
part, a cheap form of its own; D and M are assembled when a finite s is first
asked for at a state, from the form of the inertia and dashpot terms alone at
Δt = 1 (those terms are exactly linear in 1/Δt at w = w_n, where Ḟ and θ̇
vanish, and the Newmark mass exactly quadratic).
"""

from __future__ import annotations

import math

from dolfinx.fem import petsc as fem_petsc
from petsc4py import PETSc

SAME = PETSc.Mat.Structure.SAME_NONZERO_PATTERN


class RateOperator:
    """𝒦(s) of a solver's committed state into a matrix of the tangent's pattern."""

    def __init__(self, solver, rate_constants):
        self.solver = solver
        self.rate_constants = rate_constants
        self._key = None
        self._g = None
        self.K_eq = self.D = self.M = self._branches = None

    def _state_key(self):
        """Which state the parts belong to: the time and the iterate and committed state
        (a branch switch moves both at one time; the branches' Fv_n moves with w_n)."""
        st = self.solver.state
        return self.solver.t, hash(st.w.x.array.tobytes()), hash(st.w_n.x.array.tobytes())

    def _new_matrix(self, old):
        return old if old is not None else self.solver.create_tangent_matrix()

    def _without_branches(self, A, dt, constants):
        """The tangent at Δt = dt with the branches' stiffness and stress set to zero."""
        s, v = self.solver, self.solver.viscous
        saved = v.tangent.x.array.copy(), v.stress.x.array.copy(), float(s.dt.value)
        try:
            v.tangent.x.array[:] = 0.0
            v.stress.x.array[:] = 0.0  # three-field: the branch stress meets the second variation of g
            s.dt.value = dt
            s._assemble_jacobian(A, constants)
        finally:
            v.tangent.x.array[:], v.stress.x.array[:] = saved[0], saved[1]
            s.dt.value = saved[2]

    def _refresh(self, finite: bool):
        key = self._state_key()
        if key != self._key:
            s = self.solver
            self.K_eq = self._new_matrix(self.K_eq)
            self._without_branches(self.K_eq, float(s.dt.value), dict.fromkeys(self.rate_constants, 0.0))
            # g of the committed state (after a branch switch w has moved since the last update)
            self._g = s.qd.evaluate(s.forms.g_expr)
            self._key, self._rates_ready = key, False
        if finite and not self._rates_ready:
            s = self.solver
            rho_beta = float(s.constants.rho.value) * s.case.numerics["newmark_beta"]
            self.D = self._rate_part(self.D, {"rho": 0.0})
            self.M = self._rate_part(self.M, {"rho": rho_beta, "eta0": 0.0, "gamma_rot": 0.0})
            self._rates_ready = True

    def _rate_part(self, A, constants):
        """The inertia and dashpot terms' own tangent at Δt = 1 with `constants` set (ρ = 0: D;
        η0 = γ1 = 0: M), no rows for the Dirichlet dofs; None where the case has neither. A form
        of its own, not a difference of two tangents: at s = 1e12 the s² M term would multiply
        the round-off of such a difference into every block."""
        s = self.solver
        form = s.forms.rate_jacobian
        if form is None:
            return None
        A = self._new_matrix(A)
        if not A.assembled:  # the whole pattern first
            s._assemble_jacobian(A, {})
        c = s.constants
        saved = {k: float(getattr(c, k).value) for k in constants}, float(s.dt.value)
        try:
            for k, v in constants.items():
                getattr(c, k).value = v
            s.dt.value = 1.0
            A.zeroEntries()
            fem_petsc.assemble_matrix(A, form, bcs=s.bcs, diag=0.0)
            A.assemble()
        finally:
            for k, v in saved[0].items():
                getattr(c, k).value = v
            s.dt.value = saved[1]
        return A

    def assemble(self, A, s: float):
        """𝒦(s) into A: s = 0 relaxed (K_eq), s = inf instantaneous (branches glassy, no
        dashpots, no inertia), else the full operator. The pointwise state is left as it was."""
        finite = 0.0 < s < math.inf
        self._refresh(finite)
        if not A.assembled:  # fresh from its pattern: one assembly of the form inserts every entry
            self.solver._assemble_jacobian(A, {})
        self.K_eq.copy(A, SAME)
        if s > 0.0:
            A.axpy(1.0, self._branch_part(0.0 if math.isinf(s) else 1.0 / s), SAME)
        if finite and self.D is not None:
            A.axpy(s, self.D, SAME)
            A.axpy(s * s, self.M, SAME)

    def _branch_part(self, dt):
        """Σ_i A_i linearised at Fv_n for a step dt, alone (no rows for the Dirichlet dofs)."""
        solver, v = self.solver, self.solver.viscous
        self._branches = self._new_matrix(self._branches)
        saved_tangent, saved_g = v.tangent.x.array.copy(), v.g
        try:
            v.set_g(self._g)
            v.linearise_committed(dt)
            B = self._branches
            if not B.assembled:  # the whole pattern first, as for A
                solver._assemble_jacobian(B, {})
            B.zeroEntries()
            fem_petsc.assemble_matrix(B, solver.forms.branch_jacobian, bcs=solver.bcs, diag=0.0)
            B.assemble()
        finally:
            v.tangent.x.array[:] = saved_tangent
            v.g = saved_g
        return self._branches

    def destroy(self):
        for m in (self.K_eq, self.D, self.M, self._branches):
            if m is not None:
                m.destroy()
