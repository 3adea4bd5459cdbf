"""Three-field (u, p, J̃) formulation: same homogeneous response, J̃ = J cell by cell."""

import numpy as np
import pytest
import ufl
from dolfinx import fem
from dolfinx import mesh as dmesh
from dolfinx.fem import petsc as fem_petsc
from petsc4py import PETSc
from test_solver import HomogeneousPatch, _patch_case

from lce_core.cases import SETUPS
from lce_core.cases.base import Fix, Profile, everywhere
from lce_core.model.kinematics import gradient3, modified_deformation_gradient
from lce_core.params.case import build_case
from lce_core.solve.solver import LCESolver

E_R = 0.6  # uniform nominal field of the charged patch, units of sqrt(μ0/ε_a)


class ChargedPatch(HomogeneousPatch):
    """The homogeneous patch with φ = -s E_R y on the boundary as well: a uniform field,
    so the electric enthalpy and its torque enter the comparison."""

    def fixes(self):
        fixes = super().fixes()
        fixes[1] = Fix("phi", everywhere, Profile(lambda x: -E_R * x[1], self.ramp))  # instead of φ = 0
        return fixes


@pytest.fixture(scope="module", autouse=True)
def patch_setups():
    """The test setups as case types while this module runs (a case looks its type up)."""
    names = {"patch": HomogeneousPatch, "charged-patch": ChargedPatch, "distorted": DistortedPatch}
    SETUPS.update(names)
    yield
    for name in names:
        SETUPS.pop(name, None)


def _solver(name, cell, formulation, geometry=None, material=None):
    case = _patch_case()
    case.case = name
    case.geometry.update(cell=cell, **(geometry or {}))
    case.material.update(material or {})
    # converged to round-off, so that the comparison sees the formulations, not the tolerance
    case.numerics.update(formulation=formulation, newton_rtol=0.0, newton_atol=1e-13)
    return LCESolver(case)


def _by_coordinates(V, values, bs=1):
    """Dof values ordered by their coordinates (the two formulations number the
    collapsed spaces of the same element independently)."""
    X = np.round(V.tabulate_dof_coordinates()[:, :2], 12)
    order = np.lexsort((X[:, 1], X[:, 0]))
    return np.asarray(values).reshape(-1, bs)[order]


def _field(s, which, w=None):
    arr = (s.state.w if w is None else w).x.array
    if which == "u":
        # on plain P2 nodes: three-field triangles enrich u with the cubic bubble, whose
        # dof (the value at the centroid) two-field has not
        msh = s.Vu.mesh
        P2 = fem.functionspace(msh, ("Lagrange", 2, (2,)))
        u = fem.Function(s.Vu)
        u.x.array[:] = arr[s.u_map]
        on_p2 = fem.Function(P2)
        on_p2.interpolate(u)
        return _by_coordinates(P2, on_p2.x.array, 2)
    dofs = {"theta": s.theta_map, "phi": s.state.phi_map}[which]
    return _by_coordinates(s.V1, arr[dofs])


def _at_points(s, expr):
    return s.qd.evaluate(s.qd.expression(expr, s.jit))


def _unconstrained_residual(s):
    b = fem_petsc.assemble_vector(s.forms.residual)
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    out = fem.Function(s.W)
    out.x.array[: s.state.owned_size] = b.array
    b.destroy()
    return out


@pytest.fixture(
    scope="module",
    params=[("quadrilateral", "patch"), ("quadrilateral", "charged-patch"), ("triangle", "charged-patch")],
    ids=["quad", "quad-field", "tri-field"],
)
def patch_pair(request, patch_setups):
    cell, name = request.param
    return {f: _solver(name, cell, f) for f in ("two-field", "three-field")}


def _volumetric_derivative(s):
    """∂(ψ_eq + ψ_anis + ψ_Frank + Ω + ψ_neq)(F̃)/∂J̃ at the points of a three-field solver:
    the part of the volumetric stress that the three-field p does not carry (p3 = p2 -
    this). The branches' part is S·∂g/∂J̃, g = (F̃11, F̃12, F̃21, F̃22, F̃33, θ), with S
    their stress at the last pointwise update."""
    _, _, theta, phi, _ = s.state.split()
    Jt = ufl.variable(s.state.volume_ratio())
    Ft = modified_deformation_gradient(s.state.deformation_gradient(), Jt, plane_strain=not s.state.plane_stress)
    terms = s.forms.model.equilibrium_terms(Ft, theta, gradient3(ufl.grad(theta)), -gradient3(ufl.grad(phi)))
    g = ufl.as_vector([Ft[0, 0], Ft[0, 1], Ft[1, 0], Ft[1, 1], Ft[2, 2], theta])
    return _at_points(s, ufl.diff(sum(terms.values()), Jt) + ufl.inner(s.viscous.stress, ufl.diff(g, Jt)))


