"""The numerical inf-sup test (Chapelle & Bathe 1993) of the displacement/pressure pairs.

β_h² is the smallest eigenvalue outside the kernel of B K⁻¹ Bᵀ p = μ M p
(`lce_core.fem.infsup`), u = 0 on the whole boundary of the unit square. A
stable pair has no spurious pressure mode and a β_h that stays bounded below
as h → 0 (here: above 0.1, and falling by less than 20 % a refinement); the
pairs the solver builds (`state.displacement_element`, `state.volume_element`)
must be stable, and the unstable ones must be seen to fail, so that the test
can tell the two apart.
"""

import basix
import basix.ufl
import numpy as np
import pytest
from dolfinx import mesh
from mpi4py import MPI

from lce_core.fem.infsup import inf_sup, pair_elements
from lce_core.fem.state import displacement_element, volume_element

LEVELS = (4, 8, 16)  # h = 1/4, 1/8, 1/16
CELLS = {"triangle": mesh.CellType.triangle, "quadrilateral": mesh.CellType.quadrilateral}


def _square(n, cell, diagonal="right"):
    """The unit square, n × n cells; triangles split along `diagonal` ('right' is the
    default of create_rectangle, so that of the bilayer meshes)."""
    kw = {"diagonal": getattr(mesh.DiagonalType, diagonal)} if cell == "triangle" else {}
    return mesh.create_unit_square(MPI.COMM_SELF, n, n, CELLS[cell], **kw)


def _sequence(cell, u_element, p_element, diagonal="right", levels=LEVELS):
    return [inf_sup(_square(n, cell, diagonal), u_element, p_element) for n in levels]


def _solver_pair(cell, formulation):
    """(u element, p element) as MixedState builds them at the default u_degree 2."""
    c = getattr(basix.CellType, cell)
    three = formulation == "three-field"
    p = volume_element(c) if three else basix.ufl.element("Lagrange", c, 1)
    return displacement_element(c, 2, three), p


@pytest.mark.parametrize("formulation", ["two-field", "three-field"])
@pytest.mark.parametrize("cell", ["triangle", "quadrilateral"])
def test_the_pairs_the_solver_builds_are_inf_sup_stable(cell, formulation):
    """P2/P1 and Q2/Q1 (two-field), P2+bubble/P1-disc and Q2/P1-disc (three-field)."""
    results = _sequence(cell, *_solver_pair(cell, formulation))
    betas = np.array([r.beta for r in results])
    assert [r.spurious for r in results] == [0] * len(LEVELS), betas
    assert betas.min() > 0.1, betas
    assert (betas[1:] / betas[:-1]).min() > 0.8, betas


def test_the_three_field_triangle_pair_is_the_bubble_enriched_one():
    """On triangles the solver's three-field u has the 7 nodes of P2+ per component, and
    its inf-sup constants are those of the named Crouzeix–Raviart pair."""
    u, p = _solver_pair("triangle", "three-field")
    _, u_cr, p_cr = pair_elements("P2+B3/P1-disc")
    assert u.basix_element.dim == 7 and p.basix_element.dim == 3
    msh = _square(4, "triangle")
    a, b = inf_sup(msh, u, p), inf_sup(msh, u_cr, p_cr)
    assert np.allclose(a.eigenvalues, b.eigenvalues, rtol=0, atol=1e-12)


def test_plain_p2_p1disc_is_not_stable_on_the_bilayer_meshes():
    """On 'right'-diagonal meshes P2/P1-disc has spurious pressure modes (five on the
    square: its corners) and, on the rest, β_h = O(h): halved by every refinement."""
    results = _sequence("triangle", *pair_elements("P2/P1-disc")[1:])
    betas = np.array([r.beta for r in results])
    assert min(r.spurious for r in results) > 0
    assert (betas[1:] / betas[:-1]).max() < 0.8, betas
    assert betas[-1] < 0.05, betas
    # with the bubble, the same meshes: no spurious mode and a β_h that does not move
    stable = np.array([r.beta for r in _sequence("triangle", *pair_elements("P2+B3/P1-disc")[1:])])
    assert np.ptp(stable) < 1e-6 and stable.min() > 0.35, stable


def test_p2_p1disc_has_a_spurious_mode_at_every_crossing_of_a_criss_cross_mesh():
    """Each crossing of the diagonals is a singular vertex (its four edges lie on two
    lines): div P2 misses one P1-disc mode there (Scott & Vogelius 1985)."""
    for n in (4, 8):
        msh = _square(n, "triangle", "crossed")
        assert inf_sup(msh, *pair_elements("P2/P1-disc")[1:]).spurious == n * n
        assert inf_sup(msh, *pair_elements("P2+B3/P1-disc")[1:]).spurious == 0


def test_q2_with_the_full_bilinear_q1disc_pressure_is_not_stable():
    """The pressure space the quadrilateral three-field form does not use (DG 1 = Q1-disc)."""
    results = _sequence("quadrilateral", *pair_elements("Q2/Q1-disc")[1:])
    betas = np.array([r.beta for r in results])
    assert min(r.spurious for r in results) > 0
    assert (betas[1:] / betas[:-1]).max() < 0.8, betas


def test_the_sparse_eigensolver_finds_the_dense_smallest_eigenvalues():
    """Shift-invert Lanczos through the saddle-point LU against dense eigh, on a mesh with
    a kernel of six (the constant and five spurious modes)."""
    msh = _square(6, "triangle")
    pair = pair_elements("P2/P1-disc")[1:]
    dense, sparse = (inf_sup(msh, *pair, method=m, keep=12) for m in ("dense", "sparse"))
    assert dense.kernel == sparse.kernel == 6
    assert sparse.beta == pytest.approx(dense.beta, rel=1e-9)
    assert np.allclose(sparse.eigenvalues, dense.eigenvalues, rtol=0, atol=1e-10)
    with pytest.raises(ValueError, match="all in the kernel"):
        inf_sup(msh, *pair, method="sparse", keep=4)


def test_the_full_h1_norm_without_boundary_conditions_expects_no_kernel():
    """Free boundary: the constant pressure is controlled too (∫ div v ≠ 0)."""
    r = inf_sup(_square(4, "triangle"), *pair_elements("P2/P1")[1:], norm="free")
    assert r.kernel == 0 and r.spurious == 0 and r.beta > 0.1
    with pytest.raises(ValueError, match="norm must be"):
        inf_sup(_square(2, "triangle"), *pair_elements("P2/P1")[1:], norm="periodic")
