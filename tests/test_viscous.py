"""Maxwell branches: backward-Euler update, consistent tangent, relaxation, dissipation."""

import numpy as np
import pytest

from lce_core.calibrate.material_point import MaterialPoint
from lce_core.fem.branches import NG
from lce_core.params.case import build_case


def _case(**material):
    return build_case({"case": "freedericksz", "preset": "published", "material": material})


@pytest.fixture(scope="module")
def point():
    return MaterialPoint(_case(), npoints=3)


def test_condensed_tangent_equals_finite_differences_of_the_updated_stress(point):
    vb = point.viscous
    rng = np.random.default_rng(3)
    g0 = np.tile([1.0, 0.0, 0.0, 1.0, 1.0, 0.1], (3, 1)) + 0.15 * rng.uniform(-1, 1, (3, NG))
    dt = 0.7
    vb.Fv_n = vb.Fv_n + 0.05 * rng.uniform(-1, 1, vb.Fv_n.shape)
    vb.rollback()

    def stress(g):
        vb.rollback()
        vb.set_g(g)
        vb.update(dt)
        return point.qd.read(vb.stress, (NG,)).copy()

    stress(g0)
    vb.assemble_tangent()
    A = point.qd.read(vb.tangent, (NG, NG)).copy()
    eps = 1e-6
    for k in range(NG):
        gp, gm = g0.copy(), g0.copy()
        gp[:, k] += eps
        gm[:, k] -= eps
        fd = (stress(gp) - stress(gm)) / (2 * eps)
        assert np.allclose(A[:, :, k], fd, rtol=1e-6, atol=1e-6 * np.abs(A).max()), f"column {k}"
    vb.reset()


def test_small_shear_relaxes_at_the_backward_euler_rate_of_the_dashpot_law():
    """Neo-Hookean limit (r = 1, no semi-soft terms), held shear γ.

    With ψ = μ/2 (tr C̄ - 3) and Lv = M/η (eq 52), the branch stress obeys
    σ̇ = -(2μ/η) σ at small strain: relaxation time τ/2 for τ = η/μ. Backward
    Euler gives the factor 1/(1 + 2Δt/τ) per step.
    """
    tau, dt, n = 2.0, 0.5, 6
    case = _case(r=1.0, a0=0.0, ap=0.0, mu_a=0.0, k1=0.0, branches=[{"mu": 1.0e6, "tau": tau}])
    mp = MaterialPoint(case, 1)
    gamma = 1e-5
    times = np.arange(n + 1) * dt
    res = mp.run(times, {1: np.full((n + 1, 1), gamma)}, free=[])
    shear_neq = res["stress"][:, 0, 1] - res["stress"][0, 0, 1] * 0  # total P12
    eq_part = 0.7e6 * gamma  # μ0 γ of the equilibrium branch
    neq = shear_neq - eq_part
    assert neq[0] == pytest.approx(1.0e6 * gamma, rel=1e-3)
    ratio = neq[1:] / neq[:-1]
    assert ratio == pytest.approx(np.full(n, 1.0 / (1.0 + 2.0 * dt / tau)), rel=1e-3)


def test_dissipation_is_nonnegative_and_branch_energy_relaxes_at_held_strain():
    case = _case(theta0=30.0)
    mp = MaterialPoint(case, 2)
    t_load = np.linspace(0.0, 2.0, 21)
    t_hold = np.linspace(2.0, 30.0, 41)[1:]
    times = np.concatenate([t_load, t_hold])
    lam = np.concatenate([1.0 + 0.3 * t_load / 2.0, np.full(t_hold.size, 1.3)])
    res = mp.run(times, {0: np.stack([lam, lam[::-1] * 0 + lam], 1)}, free=[2, 3, 5])
    D = res["dissipation"]
    assert np.all(D[1:] >= -1e-9 * np.abs(D).max())
    assert D.max() > 0.0
    psi_neq = res["psi_neq"][t_load.size :, 0]
    assert np.all(np.diff(psi_neq) <= 1e-12 * psi_neq[0])
    assert psi_neq[-1] < 0.5 * psi_neq[0]


def test_det_fv_drift_of_backward_euler_is_first_order_in_the_step():
    """tr M = 0 keeps det Fv = 1 exactly in time; backward Euler (E.7) drifts by O(Δt)."""
    drift = []
    for n in (20, 40, 80):
        mp = MaterialPoint(_case(), 1)
        times = np.linspace(0, 5, n + 1)
        mp.run(times, {0: (1.0 + 0.1 * times)[:, None]}, free=[2, 3, 5])
        drift.append(mp.viscous.max_det_drift())
    rates = np.log2(np.array(drift[:-1]) / np.array(drift[1:]))
    assert np.all((rates > 0.8) & (rates < 1.3)), (drift, rates)


