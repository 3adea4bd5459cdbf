"""Energy-derived stresses, torques and displacement equal the Appendix C closed forms.

Each fact is checked at several random admissible states (one compiled kernel,
states in Constants) and at the reference state, where everything vanishes.
"""

import math

import closed_forms as cf
import numpy as np
import pytest
import ufl
from conftest import eval_at_point
from dolfinx import fem

from lce_core.model import energy
from lce_core.model.kinematics import director

RNG = np.random.default_rng(12)


class State:
    """Random-state Constants on the unit mesh and the material constants."""

    def __init__(self, msh):
        C = lambda v: fem.Constant(msh, np.asarray(v, dtype=float))  # noqa: E731
        self.F = C(np.eye(3))
        self.Fv = C(np.eye(3))
        self.theta = C(0.3)
        self.grad_theta = C(np.zeros(3))
        self.e_R = C(np.zeros(3))
        self.p = C(0.0)
        self.mat = dict(mua_ratio=C(0.143), r=C(1.7), a0=C(0.075), ap=C(0.02), m=C(0.3))
        self.theta0 = C(0.3)
        self.k1, self.k2, self.KF, self.K = C(0.63), C(0.1), C(0.03), C(1000.0)
        self.eps_perp, self.eps_par, self.mu_i = C(1.0), C(18.5 / 7.0), C(4.2)

    def randomize(self, plane_stress=True):
        F = np.eye(3)
        F[:2, :2] += 0.35 * RNG.uniform(-1, 1, (2, 2))
        F[2, 2] = 1.0 + (0.3 * RNG.uniform(-1, 1) if plane_stress else 0.0)
        Fv = np.eye(3)
        Fv[:2, :2] += 0.2 * RNG.uniform(-1, 1, (2, 2))
        Fv[2, 2] = 1.0 / np.linalg.det(Fv[:2, :2])
        self.F.value[:] = F
        self.Fv.value[:] = Fv
        self.theta.value = RNG.uniform(-math.pi, math.pi)
        self.grad_theta.value[:] = [*RNG.uniform(-2, 2, 2), 0.0]
        self.e_R.value[:] = [*RNG.uniform(-1.5, 1.5, 2), 0.0]
        self.p.value = RNG.uniform(-2, 2)

    def reference(self):
        self.F.value[:] = np.eye(3)
        self.Fv.value[:] = np.eye(3)
        self.theta.value = self.theta0.value
        self.grad_theta.value[:] = 0.0
        self.e_R.value[:] = 0.0
        self.p.value = 0.0


