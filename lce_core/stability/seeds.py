"""Eigenvector imperfections: the node-height shift of `shape: eigenvector` entries.

The k-th eigenvector of the reference state's step tangent (ascending
eigenvalue, k = 1 the softest) is computed on the perfect case (the same case
without its eigenvector entries, so a mode-shape seed given with it does not
enter the spectrum), its mid-line u_y (`Setup.mode_profile`) is scaled to
max |u_y| = ε (in Ly) with its largest excursion upward, and the sum over the
entries becomes d(x), interpolated along x, which `lce_core.fem.imperfection`
adds to the node heights. The shape is that of the softest deformation of the
unloaded body, so a seed in it loads the modes the tangent finds first.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lce_core.solve.solver import LCESolver
from lce_core.stability.analysis import StabilityAnalysis
from lce_core.stability.modes import as_function


def eigen_entries(case) -> list[dict]:
    return [
        e
        for e in case.imperfection
        if e["kind"] == "geometric" and e["shape"] == "eigenvector" and e["amplitude"] > 0.0
    ]


def eigenvector_offset(case, comm):
    """d(x) of the case's eigenvector entries (a function of the nondimensional x), or None."""
    entries = eigen_entries(case)
    if not entries:
        return None
    perfect = dataclasses.replace(case, imperfection=[e for e in case.imperfection if e not in entries])
    solver = LCESolver(perfect, comm=comm)
    dt = case.duration / case.loading["steps"]
    solver.update_constitutive(dt)  # the branches' point data at the reference state
    n = max(e["k"] for e in entries)
    analysis = StabilityAnalysis(solver, "eigen", n, dt)
    try:
        a = analysis.assess(eigen=True)
        pairs = sorted(zip(a.values, a.vectors), key=lambda p: p[0])
        if len(pairs) < n:
            raise RuntimeError(f"imperfection: the reference tangent gave {len(pairs)} eigenpairs, {n} needed")
        profiles = []
        for e in entries:
            xs, uy = solver.setup.mode_profile(solver, as_function(solver, pairs[e["k"] - 1][1]))
            xs, uy = np.asarray(xs, float), np.asarray(uy, float)
            peak = uy[np.argmax(np.abs(uy))]
            profiles.append((xs, e["amplitude"] * uy / peak))
    finally:
        analysis.destroy()

    def offset(x):
        return sum(np.interp(x, xs, d) for xs, d in profiles)

    return offset
