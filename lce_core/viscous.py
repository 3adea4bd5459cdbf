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
branches, and Newton keeps its quadratic rate. The one compiled kernel is the
value, gradient and Hessian of the branch energy per unit modulus ψ̂(Fe, θ)
(eq 59); every other quantity follows from it by the chain rule (small 3x3
algebra below, vectorised over points), and one kernel serves every branch.

Sign: eq 71 prints -ḡ0 K̄0 inside the bracket, eq 75 and E.5 print +ḡ0 K̄0.
Writing Ḟv = (1/η) M Fv with M = Feᵀ ∂ψ/∂Fe (eqs 44, 52, 70) and P = ∂ψ/∂Fe
from C.6 gives Ḟv = (1/τ) Fv^{-T} Fᵀ [+ḡ0 K̄0 - ...] F^{-T} Cv: eq 75 is right,
eq 71 has a sign slip. Here M is obtained by differentiating ψ, so the sign
cannot slip; the dissipation M:Lv (eq 51) is recorded and is ≥ 0.
"""

from __future__ import annotations

import numpy as np
import ufl
from dolfinx import fem

from . import smallsolve
from .jit import hot_options
from .kinematics import COMPONENTS, block_det, components, viscous_from_components
from .model import MaterialModel
from .quadrature import QuadratureData, point_carrier

NG = 6  # g = (F11, F12, F21, F22, F33, θ)
NV = 5  # block entries of F, Fe, Fv: (1,1), (1,2), (2,1), (2,2), (3,3)
IDENTITY_FV = np.array([1.0, 0.0, 0.0, 1.0, 1.0])
_ROWS = np.array([i for i, _ in COMPONENTS])
_COLS = np.array([j for _, j in COMPONENTS])
_BASIS = np.zeros((NV, 3, 3))
_BASIS[np.arange(NV), _ROWS, _COLS] = 1.0


class LocalUpdateError(RuntimeError):
    """The pointwise backward-Euler problem of a branch did not converge."""


class BranchKernels:
    """Compiled pointwise kernels of one Maxwell branch (one compile serves all branches).

    Rows are (branch, point) pairs on a carrier (`point_carrier`). Inputs per
    row: Fv, Fv_n (5 block entries), g = (F entries, θ), c = Δt/τ_i and μ_i/μ0.
    The branch energy ψ̂(Fe, θ) (eq 59 per unit modulus) is differentiated
    twice in x = (Fe entries, θ); everything else is the chain rule through
    Fe = F Fv^{-1}, written out below:

        δFe = δF Fv^{-1}        (δF along g)
        δFe = -Fe δFv Fv^{-1}   (δFv),   δ(Fv^{-1}) = -Fv^{-1} δFv Fv^{-1}
        M̂ = Feᵀ P̂e,  δM̂ = δFeᵀ P̂e + Feᵀ δP̂e,  δP̂e = ∂²ψ̂/∂Fe² : δFe (+ ∂²ψ̂/∂Fe∂θ δθ)
    """

    SHARED = ("theta0", "mua_ratio", "r", "a0", "ap", "m")

    def __init__(self, qd: QuadratureData, consts, jit_options):
        self.qd = qd
        # Constants live on the carrier mesh; their values follow `consts` at every update.
        self.source = consts
        self.consts = {k: fem.Constant(qd.msh, float(getattr(consts, k).value)) for k in self.SHARED}
        model = MaterialModel(type("CarrierConstants", (), self.consts))
        f = qd.function
        self.fv, self.fv_n, self.g = f((NV,), "Fv"), f((NV,), "Fv_n"), f((NG,), "g")
        self.c, self.mu = f((), "dt_over_tau"), f((), "mu")
        self.inv_dt = fem.Constant(qd.msh, 0.0)
        blk = viscous_from_components
        Fvm, Fvn, F = blk(self.fv), blk(self.fv_n), blk(self.g)
        Fvi = ufl.inv(Fvm)
        Fe = F * Fvi
        xv = ufl.variable(ufl.as_vector([*components(Fe), self.g[5]]))
        psi = model.branch_energy(blk(xv), xv[5])
        grad = ufl.diff(psi, xv)
        H = ufl.diff(grad, xv)
        Pe = blk(ufl.as_vector([grad[i] for i in range(NV)]))
        M = Fe.T * Pe
        cc, mu = self.c, self.mu
        E = [ufl.as_matrix(b.tolist()) for b in _BASIS]

        def hess_F(dFe):
            d = components(dFe)
            return blk(ufl.as_vector([sum(H[a, b] * d[b] for b in range(NV)) for a in range(NV)]))

        def hess_theta(dFe):
            d = components(dFe)
            return sum(H[NV, b] * d[b] for b in range(NV))

        R = components(Fvm - Fvn - cc * M * Fvm)
        dR_cols = []
        for Ek in E:
            dFe = -Fe * Ek * Fvi
            dM = dFe.T * Pe + Fe.T * hess_F(dFe)
            dR_cols.append(components(Ek - cc * (dM * Fvm + M * Ek)))
        # the local kernel also gives the stress, ψ_i and M:Lv (eq 51) at Fv: its last,
        # converged evaluation is the state's, and no other kernel runs per update
        S = [*(mu * components(Pe * Fvi.T)), mu * grad[NV]]
        Lv = (Fvm - Fvn) * Fvi * self.inv_dt  # discrete L^v (eq 14)
        local = list(R) + [dR_cols[k][i] for i in range(NV) for k in range(NV)]
        local += S + [mu * psi, mu * ufl.inner(M, Lv)]
        # tangent pieces, evaluated only when a Jacobian is assembled
        dSdg_cols, dRdg_cols, dSdv_cols = [], [], []
        for Ek in E:
            dFe = Ek * Fvi
            dPe = hess_F(dFe)
            dSdg_cols.append([*(mu * components(dPe * Fvi.T)), mu * hess_theta(dFe)])
            dRdg_cols.append(components(-cc * (dFe.T * Pe + Fe.T * dPe) * Fvm))
            dFe = -Fe * Ek * Fvi
            dFvi = -Fvi * Ek * Fvi
            dPe = hess_F(dFe)
            dSdv_cols.append([*(mu * components(dPe * Fvi.T + Pe * dFvi.T)), mu * hess_theta(dFe)])
        dPe = blk(ufl.as_vector([H[a, NV] for a in range(NV)]))
        dSdg_cols.append([*(mu * components(dPe * Fvi.T)), mu * H[NV, NV]])
        dRdg_cols.append(components(-cc * (Fe.T * dPe) * Fvm))
        tangent = [dSdg_cols[k][i] for i in range(NG) for k in range(NG)]
        tangent += [dSdv_cols[k][i] for i in range(NG) for k in range(NV)]
        tangent += [dRdg_cols[k][i] for i in range(NV) for k in range(NG)]
        opts = hot_options(jit_options)
        self.local_expr = qd.expression(ufl.as_vector(local), opts)
        self.tangent_expr = qd.expression(ufl.as_vector(tangent), opts)

    def set_inputs(self, Fv_n, g, c, mu, dt):
        for k, const in self.consts.items():
            const.value = getattr(self.source, k).value
        qd = self.qd
        qd.write(self.fv_n, Fv_n)
        qd.write(self.g, g)
        qd.write(self.c, c)
        qd.write(self.mu, mu)
        self.inv_dt.value = 1.0 / dt if dt > 0 else 0.0

    def local(self, Fv):
        """R (B,5) and ∂R/∂Fv (B,5,5) of the backward-Euler step at Fv; S, ψ_i and M:Lv
        of the same evaluation follow from `stress()`."""
        self.qd.write(self.fv, Fv)
        v = self._local = self.qd.evaluate(self.local_expr)
        return v[:, :NV], v[:, NV : NV + NV * NV].reshape(-1, NV, NV)

    def stress(self):
        """S (B,6), ψ_i (B,), M:Lv (B,) of the last `local` evaluation."""
        o = NV + NV * NV
        v = self._local
        return v[:, o : o + NG], v[:, o + NG], v[:, o + NG + 1]

    def tangent(self):
        """∂S/∂g (B,6,6), ∂S/∂Fv (B,6,5), ∂R/∂g (B,5,6) at the inputs last written."""
        v = self.qd.evaluate(self.tangent_expr)
        o = 0
        dSdg = v[:, o : o + NG * NG].reshape(-1, NG, NG)
        o += NG * NG
        dSdv = v[:, o : o + NG * NV].reshape(-1, NG, NV)
        o += NG * NV
        dRdg = v[:, o : o + NV * NG].reshape(-1, NV, NG)
        return dSdg, dSdv, dRdg


class ViscousBranches:
    """All Maxwell branches of the generalized Maxwell model at the quadrature points.

    `set_g` takes (F11, F12, F21, F22, F33, θ) at the points (from u, θ in the FE
    solver, directly in the material-point driver). `update(dt)` advances every
    branch to that state and fills `stress` (Σ S_i), ψ and D; `assemble_tangent`
    fills `tangent` (Σ A_i). All branches are processed together: arrays are
    (branch × point) stacked, B = n_branches · n_points rows.
    """

    def __init__(self, qd: QuadratureData, consts, branches, jit_options):
        self.qd = qd
        self.branches = list(branches)  # (μ_i/μ0, τ_i [s])
        self.nb = len(self.branches)
        # no branches (a purely elastic solid): nothing to compile or update
        self.kernels = BranchKernels(point_carrier(self.nb * qd.npoints), consts, jit_options) if self.nb else None
        if self.nb:
            smallsolve.load()
        self.stress = qd.function((NG,), "S_neq")
        self.tangent = qd.function((NG, NG), "A_neq")
        self.psi = qd.function((), "psi_neq")
        self.dissipation = qd.function((), "D_neq")
        self.local_iterations = 0
        self.reset()

    def reset(self):
        """Back to the virgin state Fv(i) = I."""
        npts = self.qd.npoints
        self.g = np.tile(np.array([1.0, 0.0, 0.0, 1.0, 1.0, 0.0]), (npts, 1))
        self.Fv = np.tile(IDENTITY_FV, (self.nb, npts, 1))
        self.Fv_n = self.Fv.copy()
        self._dFv_dg = np.zeros((self.nb, npts, NV, NG))
        self._g_last = self.g.copy()
        self._state = None
        self._inputs_current = False

    def set_g(self, values):
        self.g = np.asarray(values).reshape(self.qd.npoints, NG)

    def _branch_constants(self, dt):
        npts = self.qd.npoints
        mu = np.repeat([m for m, _ in self.branches], npts)
        c = np.repeat([dt / t for _, t in self.branches], npts)
        return mu, c

    def _solve_local(self, x0, tol=1e-12, max_it=40):
        x = x0
        for it in range(max_it):
            R, dR = self.kernels.local(x)
            err = float(np.max(np.abs(R))) if R.size else 0.0
            if err < tol:
                self.local_iterations += it
                return x, dR
            if not np.isfinite(err):  # an invalid Fe (det ≤ 0) or a singular ∂R/∂Fv
                break
            with np.errstate(all="ignore"):
                x = x - smallsolve.solve(dR, R)
        raise LocalUpdateError(f"backward-Euler update of the Maxwell branches did not converge (|R| = {err:.2e})")

    def _sum_branches(self, a):
        return a.reshape(self.nb, self.qd.npoints, *a.shape[1:]).sum(axis=0)

    def update(self, dt):
        """Advance all branches to the current g over Δt; fill stress, ψ and D.

        The tangent pieces are evaluated and condensed only when asked for
        (`assemble_tangent`), so the last, converged Newton iteration pays for
        neither.
        """
        if self.kernels is None:
            self._g_last = self.g.copy()
            return
        self._write_inputs(dt)
        # Predictor from the last tangent: the local Newton starts O(|Δg|²) off.
        dg = self.g - self._g_last
        x0 = (self.Fv + np.einsum("bnag,ng->bna", self._dFv_dg, dg)).reshape(-1, NV)
        x, dR = self._solve_local(x0)
        self.Fv = x.reshape(self.nb, -1, NV)
        S, psi, diss = self.kernels.stress()
        self._state = (dR, dt)
        self._inputs_current = True
        self._g_last = self.g.copy()
        self.qd.write(self.stress, self._sum_branches(S))
        self.qd.write(self.psi, self._sum_branches(psi))
        self.qd.write(self.dissipation, self._sum_branches(diss))

    def _write_inputs(self, dt):
        mu, c = self._branch_constants(dt)
        self.kernels.set_inputs(self.Fv_n.reshape(-1, NV), np.tile(self.g, (self.nb, 1)), c, mu, dt)

    def assemble_tangent(self):
        """Σ_i A_i, A_i = ∂S/∂g + ∂S/∂Fv dFv/dg with dFv/dg = -(∂R/∂Fv)^{-1} ∂R/∂g,
        at the state of the last update (its kernel inputs are rewritten if a
        restore has replaced them)."""
        if self.kernels is None:
            return
        dR, dt = self._state
        if not self._inputs_current:
            self._write_inputs(dt)
            self.kernels.qd.write(self.kernels.fv, self.Fv.reshape(-1, NV))
            self._inputs_current = True
        dSdg, dSdv, dRdg = self.kernels.tangent()
        # a singular ∂R/∂Fv leaves NaN rows: the factorisation of the Jacobian then
        # fails and the step is cut, as for any failed linear solve
        dFv_dg = -smallsolve.solve(dR, dRdg)
        self._dFv_dg = dFv_dg.reshape(self.nb, -1, NV, NG)
        self.qd.write(self.tangent, self._sum_branches(dSdg + dSdv @ dFv_dg))

    def commit(self):
        """Accept the step: Fv_n ← Fv."""
        self.Fv_n = np.array(self.Fv, copy=True)

    def rollback(self):
        """Reject the step: Fv ← Fv_n (the predictor restarts from the last accepted state)."""
        self.Fv = np.array(self.Fv_n, copy=True)
        self._dFv_dg = np.zeros_like(self._dFv_dg)
        self._inputs_current = False

    def save_state(self) -> dict:
        """Copies of the branch state and of the point data the forms read."""
        funcs = {k: getattr(self, k).x.array.copy() for k in ("stress", "tangent", "psi", "dissipation")}
        arrays = {k: np.array(getattr(self, k), copy=True) for k in ("Fv", "Fv_n", "_dFv_dg", "_g_last", "g")}
        return {"functions": funcs, "arrays": arrays, "local": self._state}

    def restore_state(self, state: dict):
        for k, v in state["functions"].items():
            getattr(self, k).x.array[:] = v
        for k, v in state["arrays"].items():
            setattr(self, k, np.array(v, copy=True))
        self._state = state["local"]  # replaced, never modified in place, by `update`
        self._inputs_current = False  # the kernel inputs are another state's

    def max_det_drift(self):
        """max |det Fv - 1| over branches and points (isochoric flow check)."""
        f = np.asarray(self.Fv_n).reshape(-1, NV)
        return float(np.max(np.abs(block_det(f) - 1.0))) if f.size else 0.0
