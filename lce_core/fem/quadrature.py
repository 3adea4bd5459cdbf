"""Quadrature-point infrastructure: point data as Functions and pointwise kernels.

History variables (the Maxwell branches' Fv) and pointwise constitutive
kernels live at the quadrature points of the mechanical integrals. A
`QuadratureData` maps a mesh's owned (cell, point) pairs to rows of numpy
arrays; a `PointKernel` evaluates compiled UFL at all of them in one call.
"""

from __future__ import annotations

import basix
import basix.ufl
import numpy as np
import ufl
from dolfinx import fem
from dolfinx import mesh as dmesh
from mpi4py import MPI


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
        self.index = V.dofmap.list[self.cells].ravel()  # point index per (cell, qp)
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

    def weights(self):
        """Reference quadrature weights per owned point (times |det J| gives the measure)."""
        _, wts = basix.make_quadrature(self.msh.basix_cell(), self.degree)
        return np.tile(wts, len(self.cells))


def point_carrier(n):
    """Quadrature data of n independent points: a strip of n cells, one point each.

    Pointwise kernels depend on no geometry; evaluating all points in one call
    keeps the per-call cost of numpy and dolfinx out of the hot loop.
    """
    msh = dmesh.create_rectangle(
        MPI.COMM_SELF, [np.zeros(2), np.array([float(max(n, 1)), 1.0])], [max(n, 1), 1], dmesh.CellType.quadrilateral
    )
    return QuadratureData(msh, 1)


class PointKernel:
    """A compiled pointwise map: named point inputs → a flat vector of outputs.

    `inputs` maps names to value shapes; `build(**functions)` returns the
    UFL expressions (scalars) to evaluate. `__call__(**arrays)` writes the
    inputs and returns the outputs as (npoints, n_outputs).
    """

    def __init__(self, qd: QuadratureData, inputs: dict, build, jit_options):
        self.qd = qd
        self.inputs = {k: qd.function(shape, k) for k, shape in inputs.items()}
        self.expr = qd.expression(ufl.as_vector(build(**self.inputs)), jit_options)

    def __call__(self, **arrays):
        for k, v in arrays.items():
            self.qd.write(self.inputs[k], v)
        return self.qd.evaluate(self.expr)
