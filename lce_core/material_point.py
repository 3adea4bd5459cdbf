"""Material-point driver: homogeneous response without a finite-element mesh.

Uses the same constitutive code as the FE solver (the energies of
`lce_core.energy` through `PointEnergy` kernels, `ViscousBranches` for the
Maxwell branches); dolfinx only carries the kernels on a strip of cells with
one quadrature point each, so N independent material points (for example N
load cases of a calibration) advance together. No field gradients: no Frank
or electric terms. The volumetric energy is K/2 (J-1)², which is the mixed
form with p eliminated.
"""
from __future__ import annotations

import math

import numpy as np
from dolfinx import mesh
from mpi4py import MPI

from . import energy
from .kinematics import director
from .material import MaterialConstants
from .parameters import Case
from .viscous import NG, NV, PointEnergy, QuadratureData, ViscousBranches, to_matrix, to_vector

F11, F12, F21, F22, F33, THETA = range(NG)


def _kv_stress(F, F_old, dt, eta0):
    """P_kv = η0 J D F^{-T}, D = sym(Ḟ F^{-1}) (eq 53), block entries (N, 5)."""
    if eta0 == 0.0 or dt <= 0.0:
        return np.zeros((F.shape[0], NV))
    Fi = np.linalg.inv(F)
    L = (F - F_old) / dt @ Fi
    D = 0.5 * (L + np.swapaxes(L, 1, 2))
    return to_vector(eta0 * np.linalg.det(F)[:, None, None] * D @ np.swapaxes(Fi, 1, 2))


class MaterialPoint:
    """N homogeneous material points of one case's material."""

    def __init__(self, case: Case, npoints: int = 1, jit_options=None):
        self.case = case
        self.msh = mesh.create_rectangle(MPI.COMM_SELF, [np.zeros(2), np.array([float(npoints), 1.0])],
                                         [npoints, 1], mesh.CellType.quadrilateral)
        self.qd = QuadratureData(self.msh, 1)
        assert self.qd.npoints == npoints
        c = self.c = MaterialConstants(self.msh, case)
        jit = jit_options or {"cffi_extra_compile_args": [case.numerics["jit_opt"]]}

        def psi_eq(F, th):
            n, n0 = director(th), director(c.theta0)
            return (energy.psi_semisoft(F, n, n0, 1.0, c.mua_ratio, c.r, c.a0, c.ap, c.m)
                    + energy.psi_anisotropic(F, n0, c.k1, c.k2) + energy.psi_volumetric(F, c.K))

        self.eq = PointEnergy(self.qd, psi_eq, jit)
        self.viscous = ViscousBranches(self.qd, c, c.branches, jit)
        self.eta0 = float(c.eta0.value)
        self.n = npoints

    def run(self, times, prescribed: dict, free, tol=1e-10, max_it=30, theta0=None):
        """Integrate the response over `times` [s].

        prescribed: component index → array (len(times), N) of values (F entries
        or θ [rad]); free: indices solved for zero conjugate stress. Other
        entries stay at their reference values (F = I, θ = θ0).
        Returns arrays over time: g (nt, N, 6), stress (nt, N, 6) in Pa (the
        θ entry is ∂ψ/∂θ = -h, in Pa), psi_eq, psi_neq [J/m³], dissipation [W/m³].
        """
        times = np.asarray(times, dtype=float)
        free = list(free)
        mu0 = self.case.material["mu0"]
        th0 = math.radians(self.case.material["theta0"] if theta0 is None else theta0)
        self.c.theta0.value = th0
        g = np.tile(np.array([1.0, 0.0, 0.0, 1.0, 1.0, th0]), (self.n, 1))
        self.viscous.reset()
        out = {k: [] for k in ("g", "stress", "psi_eq", "psi_neq", "dissipation")}
        vb = self.viscous
        F_old = to_matrix(g[:, :NV])
        for it_t, t in enumerate(times):
            dt = t - times[it_t - 1] if it_t else 0.0
            for k, vals in prescribed.items():
                g[:, k] = np.asarray(vals)[it_t]
            for it in range(max_it):
                S, A, psi = self._stress(g, F_old, dt)
                if not free:
                    break
                r = S[:, free]
                if np.max(np.abs(r)) < tol:
                    break
                Jf = A[:, free][:, :, free]
                g[:, free] -= np.linalg.solve(Jf, r[..., None])[..., 0]
            else:
                raise RuntimeError(f"material point did not converge at t = {t:.4g} s (|r| = {np.max(np.abs(r)):.2e})")
            vb.commit()
            F_old = to_matrix(g[:, :NV])
            out["g"].append(g.copy())
            out["stress"].append(S * mu0)
            out["psi_eq"].append(psi * mu0)
            out["psi_neq"].append(self.qd.read(vb.psi, ()) * mu0)
            out["dissipation"].append(self.qd.read(vb.dissipation, ()) * mu0)
        return {k: np.array(v) for k, v in out.items()}

    def _stress(self, g, F_old, dt):
        """Total conjugate stress S = ∂ψ/∂g (nondimensional) and its tangent."""
        F, th = to_matrix(g[:, :NV]), g[:, NV]
        psi, P, h, H = self.eq(F, th)
        S = np.concatenate([to_vector(P), h[:, None]], axis=1)
        A = H.copy()
        vb = self.viscous
        vb.set_g(g)
        vb.update(dt)
        vb.assemble_tangent()
        S += self.qd.read(vb.stress, (NG,))
        A += self.qd.read(vb.tangent, (NG, NG))
        if self.eta0 > 0.0 and dt > 0.0:
            S[:, :NV] += _kv_stress(F, F_old, dt, self.eta0)
            eps = 1e-7
            for k in range(NV):
                Fp, Fm = F.copy(), F.copy()
                idx = np.unravel_index([0, 1, 3, 4, 8][k], (3, 3))
                Fp[:, idx[0], idx[1]] += eps
                Fm[:, idx[0], idx[1]] -= eps
                A[:, :NV, k] += (_kv_stress(Fp, F_old, dt, self.eta0) - _kv_stress(Fm, F_old, dt, self.eta0)) / (2 * eps)
        return S, A, psi

    def uniaxial(self, stretch, strain_rate, theta0=None):
        """Engineering stress [Pa] of homogeneous uniaxial tension (plane stress).

        F11 = λ(t) = 1 + rate·t prescribed, F12 = 0 (grips prevent rotation);
        F21, F22, F33 and θ follow from P21 = P22 = P33 = 0 and h = 0.
        """
        stretch = np.asarray(stretch, float)
        times = (stretch - 1.0) / strain_rate
        res = self.run(times, {F11: np.repeat(stretch[:, None], self.n, 1)}, free=[F21, F22, F33, THETA],
                       theta0=theta0)
        return res["stress"][:, 0, F11], res
