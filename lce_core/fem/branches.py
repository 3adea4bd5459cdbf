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
(eq 59) by the chain rule; one compiled kernel (branches.c) serves every branch.

Sign: eq 71 prints -ḡ0 K̄0 inside the bracket, eq 75 and E.5 print +ḡ0 K̄0.
Writing Ḟv = (1/η) M Fv with M = Feᵀ ∂ψ/∂Fe (eqs 44, 52, 70) and P = ∂ψ/∂Fe
from C.6 gives Ḟv = (1/τ) Fv^{-T} Fᵀ [+ḡ0 K̄0 - ...] F^{-T} Cv: eq 75 is right,
eq 71 has a sign slip. Here M is obtained by differentiating ψ, so the sign
cannot slip; the dissipation M:Lv (eq 51) is recorded and is ≥ 0.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np

from lce_core.fem.quadrature import QuadratureData
from lce_core.model import native
from lce_core.model.kinematics import block_det

NG = 6  # g = (F11, F12, F21, F22, F33, θ)
NV = 5  # block entries of F, Fe, Fv: (1,1), (1,2), (2,1), (2,2), (3,3)
IDENTITY_FV = np.array([1.0, 0.0, 0.0, 1.0, 1.0])
LOCAL_TOL, LOCAL_MAX_IT = 1e-12, 40  # per row: max |R| of the backward-Euler problem


class LocalUpdateError(RuntimeError):
    """The pointwise backward-Euler problem of a branch did not converge."""


class BranchKernel:
    """The compiled update and tangent of the Maxwell branches (branches.c).

    Rows are (branch, point) pairs, branch-major: row b·npts + p. The branch
    energy ψ̂(Fe, θ) (eq 59 per unit modulus, `MaterialModel.branch_energy`)
    is written there in closed form with its gradient and Hessian in
    x = (Fe entries, θ); everything else is the chain rule through
    Fe = F Fv^{-1} on the five block entries:

        δFe = δF Fv^{-1}        (δF along g)
        δFe = -Fe δFv Fv^{-1}   (δFv),   δ(Fv^{-1}) = -Fv^{-1} δFv Fv^{-1}
        M̂ = Feᵀ P̂e,  δM̂ = δFeᵀ P̂e + Feᵀ δP̂e,  δP̂e = ∂²ψ̂/∂Fe² : δFe (+ ∂²ψ̂/∂Fe∂θ δθ)

    One C call advances every row by its own Newton iteration and sums the
    branches' stress, energy and dissipation per point: the generated UFL
    kernels it replaces spent ~2 µs per row and iteration in expression
    evaluation, about half of a global Newton iteration on the bilayer meshes.
    """

    CONSTANTS = ("theta0", "mua_ratio", "r", "a0", "ap", "m")  # the order of branches.c's enum

    def __init__(self, consts):
        self.source = consts
        lib = self.lib = native.load(Path(native.__file__).with_name("branches.c"))
        d, i, lg = ctypes.POINTER(ctypes.c_double), ctypes.c_int, ctypes.c_long
        lib.branch_update.argtypes = [lg, i, d, d, d, ctypes.c_double, d, d, d, d, d, ctypes.c_double, i, d, d, d, d]
        lib.branch_update.restype = lg
        lib.branch_tangent.argtypes = [lg, i, d, d, d, d, d, d, d, d]
        lib.branch_tangent.restype = None
        lib.branch_energy.argtypes = [lg, d, d, d]
        lib.branch_energy.restype = None

    def constants(self):
        return np.array([float(getattr(self.source, k).value) for k in self.CONSTANTS])

    def energy(self, x):
        """(ψ̂, ∇ψ̂ (6), ∇²ψ̂ (36)) per row of x = (Fe11, Fe12, Fe21, Fe22, Fe33, θ), (rows, 43)."""
        x = np.ascontiguousarray(x, dtype=np.float64).reshape(-1, NG)
        out = np.empty((x.shape[0], 1 + NG + NG * NG))
        self.lib.branch_energy(x.shape[0], _p(self.constants()), _p(x), _p(out))
        return out


def _p(a):
    return native.pointer(a)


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
        self.stress = qd.function((NG,), "S_neq")
        self.tangent = qd.function((NG, NG), "A_neq")
        self.psi = qd.function((), "psi_neq")
        self.dissipation = qd.function((), "D_neq")
        self.local_iterations = 0  # Σ over updates of the most Newton iterations of any row
        self.local_evaluations = 0  # Σ of the row evaluations
        self.reset()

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
        self.g = np.asarray(values).reshape(self.qd.npoints, NG)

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
        npts = self.qd.npoints
        g = np.ascontiguousarray(self.g, dtype=np.float64)
        # Predictor from the last tangent (in the C loop): the local Newton starts O(|Δg|²) off.
        x = np.array(self.Fv, dtype=np.float64, order="C", copy=True)
        g_last = np.ascontiguousarray(self._g_last, dtype=np.float64)
        dFv_dg = np.ascontiguousarray(self._dFv_dg, dtype=np.float64)
        fvn = np.ascontiguousarray(self.Fv_n, dtype=np.float64)
        mu, c = self._branch_constants(dt)
        S, psi, D, stats = np.empty((npts, NG)), np.empty(npts), np.empty(npts), np.empty(3)
        inv_dt = 1.0 / dt if dt > 0 else 0.0
        failed = self.kernel.lib.branch_update(
            npts, self.nb, _p(self.kernel.constants()), _p(c), _p(mu), inv_dt, _p(g), _p(g_last), _p(dFv_dg),
            _p(fvn), _p(x), LOCAL_TOL, LOCAL_MAX_IT, _p(S), _p(psi), _p(D), _p(stats),
        )  # fmt: skip
        self.local_evaluations += int(stats[0])
        if failed:
            # an invalid Fe (det ≤ 0, NaN) stops a row at its first evaluation
            raise LocalUpdateError(
                f"backward-Euler update of the Maxwell branches did not converge in {failed} of "
                f"{self.nb * npts} (branch, point) rows (|R| = {stats[2]:.2e})"
            )
        self.local_iterations += int(stats[1])
        self.Fv = x
        self._dt = dt
        self._g_last = g.copy()
        self.qd.write(self.stress, S)
        self.qd.write(self.psi, psi)
        self.qd.write(self.dissipation, D)

    def assemble_tangent(self):
        """Σ_i A_i, A_i = ∂S/∂g + ∂S/∂Fv dFv/dg with dFv/dg = -(∂R/∂Fv)^{-1} ∂R/∂g,
        at the state of the last update (g, Fv, Fv_n and Δt of that update).

        A singular ∂R/∂Fv leaves NaN rows: the factorisation of the Jacobian then
        fails and the step is cut, as for any failed linear solve.
        """
        if self.kernel is None:
            return
        npts = self.qd.npoints
        mu, c = self._branch_constants(self._dt)
        fv = np.ascontiguousarray(self.Fv, dtype=np.float64)
        fvn = np.ascontiguousarray(self.Fv_n, dtype=np.float64)
        dFv_dg, A = np.empty((self.nb, npts, NV, NG)), np.empty((npts, NG, NG))
        self.kernel.lib.branch_tangent(
            npts, self.nb, _p(self.kernel.constants()), _p(c), _p(mu), _p(self._g_last), _p(fvn), _p(fv),
            _p(dFv_dg), _p(A),
        )  # fmt: skip
        self._dFv_dg = dFv_dg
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
