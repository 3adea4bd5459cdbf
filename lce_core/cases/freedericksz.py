"""Fréedericksz transition and uniform thinning (Section 7.2, Figs 6-8).

Free-standing single layer; top electrode φ ramps up, bottom electrode φ = 0,
bottom edge u_y = 0, everything else free (Fig 4a). The bottom mid-point also
has u_x = 0: the x-translation is otherwise a null space of the quasi-static
problem, and pinning it at the symmetry point changes no stress.
"""

import numpy as np
from dolfinx import fem

from lce_core.cases.base import Setup, director_thresholds


class Freedericksz(Setup):
    name = "freedericksz"

    @classmethod
    def thresholds(cls, ds, load):
        return director_thresholds(ds, load)

    def boundary_conditions(self, W, msh, load):
        lx, ly = self.lx, self.ly
        tol = 1e-8
        bottom = lambda x: np.isclose(x[1], 0.0, atol=tol)  # noqa: E731
        top = lambda x: np.isclose(x[1], ly, atol=tol)  # noqa: E731
        mid = lambda x: np.isclose(x[0], 0.5 * lx, atol=tol) & np.isclose(x[1], 0.0, atol=tol)  # noqa: E731
        zero = fem.Constant(msh, 0.0)
        Wu, Wphi = W.sub(0), W.sub(3)
        return [
            fem.dirichletbc(zero, self.dofs_on(Wu.sub(1), msh, bottom), Wu.sub(1)),
            fem.dirichletbc(zero, self.vertex_dofs(Wu.sub(0), msh, mid), Wu.sub(0)),
            fem.dirichletbc(load, self.dofs_on(Wphi, msh, top), Wphi),
            fem.dirichletbc(zero, self.dofs_on(Wphi, msh, bottom), Wphi),
        ]