@pytest.fixture(scope="module")
def state_and_kernel(unit_mesh):
    s = State(unit_mesh)
    F, th, gth, eR = (ufl.variable(s.F), ufl.variable(s.theta), ufl.variable(s.grad_theta), ufl.variable(s.e_R))
    n, n0 = director(th), director(s.theta0)
    mat = s.mat
    psi_eq = energy.psi_semisoft(F, n, n0, 1.0, **mat)
    Fe = ufl.variable(F * ufl.inv(s.Fv))
    psi_br_e = energy.psi_semisoft(Fe, n, n0, s.mu_i, **mat)  # ψ_i(Fe)
    psi_br = energy.psi_semisoft(F * ufl.inv(s.Fv), n, n0, s.mu_i, **mat)  # ψ_i(F Fv^-1) as a function of F
    psi_an = energy.psi_anisotropic(F, n0, s.k1, s.k2)
    psi_fr = energy.psi_frank(F, gth, s.KF)
    omega = energy.omega_electric(F, n, eR, s.eps_perp, s.eps_par)
    psi_vol = energy.psi_volumetric_mixed(F, s.p, s.K)
    pairs = {
        "P_EQ (C.11)": (ufl.diff(psi_eq, F), cf.P_semisoft(F, n, n0, 1.0, **mat)),
        "P_NEQ branch (C.6)": (ufl.diff(psi_br, F), cf.P_branch(F, s.Fv, n, n0, s.mu_i, **mat)),
        "Mandel M (C.9)": (Fe.T * ufl.diff(psi_br_e, Fe), cf.mandel_branch(F, s.Fv, n, n0, s.mu_i, **mat)),
        "P_anis (C.15)": (ufl.diff(psi_an, F), cf.P_anisotropic(F, n0, s.k1, s.k2)),
        "P_Frank (C.16)": (ufl.diff(psi_fr, F), cf.P_frank(F, th, gth, s.KF)),
        "P_MW (C.17)": (ufl.diff(omega, F), cf.P_maxwell(F, n, eR, s.eps_perp, s.eps_par)),
        "-pJF^-T (C.11)": (ufl.diff(psi_vol, F), -s.p * ufl.det(F) * ufl.inv(F).T),
        "sigma_Frank (D.5)": (ufl.diff(psi_fr, gth), cf.sigma_frank(F, gth, s.KF)),
        "d_R (B.7)": (-ufl.diff(omega, eR), cf.electric_displacement(F, n, eR, s.eps_perp, s.eps_par)),
        "h (C.21, D.4)": (
            -ufl.diff(psi_eq + psi_br + omega + psi_fr, th),
            cf.torque(
                cf.m_semisoft(F, n, n0, 1.0, **mat)
                + cf.m_semisoft(F * ufl.inv(s.Fv), n, n0, s.mu_i, **mat)
                + cf.m_electric(F, n, eR, s.eps_perp, s.eps_par),
                th,
            ),
        ),
    }
    flat, slices, o = [], {}, 0
    for name, (a, b) in pairs.items():
        a_l = [a[i] for i in np.ndindex(a.ufl_shape)] if a.ufl_shape else [a]
        b_l = [b[i] for i in np.ndindex(b.ufl_shape)] if b.ufl_shape else [b]
        flat += a_l + b_l
        slices[name] = (o, len(a_l))
        o += 2 * len(a_l)
    kernel = eval_at_point(unit_mesh, ufl.as_vector(flat))
    psi_total = psi_eq + psi_br + psi_an + psi_fr + omega
    energy_kernel = eval_at_point(unit_mesh, psi_total)
    return s, kernel, slices, energy_kernel


@pytest.mark.parametrize("trial", range(4))
def test_energy_derivatives_equal_appendix_c_closed_forms(state_and_kernel, trial):
    s, kernel, slices, _ = state_and_kernel
    s.randomize(plane_stress=trial % 2 == 0)
    v = kernel()
    for name, (o, n) in slices.items():
        a, b = v[o : o + n], v[o + n : o + 2 * n]
        scale = max(np.max(np.abs(b)), 1e-3)
        assert np.max(np.abs(a - b)) <= 1e-10 * scale, f"{name}: energy {a} vs closed form {b}"


def test_reference_state_is_stress_and_torque_free(state_and_kernel):
    s, kernel, slices, _ = state_and_kernel
    s.reference()
    v = kernel()
    for name, (o, n) in slices.items():
        assert np.max(np.abs(v[o : o + n])) < 1e-12, f"{name} does not vanish at F = I, n = n0, e_R = 0"


@pytest.mark.parametrize("alpha", [0.4, -1.1, 2.5])
def test_superposed_rotation_of_body_and_director_leaves_energy_unchanged(state_and_kernel, alpha):
    s, _, _, energy_kernel = state_and_kernel
    s.randomize()
    psi = energy_kernel()[0]
    Q = np.eye(3)
    Q[:2, :2] = [[math.cos(alpha), -math.sin(alpha)], [math.sin(alpha), math.cos(alpha)]]
    s.F.value[:] = Q @ s.F.value
    s.theta.value = s.theta.value + alpha
    assert energy_kernel()[0] == pytest.approx(psi, rel=1e-12, abs=1e-14)
    # and the energy is not trivially invariant under rotating the body alone
    s.theta.value = s.theta.value - alpha
    assert abs(energy_kernel()[0] - psi) > 1e-6 * abs(psi)