@pytest.mark.parametrize(
    "material",
    [
        dict(theta0=35.0, r=1.8, mu_a=0.2e6, a0=0.3, ap=0.05, m=0.7),
        dict(theta0=-70.0, r=0.4, mu_a=0.0, a0=0.0, ap=0.0, m=0.0),  # r < 1, no semi-soft term
        dict(theta0=165.0, r=5.0, mu_a=1.0e6, a0=0.08, ap=0.2, m=3.0),
    ],
)
def test_compiled_branch_energy_equals_the_ufl_branch_energy_with_its_derivatives(material):
    """branches.c writes ψ̂ of eq 59 in closed form: its value, gradient and Hessian in
    x = (Fe entries, θ) must be those of `MaterialModel.branch_energy` differentiated by UFL
    (41 rows: ten blocks of four lanes and a short one)."""
    import ufl

    from lce_core.fem.quadrature import PointKernel, point_carrier
    from lce_core.model.branch_kernel import BranchKernel
    from lce_core.model.kinematics import viscous_from_components
    from lce_core.model.material_model import MaterialModel

    rows = 41
    rng = np.random.default_rng(11)
    x = np.tile([1.0, 0.0, 0.0, 1.0, 1.0, 0.0], (rows, 1)) + 0.3 * rng.uniform(-1, 1, (rows, NG))
    x[:, 5] = rng.uniform(-2.0, 2.0, rows)  # θ anywhere, also beyond ±π/2
    case = _case(**material)
    qd = point_carrier(rows)
    from lce_core.model.constants import MaterialConstants

    c = MaterialConstants(qd.msh, case)
    model = MaterialModel(c)

    def build(x):
        xv = ufl.variable(x)
        psi = model.branch_energy(viscous_from_components(xv), xv[5])
        grad = ufl.diff(psi, xv)
        hess = ufl.diff(grad, xv)
        return [psi, *grad] + [hess[i, j] for i in range(NG) for j in range(NG)]

    reference = PointKernel(qd, {"x": (NG,)}, build, None)(x=x)
    compiled = BranchKernel(c).energy(x)
    scale = np.abs(reference).max(axis=0) + 1.0
    assert np.max(np.abs(compiled - reference) / scale) < 1e-12
    assert np.abs(reference[:, 7:]).max() > 0.5  # the Hessian is not trivially small
    bad = x.copy()
    bad[:, 4] = -1.0  # det Fe < 0: no energy, NaN in every output
    assert np.all(np.isnan(BranchKernel(c).energy(bad)))


def test_an_inverted_state_fails_the_local_update_at_its_first_evaluation(point):
    """det F < 0 has no branch energy: the compiled update must see non-finite values
    there and stop every row at its first evaluation, reporting the failure."""
    from lce_core.fem.branches import LocalUpdateError

    vb = point.viscous
    try:
        vb.rollback()
        vb.set_g(np.tile([1.0, 0.0, 0.0, 1.0, -0.5, 0.1], (3, 1)))  # F33 < 0
        before = vb.local_evaluations
        with pytest.raises(LocalUpdateError, match=r"did not converge in 15 of 15 .*\|R\| = nan"):
            vb.update(0.01)
        assert vb.local_evaluations - before == 3 * vb.nb
    finally:
        vb.rollback()
        vb.set_g(np.tile([1.0, 0.0, 0.0, 1.0, 1.0, 0.0], (3, 1)))


def _kernel_constants():
    from types import SimpleNamespace

    values = dict(theta0=0.6, mua_ratio=0.3, r=1.8, a0=0.3, ap=0.05, m=0.7)
    return SimpleNamespace(**{k: SimpleNamespace(value=v) for k, v in values.items()})


def test_the_kernel_binding_rejects_arrays_c_cannot_read_in_place():
    """C reads and writes the buffers as they are: a wrong dtype, layout or size must be an
    error naming the argument, never a silent copy or a read past the end."""
    from lce_core.model.branch_kernel import NV, BranchKernel

    kernel = BranchKernel(_kernel_constants())
    nb, npts = 2, 3
    mu, c = np.array([0.5, 1.0]), np.array([0.1, 0.2])
    g = np.tile([1.0, 0.0, 0.0, 1.0, 1.0, 0.1], (npts, 1))
    fv = np.tile([1.0, 0.0, 0.0, 1.0, 1.0], (nb, npts, 1))
    dFv_dg, A = kernel.tangent(mu, c, g, fv, fv)
    assert dFv_dg.shape == (nb, npts, NV, NG) and np.all(np.isfinite(A))
    with pytest.raises(TypeError, match="argument Fv: a C-contiguous"):
        kernel.tangent(mu, c, g, fv, np.asfortranarray(fv))
    with pytest.raises(TypeError, match="argument g: .*dtype float32"):
        kernel.tangent(mu, c, g.astype(np.float32), fv, fv)
    with pytest.raises(ValueError, match="argument Fv_n: 30 values expected, got 24"):
        kernel.tangent(mu, c, g, fv[..., :-1].copy(), fv)
    with pytest.raises(TypeError, match="argument c: a numpy array"):
        kernel.tangent(mu, [0.1, 0.2], g, fv, fv)


def test_a_changed_header_rebuilds_the_library(tmp_path, monkeypatch):
    """The cache key covers the local headers a C file includes, not only the file."""
    from lce_core.model import native

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    (tmp_path / "k.h").write_text("double f(double x);\n")
    (tmp_path / "k.c").write_text('#include "k.h"\ndouble f(double x) { return x; }\n')
    first = native.build(tmp_path / "k.c")
    assert native.build(tmp_path / "k.c") == first
    (tmp_path / "k.h").write_text("double f(double);\n")
    assert native.build(tmp_path / "k.c") != first
