"""Gent strain stiffening (material.gent_Jm): off by default, neo-Hookean at small strain,
locking as Ī1 - 3 → Jm; energy and stress against the closed form at homogeneous states."""

import math

import numpy as np
import pytest
import ufl
from conftest import eval_at_point
from dolfinx import fem

from lce_core.model import energy
from lce_core.params.case import build_case

RNG = np.random.default_rng(7)


@pytest.fixture(scope="module")
def gent(unit_mesh):
    """(F Constant, 1/Jm Constant, callable → (ψ_G, ∂ψ_G/∂F flattened, Ī1 - 3))."""
    Fc = fem.Constant(unit_mesh, np.eye(3))
    inv_Jm = fem.Constant(unit_mesh, 0.0)
    F = ufl.variable(Fc)
    psi = energy.psi_gent_stiffening(F, inv_Jm)
    Fbar = ufl.det(F) ** (-1.0 / 3.0) * F
    x = ufl.tr(Fbar.T * Fbar) - 3.0
    P = ufl.diff(psi, F)
    expr = ufl.as_vector([psi, x] + [P[i, j] for i in range(3) for j in range(3)])
    ev = eval_at_point(unit_mesh, expr)

    def at(F_value, Jm):
        Fc.value[:] = F_value
        inv_Jm.value = 1.0 / Jm if Jm > 0 else 0.0
        v = ev()
        return v[0], v[2:].reshape(3, 3), v[1]

    return at


def _closed_form(F, Jm):
    """ψ_G, ∂ψ_G/∂F = (1/2) x/(Jm - x) ∂Ī1/∂F, x = Ī1 - 3, and the neo-Hookean stress (1/2) ∂Ī1/∂F,
    with Ī1 = J^(-2/3) I1 and ∂Ī1/∂F = 2 J^(-2/3) (F - (I1/3) F^-T)."""
    J = np.linalg.det(F)
    I1 = np.trace(F.T @ F)
    x = J ** (-2.0 / 3.0) * I1 - 3.0
    dI1bar = 2.0 * J ** (-2.0 / 3.0) * (F - I1 / 3.0 * np.linalg.inv(F).T)
    psi = -0.5 * Jm * math.log(1.0 - x / Jm) - 0.5 * x
    return psi, 0.5 * x / (Jm - x) * dI1bar, x, 0.5 * dI1bar


def _plane(F2, F33=1.0):
    F = np.eye(3)
    F[:2, :2] = F2
    F[2, 2] = F33
    return F


def test_off_by_default_and_exactly_zero_when_off(gent):
    case = build_case({"case": "bending"})
    assert case.material["gent_Jm"] == 0.0
    assert case.flat()["material.gent_Jm"] == 0.0  # in the provenance of every output
    for _ in range(5):
        F = _plane(np.eye(2) + 0.8 * RNG.uniform(-1, 1, (2, 2)), 1.0 + 0.3 * RNG.uniform(-1, 1))
        psi, P, x = gent(F, 0.0)
        assert x > 0 and psi == 0.0 and np.all(P == 0.0)
    psi, P, x = gent(_plane(np.diag([4.0, 0.25])), 0.0)  # far past any lock: still 0, finite
    assert x > 10 and psi == 0.0 and np.all(P == 0.0)


@pytest.mark.parametrize("Jm", [2.0, 10.0, 97.0])
def test_energy_and_stress_match_the_closed_form_at_homogeneous_states(gent, Jm):
    states = [
        _plane(np.diag([1.6, 1 / 1.6])),  # plane-strain stretch
        _plane(np.array([[1.0, 0.9], [0.0, 1.0]])),  # simple shear
        _plane(np.array([[1.3, 0.2], [-0.1, 0.8]]), 1.1),
    ]  # general, J ≠ 1
    for F in states:
        psi, P, x = gent(F, Jm)
        psi_cf, P_cf, x_cf, _ = _closed_form(F, Jm)
        assert x == pytest.approx(x_cf, rel=1e-12) and x < Jm
        assert psi == pytest.approx(psi_cf, rel=1e-10)
        assert np.allclose(P, P_cf, rtol=1e-10, atol=1e-12)


def test_small_strains_are_neo_hookean_to_second_order(gent):
    """ψ_G/ψ_NH and |P_G|/|P_NH| are O(ε²) at a strain ε: Ī1 - 3 = O(ε²)."""
    Jm = 5.0
    G = np.array([[0.3, 0.7], [-0.2, -0.4]])
    ratios = []
    for eps in (1e-2, 1e-3):
        F = _plane(np.eye(2) + eps * G)
        psi, P, x = gent(F, Jm)
        _, _, _, P_nh = _closed_form(F, Jm)
        psi_nh = 0.5 * x  # the neo-Hookean part, μ0 = 1
        ratios.append((psi / psi_nh, np.linalg.norm(P) / np.linalg.norm(P_nh)))
        assert psi / psi_nh == pytest.approx(x / (2 * Jm), rel=1e-3)  # leading term x²/(4 Jm)
    (e1, s1), (e2, s2) = ratios
    assert e1 / e2 == pytest.approx(100.0, rel=0.02) and s1 / s2 == pytest.approx(100.0, rel=0.02)
    assert e1 < 1e-4 and s1 < 1e-4


def test_the_energy_and_stress_blow_up_as_the_chains_lock(gent):
    Jm = 3.0

    def stretch_for(x):  # plane-strain stretch λ with λ² + λ⁻² - 2 = x
        return math.sqrt((x + 2 + math.sqrt((x + 2) ** 2 - 4)) / 2)

    values = []
    for delta in (1e-2, 1e-4, 1e-6):
        lam = stretch_for(Jm * (1 - delta))
        psi, P, x = gent(_plane(np.diag([lam, 1 / lam])), Jm)
        assert x == pytest.approx(Jm * (1 - delta), rel=1e-6)
        values.append((psi, np.abs(P).max()))
    (p1, s1), (p2, s2), (p3, s3) = values
    # ψ_G ≈ -(Jm/2) ln δ: grows by (Jm/2) ln 100 per decade pair; the stress like 1/δ
    assert p2 - p1 == pytest.approx(0.5 * Jm * math.log(100.0), rel=0.02)
    assert p3 - p2 == pytest.approx(0.5 * Jm * math.log(100.0), rel=0.02)
    assert s2 / s1 == pytest.approx(100.0, rel=0.05) and s3 / s2 == pytest.approx(100.0, rel=0.05)
    lam = stretch_for(1.01 * Jm)  # past the lock: not finite
    psi, _, _ = gent(_plane(np.diag([lam, 1 / lam])), Jm)
    assert not math.isfinite(psi)


def test_the_solver_constant_is_one_over_Jm_and_zero_when_off(unit_mesh):
    from lce_core.model.constants import MaterialConstants

    off = MaterialConstants(unit_mesh, build_case({"case": "freedericksz"}))
    on = MaterialConstants(unit_mesh, build_case({"case": "freedericksz", "material": {"gent_Jm": 40.0}}))
    assert float(off.gent_inv_Jm.value) == 0.0 and float(on.gent_inv_Jm.value) == pytest.approx(1 / 40)
