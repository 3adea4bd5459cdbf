"""Imperfections of the reference state applied to the dolfinx objects of a run.

The entries of a case's `imperfection:` list (their shapes φ(x):
`lce_core.params.imperfection`) reach the discretisation in three places:

- geometric: `perturb_mesh` moves the node heights of the rectangle,
  y → y + ε φ(x) (lengths in Ly), once, before any space is built on it;
- the case types' markers and prescribed profiles are written for the
  unperturbed rectangle (`on_y(y_e)` finds the electrode row by its height),
  so `on_reference` hands them the unperturbed coordinates of a perturbed
  mesh: since only the heights move, and by a function of x alone, the
  unperturbed point of (x, y) is (x, y - d(x)) exactly;
- director: `initial_director` gives θ(t = 0) = θ0 + δθ0(x) at the θ dofs,
  the same nodal values as the texture δθ0 of the cross-linking director n0
  (`lce_core.model.constants.MaterialConstants.texture`), so that the
  reference state is stress-free.
"""

from __future__ import annotations

import math
import weakref

import numpy as np

from lce_core.params import imperfection as shapes

# mesh -> d(x), the height shift of its geometric imperfection (meshes without one are absent)
_SHIFTED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def perturb_mesh(msh, case, eigen_offset=None):
    """y → y + d(x), d = Σ ε φ(x) over the geometric entries, on every node of `msh` (its own and
    ghost nodes alike, so the ranks agree); nothing without one. `eigen_offset`: the part of d
    from the eigenvector entries, a function of x computed on the perfect case
    (`lce_core.stability.seeds`), required when there are such entries."""
    eigen = [e for e in shapes.entries(case, "geometric") if e["shape"] == "eigenvector"]
    if eigen and eigen_offset is None:
        raise ValueError("imperfection: an eigenvector entry needs the reference spectrum (lce_core.stability.seeds)")
    if not shapes.mode_entries(case, "geometric") and not eigen:
        return

    def offset(xs):
        d = shapes.height_offset(case, xs)
        return d + eigen_offset(xs) if eigen else d

    x = msh.geometry.x
    x[:, 1] += offset(x[:, 0])
    _SHIFTED[msh] = offset


def on_reference(msh, f):
    """A function `f` of the unperturbed coordinates (3, n) as a function of the coordinates of `msh`:
    a marker of the case type, or the shape of a prescribed profile. `f` itself where nothing moved."""
    shift = _SHIFTED.get(msh)
    if shift is None:
        return f

    def at_reference(x):
        ref = np.array(x, dtype=float, copy=True)
        ref[1] -= shift(ref[0])
        return f(ref)

    return at_reference


def initial_director(case, V):
    """θ(t = 0) [rad] at the dofs of the degree-1 space V: θ0 + δθ0(x), δθ0 the director entries'
    texture; the number θ0 alone where there is none (the same assignment as before imperfections)."""
    theta0 = math.radians(case.material["theta0"])
    if not shapes.mode_entries(case, "director"):
        return theta0
    return theta0 + shapes.director_offset(case, V.tabulate_dof_coordinates()[:, 0])
