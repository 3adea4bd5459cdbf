"""Material-point driver: homogeneous response without a finite-element mesh.

Uses the same constitutive code as the FE solver (`MaterialModel` through
`PointKernel`s, with exact tangents; `ViscousBranches` for the Maxwell
branches); dolfinx only carries the kernels on a strip of cells with one
quadrature point each, so N independent material points (for example N
load cases of a calibration) advance together. No field gradients: no Frank
or electric terms. The volumetric energy is K/2 (J-1)², which is the mixed
form with p eliminated.
"""

from __future__ import annotations

import math

import numpy as np
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI

from lce_core.fem.branches import NG, NV, ViscousBranches
from lce_core.fem.jit import form_options, hot_options
from lce_core.fem.quadrature import PointKernel, QuadratureData
from lce_core.model.constants import MaterialConstants
from lce_core.model.kinematics import block_entries, block_matrix, components, viscous_from_components
from lce_core.model.material_model import MaterialModel
from lce_core.params.case import Case

F11, F12, F21, F22, F33, THETA = range(NG)


class MaterialPoint:
    """N homogeneous material points of one case's material."""

    def __init__(self, case: Case, npoints: int = 1, jit_options=None):
        self.case = case
        self.msh = mesh.create_rectangle(
            MPI.COMM_SELF, [np.zeros(2), np.array([float(npoints), 1.0])], [npoints, 1], mesh.CellType.quadrilateral
        )
        self.qd = QuadratureData(self.msh, 1)
        assert self.qd.npoints == npoints
        c = self.c = MaterialConstants(self.msh, case)
        model = MaterialModel(c)
        jit = jit_options or form_options(case.numerics["jit_opt"])
        self.inv_dt = fem.Constant(self.msh, 0.0)

        def equilibrium(x):
            """ψ_eq + ψ_anis + ψ_vol at g = x, its gradient and Hessian in x."""
            xv = ufl.variable(x)
            F = viscous_from_components(xv)
            e = sum(model.equilibrium_terms(F, xv[THETA]).values()) + model.volumetric(F)
            grad = ufl.diff(e, xv)
            hess = ufl.diff(grad, xv)
            return [e, *grad] + [hess[i, j] for i in range(NG) for j in range(NG)]

        def kelvin_voigt(x, F_old):
            """P_kv (eq 53) with Ḟ = (F - F_old)/Δt, and its exact F-derivative."""
            xv = ufl.variable(x)
            F = viscous_from_components(xv)
            P = components(model.kelvin_voigt_stress(F, (F - viscous_from_components(F_old)) * self.inv_dt))
            dP = ufl.diff(P, xv)
            return list(P) + [dP[i, j] for i in range(NV) for j in range(NV)]

        self.eq = PointKernel(self.qd, {"x": (NG,)}, equilibrium, hot_options(jit))
        self.eta0 = float(c.eta0.value)
        # no damper, nothing to compile
        self.kv = PointKernel(self.qd, {"x": (NG,), "F_old": (NV,)}, kelvin_voigt, jit) if self.eta0 > 0 else None
        self.viscous = ViscousBranches(self.qd, c, c.branches)
        self.n = npoints

    def start(self, theta0=None):
        """Back to the reference state (F = I, θ = θ0, virgin branches) at t = 0."""
        th0 = math.radians(self.case.material["theta0"] if theta0 is None else theta0)
        self.c.theta0.value = th0
        self.g = np.tile(np.array([1.0, 0.0, 0.0, 1.0, 1.0, th0]), (self.n, 1))
        self.viscous.reset()
        self._F_old = block_matrix(self.g[:, :NV])

    def step(self, dt, prescribed: dict, free, tol=1e-10, max_it=30, commit=True) -> dict:
        """One backward-Euler step of Δt from the committed state.

        prescribed: component index → values (N,) at the end of the step (F
        entries or θ [rad]); free: indices solved for zero conjugate stress.
        Returns g (N, 6), stress (N, 6) in Pa (the θ entry is ∂ψ/∂θ = -h, in Pa),
        psi_eq, psi_neq [J/m³], dissipation [W/m³]. Without `commit` the step
        can be tried again (the branches stay at the start of the step).
        """
        g = self.g.copy()
        for k, vals in prescribed.items():
            g[:, k] = vals
        vb = self.viscous
        for _ in range(max_it):
            S, A, psi = self._stress(g, self._F_old, dt)
            if not free:
                break
            r = S[:, free]
            if np.max(np.abs(r)) < tol:
                break
            Jf = A[:, free][:, :, free]
            g[:, free] -= np.linalg.solve(Jf, r[..., None])[..., 0]
        else:
            raise RuntimeError(f"material point did not converge (|r| = {np.max(np.abs(r)):.2e})")
        mu0 = self.case.material["mu0"]
        out = {
            "g": g.copy(),
            "stress": S * mu0,
            "psi_eq": psi * mu0,
            "psi_neq": self.qd.read(vb.psi, ()) * mu0,
            "dissipation": self.qd.read(vb.dissipation, ()) * mu0,
        }
        if commit:
            vb.commit()
            self.g = g
            self._F_old = block_matrix(g[:, :NV])
        else:
            vb.rollback()
        return out

    def run(self, times, prescribed: dict, free, tol=1e-10, max_it=30, theta0=None):
        """Integrate the response over `times` [s] (`step` at each; the first time is
        the start: Δt = 0 there).

        prescribed: component index → array (len(times), N) of values. Other
        entries than the prescribed and free ones stay at their reference
        values (F = I, θ = θ0). Returns the outputs of `step` stacked over time.
        """
        times = np.asarray(times, dtype=float)
        self.start(theta0)
        out = {k: [] for k in ("g", "stress", "psi_eq", "psi_neq", "dissipation")}
        for i, t in enumerate(times):
            dt = t - times[i - 1] if i else 0.0
            res = self.step(dt, {k: np.asarray(v)[i] for k, v in prescribed.items()}, list(free), tol, max_it)
            for k in out:
                out[k].append(res[k])
        return {k: np.array(v) for k, v in out.items()}

    def _stress(self, g, F_old, dt):
        """Total conjugate stress S = ∂ψ/∂g (nondimensional) and its tangent."""
        v = self.eq(x=g)
        psi, S, A = v[:, 0], v[:, 1 : 1 + NG].copy(), v[:, 1 + NG :].reshape(-1, NG, NG).copy()
        vb = self.viscous
        vb.set_g(g)
        vb.update(dt)
        vb.assemble_tangent()
        S += self.qd.read(vb.stress, (NG,))
        A += self.qd.read(vb.tangent, (NG, NG))
        if self.eta0 > 0.0 and dt > 0.0:
            self.inv_dt.value = 1.0 / dt
            kv = self.kv(x=g, F_old=block_entries(F_old))
            S[:, :NV] += kv[:, :NV]
            A[:, :NV, :NV] += kv[:, NV:].reshape(-1, NV, NV)
        return S, A, psi

    def uniaxial(self, stretch, strain_rate, theta0=None):
        """Engineering stress [Pa] of homogeneous uniaxial tension (plane stress).

        F11 = λ(t) = 1 + rate·t prescribed, F12 = 0 (grips prevent rotation);
        F21, F22, F33 and θ follow from P21 = P22 = P33 = 0 and h = 0.
        """
        stretch = np.asarray(stretch, float)
        times = (stretch - 1.0) / strain_rate
        res = self.run(times, {F11: np.repeat(stretch[:, None], self.n, 1)}, free=[F21, F22, F33, THETA], theta0=theta0)
        return res["stress"][:, 0, F11], res
