"""Maxwell branches: viscous distortions Fv(i) at quadrature points (eqs 59, 70-75).

Scheme. Fv(i) lives at the quadrature points of the mechanical integrals. In
every global Newton iteration each branch is advanced by the backward-Euler
step of eq 75 (E.6-E.7), solved as a small Newton problem per point

    R(Fv) = Fv - Fv_n - Δt/τ_i · M̂(Fe, θ) Fv = 0,   Fe = F Fv^{-1},
    M̂ = Feᵀ ∂ψ̂/∂Fe   (Mandel stress C.9 per unit modulus, eq 44),

and the branch enters the global problem through its stress S_i = ∂ψ_i/∂g and
the consistent (condensed) tangent

    A_i = ∂S_i/∂g - ∂S_i/∂Fv (∂R/∂Fv)^{-1} ∂R/∂g,   g = (F11, F12, F21, F22, F33, θ).

So the global system has only (u, p, θ, φ) unknowns whatever the number of
branches, and Newton keeps its quadratic rate. Everything follows from the
value, gradient and Hessian of the branch energy per unit modulus ψ̂(Fe, θ)
(eq 59) by the chain rule; one compiled kernel serves every branch
(`lce_core.model.branch_kernel`: branches.c and its binding). This module keeps
the branch state at the quadrature points and hands it to that kernel.

The cross-linking director of a director imperfection, n0 = n(θ0 + δθ0(x)),
reaches the kernel as g does: δθ0 evaluated at the same quadrature points
(once, it does not change), so every branch sees the n0 of the equilibrium
branch at each point and the reference state stays stress-free.

Sign: eq 71 prints -ḡ0 K̄0 inside the bracket, eq 75 and E.5 print +ḡ0 K̄0.
Writing Ḟv = (1/η) M Fv with M = Feᵀ ∂ψ/∂Fe (eqs 44, 52, 70) and P = ∂ψ/∂Fe
from C.6 gives Ḟv = (1/τ) Fv^{-T} Fᵀ [+ḡ0 K̄0 - ...] F^{-T} Cv: eq 75 is right,
eq 71 has a sign slip. Here M is obtained by differentiating ψ, so the sign
cannot slip; the dissipation M:Lv (eq 51) is recorded and is ≥ 0.
"""

from __future__ import annotations

import numpy as np

from lce_core.fem.quadrature import QuadratureData
from lce_core.model.branch_kernel import NG, NV, BranchKernel
from lce_core.model.kinematics import block_det

IDENTITY_FV = np.array([1.0, 0.0, 0.0, 1.0, 1.0])

# NG, NV and the kernel belong to the model layer; the callers of the branch state find them here too
__all__ = ["IDENTITY_FV", "NG", "NV", "BranchKernel", "LocalUpdateError", "ViscousBranches"]


class LocalUpdateError(RuntimeError):
    """The pointwise backward-Euler problem of a branch did not converge."""


