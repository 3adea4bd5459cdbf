"""Maxwell branches: viscous distortions Fv(i) at quadrature points (eqs 59, 70-75).

Scheme. Fv(i) lives at the quadrature points of the mechanical integrals. In
every global Newton iteration each branch is advanced by the backward-Euler
step of eq 75 (E.6-E.7), solved as a small local Newton problem per point

    R(Fv) = Fv - Fv_n - Δt/τ_i · M̂(Fe) Fv = 0,   Fe = F Fv^{-1},
    M̂ = Feᵀ ∂ψ̂/∂Fe   (Mandel stress C.9 per unit modulus, eq 44),

and the branch enters the global problem through its stress S_i = ∂ψ_i/∂g and
the consistent (condensed) tangent

    A_i = ∂S_i/∂g - ∂S_i/∂Fv (∂R/∂Fv)^{-1} ∂R/∂g,   g = (F11, F12, F21, F22, F33, θ).

So the global system has only (u, p, θ, φ) unknowns whatever the number of
branches, Newton keeps its quadratic rate, and one compiled kernel serves
every branch (branch data is copied into work functions).

Sign: eq 71 prints -ḡ0 K̄0 inside the bracket, eq 75 and E.5 print +ḡ0 K̄0.
Writing Ḟv = (1/η) M Fv with M = Feᵀ ∂ψ/∂Fe (eqs 44, 52, 70) and P = ∂ψ/∂Fe
from C.6 gives Ḟv = (1/τ) Fv^{-T} Fᵀ [+ḡ0 K̄0 - ...] F^{-T} Cv: eq 75 is right,
eq 71 has a sign slip. Here M is obtained by differentiating ψ, so the sign
cannot slip, and the dissipation M:Lv = τ ‖Lv‖² μ ≥ 0 (eq 54) is recorded.
"""
from __future__ import annotations

import basix.ufl
import numpy as np
import ufl
from dolfinx import fem

from .energy import psi_semisoft
from .kinematics import components, director, from_components, viscous_from_components

NG = 6   # g = (F11, F12, F21, F22, F33, θ)
NV = 5   # Fv = (a, b, c, d, e): in-plane block and the (3,3) entry
IDENTITY_FV = np.array([1.0, 0.0, 0.0, 1.0, 1.0])


class LocalUpdateError(RuntimeError):
    """The pointwise backward-Euler problem of a branch did not converge."""


def quadrature_space(msh, degree, shape):
    el = basix.ufl.quadrature_element(msh.basix_cell(), value_shape=shape, degree=degree)
    return fem.functionspace(msh, el)


class QuadratureData:
    """Quadrature spaces and the owned-cell → point index map of one mesh."""

    def __init__(self, msh, degree):
        self.msh = msh
        self.degree = degree
        self.spaces = {}
        tdim = msh.topology.dim
        self.cells = np.arange(msh.topology.index_map(tdim).size_local, dtype=np.int32)
        V = self.space(())
        self.points = V.element.interpolation_points
        self.index = V.dofmap.list[self.cells].ravel()   # point index per (cell, qp)
        self.npoints = self.index.size

    def space(self, shape):
        shape = tuple(shape)
        if shape not in self.spaces:
            self.spaces[shape] = quadrature_space(self.msh, self.degree, shape)
        return self.spaces[shape]

    def function(self, shape, name=None):
        return fem.Function(self.space(shape), name=name)

    def read(self, f, shape):
        """Owned point values of a quadrature Function as (npoints, *shape)."""
        bs = int(np.prod(shape)) if shape else 1
        return f.x.array.reshape(-1, bs)[self.index].reshape((-1, *shape))

    def write(self, f, values):
        bs = f.function_space.dofmap.index_map_bs
        f.x.array.reshape(-1, bs)[self.index] = np.asarray(values).reshape(self.npoints, bs)

    def expression(self, e, jit_options):
        return fem.Expression(e, self.points, jit_options=jit_options)

    def evaluate(self, expr):
        """Values of an Expression at the owned points as (npoints, *value_shape)."""
        vals = expr.eval(self.msh, self.cells)
        return vals.reshape((self.npoints, *expr.value_shape))


