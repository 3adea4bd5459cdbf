"""Eigenvectors as fields (a PETSc vector on the mixed space as a Function, the critical
mode's (u, θ) shape for field output), and sets of them compared (`compare_modes`).

An eigenvector of the pencil (S, B) is a direction in all of (u, p, θ, φ); B is
zero on p and φ, so its p and φ parts are the responses to its (u, θ) part
that keep the linearised pressure and Gauss equations satisfied. The shape
written out is the u and θ parts, scaled to max |u| = 1 (an eigenvector has
no amplitude).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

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


# ------------------------------------------------------------------ sets of modes
NEW_DIRECTION_COSINE = 0.5  # principal angle above 60°: a direction the other set does not hold


@dataclass
class ModeComparison:
    """How a set of eigenpairs sits against the span of known modes (`compare_modes`).

    `cosines`: cosines of the principal angles between each direction of the
    pairs' span and the known span, ascending (0 beyond the known span's
    dimension). `new`: the Ritz pairs (value, vector) of the subspace of
    directions at more than 60° from the known span, lowest value first.
    `farthest`: the (value, vector) of the direction farthest from the known span.
    """

    cosines: np.ndarray
    new: list
    farthest: tuple

    @property
    def largest_angle(self) -> float:
        """The largest principal angle [degrees] (90 when the pairs span more than the known)."""
        return math.degrees(math.acos(min(1.0, float(self.cosines[0])))) if self.cosines.size else 0.0


def _gram(B, a, b) -> np.ndarray:
    """[aᵢᵀ B bⱼ] (B None: the identity); vectors are PETSc Vecs or arrays alike."""
    out = np.empty((len(a), len(b)))
    for j, w in enumerate(b):
        Bw = w if B is None else B.createVecLeft()
        if B is not None:
            B.mult(w, Bw)
        for i, v in enumerate(a):
            out[i, j] = v.dot(Bw)
    return out


def _b_orthonormal(G, rtol=1e-8) -> np.ndarray:
    """Coefficients C (k × r) with V C B-orthonormal, from the Gram matrix G = VᵀBV; r is
    V's numerical rank (a known set may hold one mode twice: an event's and a state's)."""
    d, E = np.linalg.eigh(0.5 * (G + G.T))
    keep = d > rtol * max(float(d.max(initial=0.0)), 1e-300)
    return E[:, keep] / np.sqrt(d[keep])


def _combine(vectors, coefficients):
    out = vectors[0] * float(coefficients[0])
    for c, v in zip(coefficients[1:], vectors[1:]):
        out += float(c) * v
    return out


def compare_modes(B, pairs, known, cosine=NEW_DIRECTION_COSINE) -> ModeComparison:
    """Which directions of the span of `pairs` [(eigenvalue, eigenvector)] are new with
    respect to the span of the vectors `known`, by principal angles in the B inner product.

    Both sets are B-orthonormalised and the cosines of the principal angles are the
    singular values of the cross-Gram matrix Q_aᵀ B Q_b. One by one, a mode of a
    near-degenerate pair (modes 1 and 2 of a long bilayer, eigenvalues 0.026 and 0.030)
    can turn into a mix of both between two states and then looks like neither, while
    the span of the pair hardly moves. In the subspace at more than 60° from the known
    span the directions are the Ritz pairs of the pencil (of eigenvectors,
    vᵢᵀ S vⱼ = λⱼ vᵢᵀ B vⱼ): with nothing known they are the pairs themselves.
    """
    if not pairs:
        return ModeComparison(np.zeros(0), [], (math.nan, None))
    pairs = sorted(pairs, key=lambda p: p[0])
    if not known:  # every pair is new, as it is
        return ModeComparison(np.zeros(len(pairs)), list(pairs), pairs[0])
    vectors = [v for _, v in pairs]
    G = _gram(B, vectors, vectors)
    K = 0.5 * (G * np.array([lam for lam, _ in pairs]))
    K = K + K.T  # Vᵀ S V of eigenvectors, symmetrised
    Ca = _b_orthonormal(G)
    Cb = _b_orthonormal(_gram(B, known, known))
    U, s, _ = np.linalg.svd(Ca.T @ _gram(B, vectors, known) @ Cb)
    cosines = np.zeros(Ca.shape[1])
    cosines[: s.size] = np.clip(s, 0.0, 1.0)
    order = np.argsort(cosines, kind="stable")
    P = Ca @ U[:, order]  # principal directions of the pairs' span, farthest first
    cosines = cosines[order]
    f = P[:, 0]
    farthest = (float(f @ K @ f), _combine(vectors, f))
    N = P[:, cosines < cosine]
    new = []
    if N.shape[1]:
        theta, Y = np.linalg.eigh(N.T @ K @ N)
        new = [(float(t), _combine(vectors, N @ y)) for t, y in zip(theta, Y.T)]
    return ModeComparison(cosines, new, farthest)