class ViscousBranches:
    """All Maxwell branches of the generalized Maxwell model at the quadrature points.

    `set_g` takes (F11, F12, F21, F22, F33, θ) at the points (from u, θ in the FE
    solver, directly in the material-point driver). `update(dt)` advances every
    branch to that state and fills `stress` (Σ S_i), ψ and D; `assemble_tangent`
    fills `tangent` (Σ A_i). All branches are processed together: arrays are
    (branch × point) stacked, B = n_branches · n_points rows.
    """

    def __init__(self, qd: QuadratureData, consts, branches):
        self.qd = qd
        self.branches = list(branches)  # (μ_i/μ0, τ_i [s])
        self.nb = len(self.branches)
        # no branches (a purely elastic solid): nothing to build or update
        self.kernel = BranchKernel(consts) if self.nb else None
        self.texture = self._texture_at_points(qd, getattr(consts, "texture", None)) if self.nb else None
        self.stress = qd.function((NG,), "S_neq")
        self.tangent = qd.function((NG, NG), "A_neq")
        self.psi = qd.function((), "psi_neq")
        self.dissipation = qd.function((), "D_neq")
        self.local_iterations = 0  # Σ over updates of the most Newton iterations of any row
        self.local_evaluations = 0  # Σ of the row evaluations
        self.reset()

    @staticmethod
    def _texture_at_points(qd, texture):
        """δθ0 (a Function) at the owned quadrature points, C-contiguous for the kernel; None without one."""
        if texture is None:
            return None
        return np.ascontiguousarray(qd.evaluate(qd.expression(texture, None)).reshape(qd.npoints), dtype=np.float64)

    def reset(self):
        """Back to the virgin state Fv(i) = I."""
        npts = self.qd.npoints
        self.g = np.tile(np.array([1.0, 0.0, 0.0, 1.0, 1.0, 0.0]), (npts, 1))
        self.Fv = np.tile(IDENTITY_FV, (self.nb, npts, 1))
        self.Fv_n = self.Fv.copy()
        self._dFv_dg = np.zeros((self.nb, npts, NV, NG))
        self._g_last = self.g.copy()
        self._dt = None

    def set_g(self, values):
        # the kernel reads g in place: C order and float64 (no copy when it already is)
        self.g = np.ascontiguousarray(np.asarray(values, dtype=np.float64).reshape(self.qd.npoints, NG))

    def _branch_constants(self, dt):
        mu = np.array([m for m, _ in self.branches], dtype=np.float64)
        c = np.array([dt / t for _, t in self.branches], dtype=np.float64)
        return mu, c

    def update(self, dt):
        """Advance all branches to the current g over Δt; fill stress, ψ and D.

        The tangent is condensed only when asked for (`assemble_tangent`), so
        the last, converged Newton iteration does not pay for it.
        """
        if self.kernel is None:
            self._g_last = self.g.copy()
            return
        g = self.g
        mu, c = self._branch_constants(dt)
        inv_dt = 1.0 / dt if dt > 0 else 0.0
        # Predictor from the last tangent (in the C loop): the local Newton starts O(|Δg|²) off.
        r = self.kernel.update(mu, c, inv_dt, g, self._g_last, self._dFv_dg, self.Fv_n, self.Fv, dtheta0=self.texture)
        self.local_evaluations += r.evaluations
        if r.failed:
            # an invalid Fe (det ≤ 0, NaN) stops a row at its first evaluation
            raise LocalUpdateError(
                f"backward-Euler update of the Maxwell branches did not converge in {r.failed} of "
                f"{self.nb * self.qd.npoints} (branch, point) rows (|R| = {r.residual:.2e})"
            )
        self.local_iterations += r.iterations
        self.Fv = r.Fv
        self._dt = dt
        self._g_last = g.copy()
        self.qd.write(self.stress, r.S)
        self.qd.write(self.psi, r.psi)
        self.qd.write(self.dissipation, r.D)

    def assemble_tangent(self):
        """Σ_i A_i, A_i = ∂S/∂g + ∂S/∂Fv dFv/dg with dFv/dg = -(∂R/∂Fv)^{-1} ∂R/∂g,
        at the state of the last update (g, Fv, Fv_n and Δt of that update).

        A singular ∂R/∂Fv leaves NaN rows: the factorisation of the Jacobian then
        fails and the step is cut, as for any failed linear solve.
        """
        if self.kernel is None:
            return
        mu, c = self._branch_constants(self._dt)
        dFv_dg, A = self.kernel.tangent(mu, c, self._g_last, self.Fv_n, self.Fv, dtheta0=self.texture)
        self._dFv_dg = dFv_dg
        self.qd.write(self.tangent, A)

    def linearise_committed(self, dt):
        """Σ_i A_i into `tangent` at the committed state (Fv = Fv_n, the current g) for a
        step of length Δt, without advancing the branches.

        This is the branches' answer to a perturbation growing like e^{st} with
        s = 1/Δt: the flow rule Ḟv = M̂ Fv/τ linearised about Fv_n gives s δFv =
        δ(M̂ Fv)/τ, which is the backward-Euler residual R = Fv - Fv_n - Δt M̂ Fv/τ
        linearised at Fv = Fv_n. Δt = 0 is the glassy response (no flow). The
        branch state (Fv, the predictor) is left as it was.
        """
        if self.kernel is None:
            return
        mu, c = self._branch_constants(dt)
        _, A = self.kernel.tangent(mu, c, self.g, self.Fv_n, self.Fv_n, dtheta0=self.texture)
        self.qd.write(self.tangent, A)

    def commit(self):
        """Accept the step: Fv_n ← Fv."""
        self.Fv_n = np.array(self.Fv, copy=True)

    def rollback(self):
        """Reject the step: Fv ← Fv_n (the predictor restarts from the last accepted state)."""
        self.Fv = np.array(self.Fv_n, copy=True)
        self._dFv_dg = np.zeros_like(self._dFv_dg)

    def save_state(self) -> dict:
        """Copies of the branch state and of the point data the forms read."""
        funcs = {k: getattr(self, k).x.array.copy() for k in ("stress", "tangent", "psi", "dissipation")}
        arrays = {k: np.array(getattr(self, k), copy=True) for k in ("Fv", "Fv_n", "_dFv_dg", "_g_last", "g")}
        return {"functions": funcs, "arrays": arrays, "dt": self._dt}

    def restore_state(self, state: dict):
        for k, v in state["functions"].items():
            getattr(self, k).x.array[:] = v
        for k, v in state["arrays"].items():
            setattr(self, k, np.array(v, copy=True))
        self._dt = state["dt"]

    def max_det_drift(self):
        """max |det Fv - 1| over branches and points (isochoric flow check)."""
        f = np.asarray(self.Fv_n).reshape(-1, NV)
        return float(np.max(np.abs(block_det(f) - 1.0))) if f.size else 0.0