class ViscousBranches:
    """All Maxwell branches of the generalized Maxwell model at the quadrature points.

    `g` is the Function holding (F11, F12, F21, F22, F33, θ) at the points; the
    caller fills it (from u, θ in the FE solver; directly in the material-point
    driver). `update(dt)` advances every branch to the trial state and fills
    `stress` (Σ S_i) and `tangent` (Σ A_i) for the global problem.
    """

    def __init__(self, qd: QuadratureData, consts, branches, jit_options):
        self.qd = qd
        self.branches = list(branches)             # (mu/mu0, tau[s]) nondimensional moduli
        self.g = qd.function((NG,), "g")
        self.stress = qd.function((NG,), "S_neq")
        self.tangent = qd.function((NG, NG), "A_neq")
        self.psi = qd.function((), "psi_neq")
        self.dissipation = qd.function((), "D_neq")
        npts = qd.npoints
        self.Fv = [np.tile(IDENTITY_FV, (npts, 1)) for _ in self.branches]
        self.Fv_n = [f.copy() for f in self.Fv]
        self._fv = qd.function((NV,), "Fv_work")
        self._fv_n = qd.function((NV,), "Fv_n_work")
        self._mu = fem.Constant(qd.msh, 1.0)
        self._dt_tau = fem.Constant(qd.msh, 0.0)
        self._inv_dt = fem.Constant(qd.msh, 0.0)
        self._compile(consts, jit_options)
        self.local_iterations = 0

    def _compile(self, c, jit_options):
        fvv = ufl.variable(self._fv)
        gv = ufl.variable(self.g)
        Fv = viscous_from_components(fvv)
        Fv_n = viscous_from_components(self._fv_n)
        F = from_components(gv)
        n, n0 = director(gv[5]), director(c.theta0)
        Fe = ufl.variable(F * ufl.inv(Fv))
        psi_hat = psi_semisoft(Fe, n, n0, 1.0, c.mua_ratio, c.r, c.a0, c.ap, c.m)
        M = Fe.T * ufl.diff(psi_hat, Fe)                      # Mandel stress / μ_i (C.9)
        R = components(Fv - Fv_n - self._dt_tau * M * Fv)     # backward Euler (E.7)
        dR = ufl.diff(R, fvv)
        self._local = self.qd.expression(ufl.as_vector([*R] + [dR[i, j] for i in range(NV) for j in range(NV)]), jit_options)
        psi = self._mu * psi_hat
        S = ufl.diff(psi, gv)
        dSdg, dSdv, dRdg = ufl.diff(S, gv), ufl.diff(S, fvv), ufl.diff(R, gv)
        Lv = (Fv - Fv_n) * ufl.inv(Fv) * self._inv_dt          # discrete L^v(i) (eq 14)
        diss = self._mu * ufl.inner(M, Lv)                     # M : Lv (eq 51)
        flat = [psi, *S]
        flat += [dSdg[i, j] for i in range(NG) for j in range(NG)]
        flat += [dSdv[i, j] for i in range(NG) for j in range(NV)]
        flat += [dRdg[i, j] for i in range(NV) for j in range(NG)]
        flat += [diss]
        self._tangent = self.qd.expression(ufl.as_vector(flat), jit_options)

    def set_g(self, values):
        self.qd.write(self.g, values)

    def _solve_local(self, k, dt, tol=1e-12, max_it=40):
        mu, tau = self.branches[k]
        self._dt_tau.value = dt / tau
        self.qd.write(self._fv_n, self.Fv_n[k])
        x = self.Fv[k].copy()
        for it in range(max_it):
            self.qd.write(self._fv, x)
            vals = self.qd.evaluate(self._local)
            R, dR = vals[:, :NV], vals[:, NV:].reshape(-1, NV, NV)
            err = np.max(np.abs(R)) if R.size else 0.0
            if err < tol:
                self.local_iterations += it
                return x, dR
            x = x - np.linalg.solve(dR, R[..., None])[..., 0]
        raise LocalUpdateError(f"branch {k}: backward-Euler update did not converge (|R| = {err:.2e})")

    def update(self, dt):
        """Advance all branches to the current g over Δt; fill stress, tangent, ψ, D."""
        npts = self.qd.npoints
        S = np.zeros((npts, NG))
        A = np.zeros((npts, NG, NG))
        psi = np.zeros(npts)
        diss = np.zeros(npts)
        self._inv_dt.value = 1.0 / dt if dt > 0 else 0.0
        for k, (mu, tau) in enumerate(self.branches):
            if dt > 0:
                x, dR = self._solve_local(k, dt)
            else:       # instantaneous response: Fv frozen
                x, dR = self.Fv_n[k].copy(), None
            self.Fv[k] = x
            self._mu.value = mu
            self.qd.write(self._fv, x)
            self.qd.write(self._fv_n, self.Fv_n[k])
            vals = self.qd.evaluate(self._tangent)
            o = 0
            psi += vals[:, o]; o += 1
            S += vals[:, o:o + NG]; o += NG
            dSdg = vals[:, o:o + NG * NG].reshape(-1, NG, NG); o += NG * NG
            dSdv = vals[:, o:o + NG * NV].reshape(-1, NG, NV); o += NG * NV
            dRdg = vals[:, o:o + NV * NG].reshape(-1, NV, NG); o += NV * NG
            diss += vals[:, o]
            if dR is None:
                A += dSdg
            else:
                A += dSdg - dSdv @ np.linalg.solve(dR, dRdg)
        self.qd.write(self.stress, S)
        self.qd.write(self.tangent, A)
        self.qd.write(self.psi, psi)
        self.qd.write(self.dissipation, diss)

    def commit(self):
        """Accept the step: Fv_n ← Fv."""
        self.Fv_n = [f.copy() for f in self.Fv]

    def rollback(self):
        """Reject the step: Fv ← Fv_n."""
        self.Fv = [f.copy() for f in self.Fv_n]

    def max_det_drift(self):
        """max |det Fv - 1| over branches and points (isochoric flow check)."""
        out = 0.0
        for f in self.Fv_n:
            det = (f[:, 0] * f[:, 3] - f[:, 1] * f[:, 2]) * f[:, 4]
            out = max(out, float(np.max(np.abs(det - 1.0))) if det.size else 0.0)
        return out
