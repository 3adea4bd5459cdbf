"""Kinematics of the plane LCE model (Section 2, Appendix D).

All tensors are 3x3 so that plane strain (F33 = 1) and plane stress (F33 an
unknown) share one implementation of the constitutive law.
"""

import numpy as np
import ufl


def deformation_gradient(grad_u, F33=None):
    """F = I + Grad u (eq 1) embedded in 3D; F33 = 1 in plane strain."""
    F33 = 1.0 if F33 is None else F33
    return ufl.as_matrix(
        [[1.0 + grad_u[0, 0], grad_u[0, 1], 0.0], [grad_u[1, 0], 1.0 + grad_u[1, 1], 0.0], [0.0, 0.0, F33]]
    )


def viscous_from_components(fv):
    """Block 3x3 tensor [[a, b, 0], [c, d, 0], [0, 0, e]] from its five entries.

    F, Fe(i) and Fv(i) all have this form in the plane problems (plane flow keeps it).
    """
    return ufl.as_matrix([[fv[0], fv[1], 0.0], [fv[2], fv[3], 0.0], [0.0, 0.0, fv[4]]])


# Index pairs of the in-plane block plus (3,3): the five independent entries of F, Fv.
COMPONENTS = ((0, 0), (0, 1), (1, 0), (1, 1), (2, 2))


def components(T):
    """The five entries of a block-structured 3x3 tensor as a vector."""
    return ufl.as_vector([T[i, j] for i, j in COMPONENTS])


def isochoric(F):
    """Flory split F = J^(1/3) F̄ (eq 2): returns F̄ = J^(-1/3) F."""
    return ufl.det(F) ** (-1.0 / 3.0) * F


def modified_deformation_gradient(F, Jt, plane_strain):
    """F̃ with det F̃ = J̃ that keeps F's kinematic class (three-field).

    Plane strain: F̃ = (J̃/J)^(1/2) F on the in-plane block, F̃33 = 1. F33 = 1
    is a constraint of the kinematics, so the volume correction can only act
    in the plane, and det F̃ = J̃ then asks for the exponent 1/2 (the plane-
    strain F-bar). The 3D rule (J̃/J)^(1/3) F would give F̃33 = (J̃/J)^(1/3) ≠ 1:
    a point whose det F falls inside a cell at fixed J̃ would behave like an
    incompressible point free to stretch out of the plane, whose electro-
    mechanical pull-in comes at about half the field of a plane-strain point.
    With the in-plane rule F̃ has the in-plane shape F/√J of F; a mode of
    det F inside a cell that keeps the shape (locally conformal, F = α(X) R(X))
    is invisible to F̃ except for its rotation R, which turns the material
    against its director; the Maxwell branches see F̃ as well (`lce_core.fem.forms`).

    Plane stress: F33 is a field of its own and (J̃/J)^(1/3) F, the 3D rule.
    """
    if not plane_strain:
        return (Jt / ufl.det(F)) ** (1.0 / 3.0) * F
    a = ufl.sqrt(Jt / ufl.det(F))
    return ufl.as_matrix([[a * F[0, 0], a * F[0, 1], 0.0], [a * F[1, 0], a * F[1, 1], 0.0], [0.0, 0.0, 1.0]])


def director(theta):
    """n = (cos θ, sin θ, 0) (D.1)."""
    return ufl.as_vector([ufl.cos(theta), ufl.sin(theta), 0.0])


def rotated_director(theta):
    """U n = ∂n/∂θ with U the dual of e3 (D.1, D.2)."""
    return ufl.as_vector([-ufl.sin(theta), ufl.cos(theta), 0.0])


def gradient3(v2):
    """A 2D gradient vector embedded in 3D (no out-of-plane variation)."""
    return ufl.as_vector([v2[0], v2[1], 0.0])


def shape_tensor_inverse(n, r):
    """l^{-1}/r_⊥^{-1} = I + (1/r - 1) n⊗n (eq 62).

    r_⊥ cancels in K̄ = l^{-1} F̄ l0 F̄^T, so the scaled tensors are enough.
    """
    return ufl.Identity(3) + (1.0 / r - 1.0) * ufl.outer(n, n)


def shape_tensor(n0, r):
    """l0/r_⊥ = I + (r - 1) n0⊗n0 (eq 62)."""
    return ufl.Identity(3) + (r - 1.0) * ufl.outer(n0, n0)


# -- the same block structure on numpy arrays of point values (N, 5) ----------
def block_matrix(v):
    """(N, 5) block entries → (N, 3, 3)."""
    M = np.zeros((v.shape[0], 3, 3))
    for k, (i, j) in enumerate(COMPONENTS):
        M[:, i, j] = v[:, k]
    return M


def block_entries(M):
    """(N, 3, 3) → (N, 5) block entries."""
    return np.stack([M[:, i, j] for i, j in COMPONENTS], axis=1)


def block_det(v):
    """det of block tensors from their entries (..., ≥5): (F11 F22 - F12 F21) F33."""
    return (v[..., 0] * v[..., 3] - v[..., 1] * v[..., 2]) * v[..., 4]