@pytest.mark.slow
def test_patch_solution_is_the_same_in_both_formulations(patch_pair):
    two, three = patch_pair["two-field"], patch_pair["three-field"]
    assert three.state.three_field and not two.state.three_field
    T, n = two.case.duration, two.case.loading["steps"]
    for _ in range(n):
        for s in (two, three):
            assert s.try_step(T / n) is not None, s.last_failure
        for which in ("u", "theta", "phi"):
            assert np.allclose(_field(two, which), _field(three, which), rtol=0, atol=1e-10), which
        J = _at_points(three, ufl.det(three.state.deformation_gradient()))
        assert np.allclose(_at_points(three, three.state.volume_ratio()), J, rtol=0, atol=1e-12)
        # the same pressure but for ∂ψ(F̃)/∂J̃ of the other energies, which the three-field p
        # carries and the two-field p does not
        p2, p3 = (_at_points(s, s.state.split()[1]) for s in (two, three))
        assert np.allclose(p3, p2 - _volumetric_derivative(three), rtol=0, atol=1e-10 * np.abs(p2).max())
    # the patch did deform, the director turn, and the pressure is not trivial
    assert abs(np.ptp(_field(two, "u"))) > 0.1
    assert abs(_field(two, "theta").mean() - np.radians(30.0)) > 0.05
    assert np.abs(p2).max() > 1.0
    # in plane strain F̄33 = J^(-1/3): even uncharged, ψ_eq sees the volume, and p differs
    assert np.abs(p3 - p2).max() > 1e-4
    charged = isinstance(two.setup, ChargedPatch)
    for k in ("psi_eq", "psi_anis", "psi_frank", "omega_elec", "psi_vol", "psi_neq"):
        a, b = two.integrals()[k], three.integrals()[k]
        assert a == pytest.approx(b, rel=1e-9, abs=1e-12 * abs(two.integrals()["psi_eq"])), k
    assert (abs(two.integrals()["omega_elec"]) > 0) == charged


@pytest.mark.slow
def test_patch_stresses_and_torques_are_the_same_off_equilibrium(patch_pair):
    """At one homogeneous state that is not an equilibrium (θ turned further, p shifted),
    the same in both formulations (J̃ = J, and p3 = p2 - ∂ψ/∂J̃), the u part of the
    unconstrained residual (nodal forces of the stress), its θ part (director
    torques) and its φ part (electric displacement) agree."""
    two, three = patch_pair["two-field"], patch_pair["three-field"]
    for s in (two, three):
        s.state.w.x.array[s.theta_map] += 0.2
        s.state.w.x.scatter_forward()
        s.update_constitutive()  # the branch stress at the new θ enters ∂ψ/∂J̃
    p2 = _at_points(two, two.state.split()[1])
    target = float(np.mean(p2)) + 0.05
    assert np.ptp(p2) < 1e-10  # uniform: one value to shift
    for s, value in ((two, target), (three, target - float(np.mean(_volumetric_derivative(three))))):
        Vp, pmap = s.state.collapse(1)
        p = fem.Function(Vp)
        p.interpolate(lambda x, v=value: np.full(x.shape[1], v))
        s.state.w.x.array[pmap] = p.x.array
        s.state.w.x.scatter_forward()
        s.update_constitutive()
    R2, R3 = _unconstrained_residual(two), _unconstrained_residual(three)
    for which in ("u", "theta", "phi"):
        a, b = _field(two, which, R2), _field(three, which, R3)
        if which != "phi" or isinstance(two.setup, ChargedPatch):
            assert np.abs(a).max() > 1e-4, which  # off equilibrium (and charged): not zero
        assert np.allclose(a, b, rtol=0, atol=1e-10 * np.abs(a).max() + 1e-14), which


# -- distorted patch ---------------------------------------------------------
BULK_RATIO = 1e4


class DistortedPatch(HomogeneousPatch):
    """Unit square with its interior nodes moved (a smooth, rank-independent
    distortion), bottom clamped, the top sheared and pressed non-uniformly, sides
    free, and a potential drop across it: J = det F varies from cell to cell."""

    def map_nodes(self, x):
        inner = (x[:, 0] > 1e-9) & (x[:, 0] < 1 - 1e-9) & (x[:, 1] > 1e-9) & (x[:, 1] < 1 - 1e-9)
        dx = 0.08 * np.sin(7.0 * x[:, 0] + 3.0 * x[:, 1])
        dy = 0.08 * np.cos(5.0 * x[:, 0] - 4.0 * x[:, 1])
        x[inner, 0] += dx[inner]
        x[inner, 1] += dy[inner]

    def fixes(self):
        ends = lambda x: np.isclose(x[1], 0.0) | np.isclose(x[1], 1.0)  # noqa: E731
        shear = lambda x: np.stack([0.25 * x[1] * np.sin(np.pi * x[0]), -0.15 * x[1] * x[0]])  # noqa: E731
        return [
            Fix("u", ends, Profile(shear, self.ramp)),
            Fix("phi", ends, Profile(lambda x: -0.8 * x[1], self.ramp)),
        ]


