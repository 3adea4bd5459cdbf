"""Graded meshes (geometry.grading): the map, and the meshes of the case types."""

import numpy as np
import pytest
from dolfinx import mesh
from mpi4py import MPI

from lce_core.cases import setup_for
from lce_core.fem import grading
from lce_core.fem.boundary import rectangle_mesh
from lce_core.params.case import build_case


def _uniform(n, length=1.0):
    return np.linspace(0.0, length, n + 1)


@pytest.mark.parametrize("left, right", [(True, True), (True, False), (False, True)])
@pytest.mark.parametrize("g", [1.5, 3.0, 20.0])
def test_the_segment_map_is_monotone_and_fixes_its_ends(g, left, right):
    s = np.linspace(0.0, 1.0, 2001)
    phi = grading.segment_map(s, g, left, right)
    assert phi[0] == 0.0 and phi[-1] == pytest.approx(1.0, abs=1e-15)
    assert np.all(np.diff(phi) > 0)
    # slope 1/g at each clustered end
    d = 1e-7
    slope0 = grading.segment_map(d, g, left, right) / d
    slope1 = (1.0 - grading.segment_map(1.0 - d, g, left, right)) / d
    assert slope0 == pytest.approx(1.0 / g if left else 2.0 - 1.0 / g, rel=1e-5)
    assert slope1 == pytest.approx(1.0 / g if right else 2.0 - 1.0 / g, rel=1e-5)


def test_grading_one_is_the_identity():
    x = _uniform(7, 10.0)
    assert np.array_equal(grading.axis_map(x, 10.0, [0.0, 10.0], 1.0), x)


@pytest.mark.parametrize("g", [2.0, 4.0])
@pytest.mark.parametrize("n", [10, 40])
def test_the_first_cell_at_a_clamp_is_smaller_by_the_expected_factor(g, n):
    lx = 10.0
    h = lx / n
    one = grading.axis_map(_uniform(n, lx), lx, [0.0], g)  # cantilever: x = 0 only
    both = grading.axis_map(_uniform(n, lx), lx, [0.0, lx], g)  # clamped-clamped
    s = 1.0 / n
    assert one[1] == pytest.approx(lx * (s / g + (1 - 1 / g) * s**2), rel=1e-12)
    assert h / one[1] == pytest.approx(g / (1 + (g - 1) / n), rel=1e-12)  # → g as n grows
    assert both[1] == pytest.approx(lx * (s / g + (1 - 1 / g) * s**2 * (3 - 2 * s)), rel=1e-12)
    assert lx - both[-2] == pytest.approx(both[1], rel=1e-9)  # symmetric
    assert one[0] == 0.0 and one[-1] == lx and both[-1] == lx
    assert np.argmin(np.diff(one)) == 0 and np.argmax(np.diff(one)) == n - 1


def test_a_knot_inside_the_axis_is_kept_and_cells_cluster_on_both_sides():
    y = _uniform(9)  # row 3 at 1/3
    out = grading.axis_map(y, 1.0, [0.0, 1.0, 3 / 9], 3.0)
    assert out[3] == y[3] and out[0] == 0.0 and out[-1] == 1.0
    d = np.diff(out)
    assert np.all(d > 0)
    assert d[2] < 1 / 9 and d[3] < 1 / 9  # both sides of the knot small
    assert d[2] < d[1] and d[3] < d[4]


def _mesh(case_type, **geometry):
    case = build_case({"case": case_type, "geometry": geometry})
    setup = setup_for(case)
    return case, setup, rectangle_mesh(setup, MPI.COMM_SELF)


@pytest.mark.parametrize("case_type", ["freedericksz", "uniaxial", "compression"])
def test_grading_one_is_exactly_the_uniform_mesh(case_type):
    """(The bilayers map their uniform mesh further, to put a node row on y_e.)"""
    case, setup, msh = _mesh(case_type, grading=1.0)
    g = case.geometry
    cell = mesh.CellType.quadrilateral if g["cell"] == "quadrilateral" else mesh.CellType.triangle
    ref = mesh.create_rectangle(
        MPI.COMM_SELF, [np.array([0.0, 0.0]), np.array([setup.lx, setup.ly])], [g["nx"], g["ny"]], cell
    )
    assert np.array_equal(msh.geometry.x, ref.geometry.x)


