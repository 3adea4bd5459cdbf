"""Graded meshes: cells clustered toward the electrodes and the clamped ends.

`geometry.grading` = g ≥ 1 (1: uniform) maps the vertex coordinates of the
uniform rectangle mesh, one axis at a time, by a smooth monotone map that keeps
the boundary nodes and the knots (below) fixed. Each axis is split at its knots
into segments; on a segment [a, b] with s = (x - a)/(b - a) the map is

- clustered at both ends:   φ(s) = s/g + (1 - 1/g)(3s² - 2s³)
- clustered at s = 0 only:  φ(s) = s/g + (1 - 1/g) s²          (s = 1: mirrored)

so φ(0) = 0, φ(1) = 1, φ' > 0 (monotone), and φ' = 1/g at a clustered end: the
cell there is g times smaller than the uniform one (to O(h²)), whatever the
number of cells. One fixed smooth map for every mesh of a refinement sequence
keeps the asymptotic convergence of the uniform meshes (the graded meshes are
images of uniform ones); the largest cells (mid-segment, 1.5 times the uniform
size with both ends clustered, 2 - 1/g with one) are where nothing concentrates.

Where cells cluster, per case type (in the uniform coordinates, lengths in Ly):

- y: the electrodes, i.e. the top and bottom faces of the electric cases, and
  for the bilayers also the node row that `Bilayer.mesh` then moves to the
  embedded electrode y_e (row k = round(y_e/Ly · ny), kept inside): that map is
  linear on each side of the row, so the clustering moves with it and a node
  row stays on y_e. The mechanical cases (uniaxial, compression) have none.
- x: the clamped ends: x = 0 of the cantilever (bending); x = 0 and x = Lx
  of the clamped-clamped bilayer (buckling), of the compressed strip and of
  the gripped tension sample. The free-standing Fréedericksz layer has none.
"""

from __future__ import annotations

import numpy as np

CLAMPED_X = {
    "freedericksz": (),
    "bending": ("left",),
    "buckling": ("left", "right"),
    "uniaxial": ("left", "right"),
    "compression": ("left", "right"),
}
ELECTRIC = ("freedericksz", "bending", "buckling")
BILAYERS = ("bending", "buckling")


def electrode_row(ny: int, electrode_height: float) -> int:
    """Row of nodes that the bilayer mesh puts on y_e (as in `lce_core.cases.bilayer`)."""
    return min(max(round(electrode_height * ny), 1), ny - 1)


def segment_map(s, g: float, left: bool, right: bool):
    """φ(s) on [0, 1]: slope 1/g at each clustered end, φ(0) = 0, φ(1) = 1, monotone."""
    s = np.asarray(s, float)
    a = 1.0 / g
    if left and right:
        return a * s + (1.0 - a) * s * s * (3.0 - 2.0 * s)
    if left:
        return a * s + (1.0 - a) * s * s
    if right:
        return 1.0 - segment_map(1.0 - s, g, True, False)
    return s


def axis_map(x, length: float, knots, g: float):
    """Map coordinates x in [0, length]: clustered at each knot (a subset of [0, length],
    the ends included only if listed), fixed at 0, length and every knot."""
    x = np.asarray(x, float)
    knots = sorted(set(float(k) for k in knots))
    if g == 1.0 or not knots:
        return x.copy()
    edges = sorted({0.0, float(length), *knots})
    out = x.copy()
    for a, b in zip(edges[:-1], edges[1:]):
        inside = (x >= a) & (x <= b)
        s = (x[inside] - a) / (b - a)
        mapped = a + (b - a) * segment_map(s, g, a in knots, b in knots)
        out[inside] = np.where(s == 1.0, b, mapped)  # the segment's end exactly
    return out


def knots(case, lx: float, ly: float = 1.0):
    """(x knots, y knots) where cells cluster, in the uniform mesh coordinates."""
    kind, geo = case.case, case.geometry
    xs = [{"left": 0.0, "right": lx}[side] for side in CLAMPED_X.get(kind, ())]
    ys = [0.0, ly] if kind in ELECTRIC else []
    if kind in BILAYERS:
        ys.append(ly * electrode_row(geo["ny"], geo["electrode_height"]) / geo["ny"])
    return xs, ys


def grade(msh, case, lx: float, ly: float = 1.0):
    """Map the vertices of a uniform [0, lx] × [0, ly] mesh in place (g = 1: untouched)."""
    g = float(case.geometry.get("grading", 1.0))
    if g == 1.0:
        return msh
    xs, ys = knots(case, lx, ly)
    x = msh.geometry.x
    x[:, 0] = axis_map(x[:, 0], lx, xs, g)
    x[:, 1] = axis_map(x[:, 1], ly, ys, g)
    return msh