def _cell_averages(s, expr):
    """∫_cell expr dx / |cell| for every owned cell."""
    V0 = fem.functionspace(s.msh, ("DG", 0))
    q = ufl.TestFunction(V0)
    dx = s.forms.dx
    num = fem_petsc.assemble_vector(fem.form(expr * q * dx, jit_options=s.jit))
    vol = fem_petsc.assemble_vector(fem.form(q * dx, jit_options=s.jit))
    dofs = V0.dofmap.list[s.qd.cells, 0]  # in the order of the owned cells
    out = num.array[dofs] / vol.array[dofs]
    num.destroy()
    vol.destroy()
    return out


@pytest.fixture(scope="module", params=["quadrilateral", "triangle"])
def distorted(request, patch_setups):
    out = {}
    for f in ("two-field", "three-field"):
        s = _solver("distorted", request.param, f, geometry={"nx": 4, "ny": 4}, material={"bulk_ratio": BULK_RATIO})
        T, n = s.case.duration, s.case.loading["steps"]
        for _ in range(n):
            assert s.try_step(T / n) is not None, s.last_failure
        out[f] = s
    return out


@pytest.mark.slow
def test_three_field_keeps_the_volume_ratio_equal_to_det_F_cell_by_cell(distorted):
    three = distorted["three-field"]
    F = three.state.deformation_gradient()
    J, Jt = ufl.det(F), three.state.volume_ratio()
    J_avg, Jt_avg = _cell_averages(three, J), _cell_averages(three, Jt)
    # the pointwise J does vary inside and between the cells ...
    Jq = _at_points(three, J)
    assert np.ptp(Jq) > 1e-3
    # ... but its cell averages equal those of J̃ (the constraint is cell-wise) ...
    assert np.abs(J_avg - Jt_avg).max() < 1e-10
    # ... and J̃ is the L² projection of J on the discontinuous space of p (P1-disc)
    Vp, _ = three.state.collapse(1)
    q = ufl.TestFunction(Vp)
    r = fem_petsc.assemble_vector(fem.form((J - Jt) * q * three.forms.dx, jit_options=three.jit))
    assert np.abs(r.array).max() < 1e-10
    r.destroy()
    # with a large K, J̃ (and so the cell averages of J) stays near 1
    assert np.abs(Jt_avg - 1.0).max() < 50.0 / BULK_RATIO
    # what a run records: min J̃ beside min det F, and J̃ where det F is smallest
    Jt_q = _at_points(three, Jt)
    assert three.min_volume_ratio() == pytest.approx(Jt_q.min(), abs=1e-12)
    J_min, _, Jt_there = three.observe.min_jacobian(volume_ratio=True)
    assert J_min == pytest.approx(Jq.min(), abs=1e-12)
    assert Jt_there == pytest.approx(Jt_q[np.argmin(Jq)], abs=1e-12)
    assert np.isnan(distorted["two-field"].min_volume_ratio())


@pytest.mark.slow
def test_plane_strain_modified_gradient_has_the_volume_ratio_and_the_shape_of_F(distorted):
    """F̃ keeps F33 = 1 and the in-plane shape of F at every point, and det F̃ = J̃, where
    det F differs from J̃ inside the cells."""
    three = distorted["three-field"]
    F, Ft, Jt = (
        three.state.deformation_gradient(),
        three.state.modified_deformation_gradient(),
        three.state.volume_ratio(),
    )
    J, Jtq = _at_points(three, ufl.det(F)).ravel(), _at_points(three, Jt).ravel()
    assert np.abs(J - Jtq).max() > 1e-4  # not the trivial case F̃ = F
    assert np.allclose(_at_points(three, ufl.det(Ft)).ravel(), Jtq, rtol=0, atol=1e-12)
    entries = _at_points(three, ufl.as_vector([Ft[i, j] for i in range(3) for j in range(3)]))
    assert np.allclose(entries[:, [2, 5, 6, 7]], 0.0, rtol=0, atol=1e-14)  # still a plane deformation
    assert np.allclose(entries[:, 8], 1.0, rtol=0, atol=1e-14)  # F̃33 = 1
    shape = _at_points(three, ufl.as_vector([F[i, j] for i in (0, 1) for j in (0, 1)])) / np.sqrt(J)[:, None]
    shape_t = _at_points(three, ufl.as_vector([Ft[i, j] for i in (0, 1) for j in (0, 1)])) / np.sqrt(Jtq)[:, None]
    assert np.allclose(shape, shape_t, rtol=0, atol=1e-12)
    assert distorted["two-field"].state.modified_deformation_gradient() is None