def _lines(values):
    return np.unique(np.round(values, 12))


@pytest.mark.parametrize("cell", ["quadrilateral", "triangle"])
def test_a_graded_buckling_mesh_clusters_at_the_clamps_and_electrodes_and_keeps_y_e(cell):
    g = 3.0
    case, setup, msh = _mesh("buckling", nx=30, ny=9, electrode_height=1 / 3, grading=g, cell=cell)
    x, y = msh.geometry.x[:, 0], msh.geometry.x[:, 1]
    ys, xs = _lines(y), _lines(x)
    assert ys[0] == 0.0 and ys[-1] == 1.0 and xs[0] == 0.0 and xs[-1] == pytest.approx(setup.lx)
    assert np.any(np.abs(y - setup.y_e) < 1e-12)  # the electrode row
    dy, dx = np.diff(ys), np.diff(xs)
    k = int(np.argmin(np.abs(ys - setup.y_e)))
    assert dy[0] < dy[1] and dy[-1] < dy[-2] and dy[k - 1] < dy[k - 2] and dy[k] < dy[k + 1]
    s = 1.0 / 30
    assert dx[0] == pytest.approx(setup.lx * (s / g + (1 - 1 / g) * s**2 * (3 - 2 * s)), rel=1e-9)
    assert dx[-1] == pytest.approx(dx[0], rel=1e-9)
    # a monotone map folds no cell: every cell keeps the orientation it has on the uniform mesh
    _, _, uniform = _mesh("buckling", nx=30, ny=9, electrode_height=1 / 3, cell=cell)
    graded, ref = _cell_areas(msh), _cell_areas(uniform)
    assert np.all(np.sign(graded) == np.sign(ref)) and np.abs(graded).min() > 0


def _cell_areas(msh):
    """Signed areas of the cells (shoelace; quadrilateral vertices in the order 0, 1, 3, 2)."""
    cells = msh.geometry.dofmaps[0]
    if cells.shape[1] == 4:
        cells = cells[:, [0, 1, 3, 2]]
    p = msh.geometry.x[cells][:, :, :2]
    q = np.roll(p, -1, axis=1)
    return 0.5 * (p[:, :, 0] * q[:, :, 1] - q[:, :, 0] * p[:, :, 1]).sum(axis=1)


def test_a_graded_cantilever_clusters_at_the_clamp_only_and_freedericksz_not_in_x():
    _, setup, msh = _mesh("bending", nx=20, ny=4, grading=2.0, cell="quadrilateral")
    dx = np.diff(_lines(msh.geometry.x[:, 0]))
    assert dx[0] == dx.min() and dx[-1] == dx.max()
    _, setup, msh = _mesh("freedericksz", grading=2.0)
    dx = np.diff(_lines(msh.geometry.x[:, 0]))
    dy = np.diff(_lines(msh.geometry.x[:, 1]))
    assert np.allclose(dx, dx[0]) and dy[0] < dy[1] and dy[-1] < dy[-2]


def test_the_clustering_follows_the_node_row_the_bilayer_moves_onto_y_e():
    # y_e = 0.3 Ly on 12 rows: the bilayer puts row round(3.6) = 4 (at 1/3 uniform) on y_e
    _, setup, msh = _mesh("bending", nx=10, ny=12, electrode_height=0.3, grading=2.0, cell="quadrilateral")
    ys = _lines(msh.geometry.x[:, 1])
    k = int(np.argmin(np.abs(ys - 0.3)))
    assert k == 4 and abs(ys[k] - 0.3) < 1e-12
    dy = np.diff(ys)
    assert dy[k - 1] < dy[k - 2] and dy[k] < dy[k + 1]
