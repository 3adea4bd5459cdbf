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

Where cells cluster is the case type's to say (`Setup.grading_knots`, in the
uniform coordinates, lengths in Ly): in y the electrodes (top and bottom faces
of the electric cases, and for the bilayers the node row that their node map
then moves onto y_e, linearly on each side, so the clustering moves with it);
in x the clamped ends (`Setup.clamped_ends`).
"""

from __future__ import annotations

import numpy as np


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


def grade(x, g: float, x_knots, y_knots, lx: float, ly: float = 1.0):
    """Map the vertex coordinates x (n, 3) of a uniform [0, lx] × [0, ly] mesh in place
    toward the knots of each axis (g = 1: untouched)."""
    if g == 1.0:
        return x
    x[:, 0] = axis_map(x[:, 0], lx, x_knots, g)
    x[:, 1] = axis_map(x[:, 1], ly, y_knots, g)
    return x
