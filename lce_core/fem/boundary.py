"""The mesh and Dirichlet conditions of a case type, built from its declaration.

A case type (`lce_core.cases`) describes its rectangle, grading knots, node map
and `Fix` records; this module makes the dolfinx mesh, locates the dofs and
keeps the time-dependent boundary data up to date (`Boundary.at_time`).

A geometric imperfection (`lce_core.fem.imperfection`) moves the node heights
last, after grading and the node map. The `Fix` markers and profiles stay
functions of the unperturbed rectangle: they are evaluated at the unperturbed
coordinates of the nodes (`imperfection.on_reference`), so `y = y_e` still
finds the electrode row and the clamps and electrodes of a perturbed mesh are
those of the perfect one.
"""

from __future__ import annotations

import numpy as np
from dolfinx import fem, mesh

from lce_core.cases.base import Fix, Profile
from lce_core.fem import grading, imperfection

# the fields of the mixed space (lce_core.fem.state.MixedState) a Fix may name
SUBSPACE = {"u": 0, "theta": 2, "phi": 3}


def rectangle_mesh(setup, comm, eigen_offset=None):
    """The uniform rectangle [0, Lx/Ly] × [0, 1], graded toward the case type's knots
    (`geometry.grading`), then the case type's own node map, then the geometric
    imperfections of the case (y += ε φ(x); `eigen_offset`: that of its eigenvector entries)."""
    g = setup.case.geometry
    cell = mesh.CellType.quadrilateral if g["cell"] == "quadrilateral" else mesh.CellType.triangle
    msh = mesh.create_rectangle(comm, [np.array([0.0, 0.0]), np.array([setup.lx, setup.ly])], [g["nx"], g["ny"]], cell)
    xs, ys = setup.grading_knots()
    grading.grade(msh.geometry.x, float(g.get("grading", 1.0)), xs, ys, setup.lx, setup.ly)
    setup.map_nodes(msh.geometry.x)
    imperfection.perturb_mesh(msh, setup.case, eigen_offset)
    return msh


def _entities(msh, fix: Fix):
    fdim = msh.topology.dim - 1
    where = imperfection.on_reference(msh, fix.where)  # the marker is one of the unperturbed rectangle
    if fix.entities == "boundary":
        return fdim, mesh.locate_entities_boundary(msh, fdim, where)
    if fix.entities == "facets":
        msh.topology.create_connectivity(fdim, msh.topology.dim)
        return fdim, mesh.locate_entities(msh, fdim, where)
    if fix.entities == "vertices":
        return 0, mesh.locate_entities(msh, 0, where)
    raise ValueError(f"Fix.entities must be boundary, facets or vertices, got {fix.entities!r}")


class Boundary:
    """The dolfinx Dirichlet conditions of a list of `Fix` records on the mixed space W.

    `bcs` in the order of the fixes; `dofs[name]` the dofs of each named fix;
    `at_time(t)` sets the boundary values that follow the time (the `load`
    Constant itself is set by the solver).
    """

    def __init__(self, fixes: list[Fix], W, msh, load):
        self.bcs, self.dofs = [], {}
        self._timed = []  # (Constant, value(t))
        self._profiles = []  # (Function, shape Function, scale(t))
        for fix in fixes:
            sub = W.sub(SUBSPACE[fix.field])
            if fix.component is not None:
                sub = sub.sub(fix.component)
            dim, ents = _entities(msh, fix)
            if isinstance(fix.value, Profile):
                V, _ = sub.collapse()
                dofs = fem.locate_dofs_topological((sub, V), dim, ents)
                target, shape = fem.Function(V), fem.Function(V)
                shape.interpolate(imperfection.on_reference(msh, fix.value.shape))
                self._profiles.append((target, shape, fix.value.scale))
                bc = fem.dirichletbc(target, dofs, sub)
                dofs = dofs[0]
            else:
                dofs = fem.locate_dofs_topological(sub, dim, ents)
                bc = fem.dirichletbc(self._value(msh, fix.value, load), dofs, sub)
            self.bcs.append(bc)
            if fix.name:
                self.dofs[fix.name] = dofs
        self.at_time(0.0)

    def _value(self, msh, value, load):
        if isinstance(value, str):
            if value != "load":
                raise ValueError(f"Fix.value must be a number, 'load', a function of t or a Profile, got {value!r}")
            return load
        if callable(value):
            c = fem.Constant(msh, float(value(0.0)))
            self._timed.append((c, value))
            return c
        return fem.Constant(msh, float(value))

    def at_time(self, t: float):
        for c, value in self._timed:
            c.value = value(t)
        for target, shape, scale in self._profiles:
            target.x.array[:] = scale(t) * shape.x.array
