"""Eigenvectors as fields: a PETSc vector on the mixed space as a Function, and the
critical mode's (u, θ) shape for field output.

An eigenvector of the pencil (S, B) is a direction in all of (u, p, θ, φ); B is
zero on p and φ, so its p and φ parts are the responses to its (u, θ) part
that keep the linearised pressure and Gauss equations satisfied. The shape
written out is the u and θ parts, scaled to max |u| = 1 (an eigenvector has
no amplitude).
"""

from __future__ import annotations

import numpy as np
from dolfinx import fem
from mpi4py import MPI


def as_function(solver, vec):
    """A PETSc vector on the mixed space as a Function (ghost values filled in)."""
    f = fem.Function(solver.W)
    f.x.array[: solver.owned_size()] = vec.getArray(readonly=True)
    f.x.scatter_forward()
    return f


def max_abs(comm, a) -> float:
    """max |a| over all ranks (0 where no rank has an entry)."""
    return comm.allreduce(float(np.max(np.abs(a))) if a.size else 0.0, op=MPI.MAX)


def mode_functions(solver) -> dict:
    """Functions holding the critical eigenvector for field output (zero until it is known)."""
    return {
        "critical_mode_u": fem.Function(solver.Vu, name="critical_mode_u"),
        "critical_mode_theta": fem.Function(solver.V1, name="critical_mode_theta"),
    }


def fill_mode_functions(solver, vec, functions: dict):
    """Split an eigenvector into its u and θ parts, scaled to max |u| = 1 (a shape, no unit)."""
    w = as_function(solver, vec).x.array
    u = w[solver.u_map]
    scale = max_abs(solver.comm, u)
    scale = 1.0 / scale if scale > 0 else 1.0
    functions["critical_mode_u"].x.array[:] = scale * u
    functions["critical_mode_theta"].x.array[:] = scale * w[solver.theta_map]