@pytest.mark.slow
def test_two_field_lets_cell_averages_of_det_F_drift_from_the_volume_ratio(distorted):
    """The continuous degree-1 p only constrains the projection of J - 1 + p/K on the
    vertex hat functions: J̃ = 1 - p/K and det F differ cell by cell."""
    two, three = distorted["two-field"], distorted["three-field"]
    p = two.state.split()[1]
    J = ufl.det(two.state.deformation_gradient())
    gap_two = np.abs(_cell_averages(two, J) - _cell_averages(two, 1.0 - p / two.constants.K)).max()
    Jt = three.state.volume_ratio()
    gap_three = np.abs(
        _cell_averages(three, ufl.det(three.state.deformation_gradient())) - _cell_averages(three, Jt)
    ).max()
    assert gap_two > 1e4 * max(gap_three, 1e-14)
    assert gap_two > 1e-4


@pytest.mark.slow
def test_localisation_ratio_is_det_F_over_the_mean_of_its_cell(distorted):
    """ρ = det F at a point / the cell's mean det F, in both formulations, against the
    cell averages assembled from UFL (an independent path: a DG0 projection)."""
    for s in distorted.values():
        J = ufl.det(s.state.deformation_gradient())
        rho = _at_points(s, J).reshape(len(s.qd.cells), -1) / _cell_averages(s, J)[:, None]
        got, where, boundary = s.localisation()
        assert got == pytest.approx(rho.min(), abs=1e-12)
        assert got < 1.0 - 1e-4  # the distorted patch is not uniform inside its cells
        # the centre of the cell that holds the smallest ratio, and whether it is a boundary cell:
        # one with two vertices on the same side of the unit square (those two span a facet)
        k = np.unravel_index(np.argmin(rho), rho.shape)[0]
        cell = s.qd.cells[k]
        centre = dmesh.compute_midpoints(s.msh, 2, np.array([cell], dtype=np.int32))[0, :2]
        assert np.allclose(where, centre, atol=1e-12)
        X = s.msh.geometry.x[s.msh.geometry.dofmaps[0][s.qd.cells]][:, :, :2]  # (cells, vertices, 2)
        on_side = [np.isclose(X[:, :, a], v).sum(axis=1) >= 2 for a in (0, 1) for v in (0.0, 1.0)]
        boundary_cells = np.logical_or.reduce(on_side)
        assert boundary == boundary_cells[k]
        # the perimeter has 16 edges, each on one cell; 4 × 4 quadrilaterals: the 12 of the outer ring
        assert int(np.sum(on_side)) == 16
        if s.msh.basix_cell().name == "quadrilateral":
            assert int(boundary_cells.sum()) == 12
        assert np.array_equal(s.observe._on_boundary, boundary_cells)


@pytest.mark.slow
@pytest.mark.parametrize("formulation", ["two-field", "three-field"])
def test_the_tangent_with_maxwell_branches_is_the_derivative_of_the_residual(formulation):
    """J·δw against central differences of R with the branches updated at each state.

    In three-field the branches see F̃, which is nonlinear in (u, J̃): without the
    stress's term S·d(δg) the tangent is 5 % off here; with it the differences
    agree to round-off and truncation (about 1e-9)."""
    case = build_case(
        {
            "case": "freedericksz",
            "preset": "published",
            "geometry": {"nx": 4, "ny": 2},
            "numerics": {"formulation": formulation, "inertia": False},
            "loading": {"steps": 50},
        }
    )
    s = LCESolver(case)
    dt = case.duration / 50
    for _ in range(20):  # 4.8 kV, in the transition: the branches carry stress
        assert s.try_step(dt) is not None
    w = s.state.w
    w0 = w.x.array.copy()
    d = np.random.default_rng(1).standard_normal(w0.size) * 1e-2

    def residual(x):
        w.x.array[:] = x
        w.x.scatter_forward()
        s.update_constitutive(dt)  # from the committed Fv, as every Newton iterate
        b = fem_petsc.assemble_vector(s.forms.residual)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        out = b.array.copy()
        b.destroy()
        return out

    residual(w0)
    s.viscous.assemble_tangent()
    A = fem_petsc.assemble_matrix(s.forms.jacobian)
    A.assemble()
    x, y = A.createVecs()
    x.array[:] = d
    A.mult(x, y)
    eps = 1e-4
    fd = (residual(w0 + eps * d) - residual(w0 - eps * d)) / (2 * eps)
    assert np.linalg.norm(fd - y.array) <= 1e-7 * np.linalg.norm(y.array)
