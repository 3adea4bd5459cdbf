"""The discrete inf-sup constant of a displacement/pressure pair on a mesh.

For a displacement space V_h (vector-valued) and a pressure space Q_h the
Ladyzhenskaya–Babuška–Brezzi constant of the pair is

    β_h = inf_{q ∈ Q_h} sup_{v ∈ V_h} ∫ q div v / (‖q‖_0 |v|_V).

With the stiffness K of the V-norm, the coupling B_ij = ∫ q_i div v_j and
the L² mass M of Q_h, β_h² is the smallest eigenvalue μ of

    B K⁻¹ Bᵀ p = μ M p

that does not belong to the kernel of Bᵀ (the numerical inf-sup test of
Chapelle & Bathe, "The inf-sup test", Comput. Struct. 47 (1993) 537–545).
Two norms:

- ``clamped`` (the Stokes setting): |v|_V = ‖∇v‖_0 on V_h ∩ H¹_0 (u = 0 on
  the whole boundary). The constant pressure is then in the kernel
  (∫ div v = ∮ v·n = 0), and μ ≤ 1 since ‖div v‖_0 ≤ ‖∇v‖_0 on H¹_0.
- ``free``: the full H¹ norm ‖∇v‖_0² + ‖v‖_0² and no boundary condition;
  nothing is expected in the kernel.

μ lies in [0, 1] (clamped) or [0, 2] (free: ‖div v‖_0² ≤ 2 ‖∇v‖_0²), and
every eigenvalue below an absolute `zero_tol` (1e-8) counts as a kernel
mode; round-off leaves them at 1e-15.
Beyond the expected ones (the constant, when clamped) they are spurious
pressure modes: the pair then has β_h = 0 on that mesh in the strict sense,
and `InfSup.beta` is the Chapelle–Bathe value on the complement of the
kernel. A stable pair (Boffi, Brezzi & Fortin, Mixed Finite Element Methods
and Applications, Springer 2013, ch. 8) has no spurious mode and a β_h
bounded below as h → 0; an unstable one has spurious modes, or a β_h that
falls with h (P2/P1-disc on triangles: which it is depends on the mesh).

The named pairs (`PAIRS`, by cell):

- triangles: ``P2/P1`` Taylor–Hood (stable); ``P2/P0`` (stable);
  ``P2/P1-disc``, the Scott–Vogelius pair P_k/P_{k-1}-disc at k = 2 (stable
  for k ≥ 4 on meshes without singular vertices, Scott & Vogelius, M2AN 19
  (1985) 111–143; at k = 2 not on general meshes: on the 'right'-diagonal
  squares spurious modes at the corners and β_h = O(h), on criss-cross
  meshes one spurious mode at every crossing, a singular vertex);
  ``P2+B3/P1-disc``, P2 enriched with the cubic bubble, the
  Crouzeix–Raviart element (RAIRO R-3 (1973) 33–75; stable: P2 controls
  the cell means of q, as P2/P0 does, and on each cell the bubble b the
  rest q1, since v = b ∇q1 gives ∫ q1 div v = -∫ b |∇q1|²);
- quadrilaterals: ``Q2/Q1`` Taylor–Hood; ``Q2/P1-disc`` (basix DPC 1: 1, X,
  Y per cell; stable); ``Q2/Q1-disc`` (DG 1: with the bilinear XY mode).

scipy on the assembled matrices: dense eigh of the Schur complement (every
eigenvalue; a few thousand pressure dofs), or shift-invert Lanczos for the
smallest few (`inf_sup(method="sparse")`). Serial meshes only.
"""

from __future__ import annotations

from dataclasses import dataclass

import basix
import basix.ufl
import numpy as np
import scipy.linalg
import scipy.sparse
import scipy.sparse.linalg
import ufl
from dolfinx import fem
from dolfinx import mesh as dmesh
from dolfinx.fem import petsc as fem_petsc

NORMS = ("clamped", "free")


def _lagrange(cell, degree):
    return basix.ufl.element("Lagrange", cell, degree, shape=(2,))


def _bubble_enriched(cell):
    """P2 ⊕ cubic bubble, vector-valued: the Crouzeix–Raviart displacement space."""
    scalar = basix.ufl.enriched_element([basix.ufl.element("Lagrange", cell, 2), basix.ufl.element("Bubble", cell, 3)])
    return basix.ufl.blocked_element(scalar, shape=(2,))


# name → (cell, displacement element(cell), pressure element(cell))
_T, _Q = basix.CellType.triangle, basix.CellType.quadrilateral
PAIRS = {
    "P2/P1": (_T, lambda c: _lagrange(c, 2), lambda c: basix.ufl.element("Lagrange", c, 1)),
    "P2/P0": (_T, lambda c: _lagrange(c, 2), lambda c: basix.ufl.element("DG", c, 0)),
    "P2/P1-disc": (_T, lambda c: _lagrange(c, 2), lambda c: basix.ufl.element("DG", c, 1)),
    "P2+B3/P1-disc": (_T, _bubble_enriched, lambda c: basix.ufl.element("DG", c, 1)),
    "Q2/Q1": (_Q, lambda c: _lagrange(c, 2), lambda c: basix.ufl.element("Lagrange", c, 1)),
    "Q2/P1-disc": (_Q, lambda c: _lagrange(c, 2), lambda c: basix.ufl.element("DPC", c, 1)),
    "Q2/Q1-disc": (_Q, lambda c: _lagrange(c, 2), lambda c: basix.ufl.element("DG", c, 1)),
}


def pair_elements(name: str):
    """(cell type, displacement element, pressure element) of a named pair of `PAIRS`."""
    cell, make_u, make_p = PAIRS[name]
    return cell, make_u(cell), make_p(cell)


@dataclass(frozen=True)
class InfSup:
    """What the inf-sup test found on one mesh.

    beta: √μ of the smallest eigenvalue μ outside the kernel; kernel: the
    number of eigenvalues counted as zero; spurious: kernel minus the expected
    ones (1 when clamped, the constant); eigenvalues: the smallest few μ,
    ascending; velocity_dofs, pressure_dofs: the sizes of the problem (free
    displacement dofs, pressure dofs).
    """

    beta: float
    kernel: int
    spurious: int
    eigenvalues: np.ndarray
    velocity_dofs: int
    pressure_dofs: int


def _csr(form):
    """A bilinear form assembled by PETSc (rectangular and blocked alike), as scipy CSR."""
    A = fem_petsc.assemble_matrix(fem.form(form))
    A.assemble()
    indptr, indices, data = A.getValuesCSR()
    out = scipy.sparse.csr_matrix((data, indices, indptr), shape=A.getSize())
    A.destroy()
    return out


def _boundary_dofs(V):
    """Unrolled dofs of V on the exterior facets (every component)."""
    msh = V.mesh
    fdim = msh.topology.dim - 1
    msh.topology.create_connectivity(fdim, msh.topology.dim)
    blocks = fem.locate_dofs_topological(V, fdim, dmesh.exterior_facet_indices(msh.topology))
    bs = V.dofmap.index_map_bs
    return (bs * np.asarray(blocks)[:, None] + np.arange(bs)).ravel()


def operators(msh, u_element, p_element, norm: str = "clamped"):
    """(K, B, M), sparse: the V-norm stiffness and the coupling ∫ q div v on the free
    displacement dofs, and the pressure mass, of a pair on a serial mesh."""
    if norm not in NORMS:
        raise ValueError(f"norm must be one of {', '.join(NORMS)}, got {norm!r}")
    if msh.comm.size > 1:
        raise ValueError("the inf-sup test assembles on one rank: give it a serial mesh")
    V, Q = fem.functionspace(msh, u_element), fem.functionspace(msh, p_element)
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    p, q = ufl.TrialFunction(Q), ufl.TestFunction(Q)
    stiffness = ufl.inner(ufl.grad(u), ufl.grad(v)) * ufl.dx
    if norm == "free":
        stiffness += ufl.inner(u, v) * ufl.dx
    K, B, M = _csr(stiffness), _csr(q * ufl.div(u) * ufl.dx), _csr(p * q * ufl.dx)
    free = np.ones(K.shape[0], dtype=bool)
    if norm == "clamped":
        free[_boundary_dofs(V)] = False
    return K[free][:, free].tocsc(), B[:, free].tocsr(), M.tocsc()


def _dense_eigenvalues(K, B, M):
    """Every μ of B K⁻¹ Bᵀ p = μ M p, ascending (dense Schur complement)."""
    X = scipy.sparse.linalg.splu(K).solve(B.T.toarray())  # K⁻¹ Bᵀ
    S = B @ X
    return scipy.linalg.eigh(0.5 * (S + S.T), M.toarray(), eigvals_only=True)


def _smallest_eigenvalues(K, B, M, k, shift=-1e-3):
    """The k smallest μ, ascending, by shift-invert Lanczos about σ = `shift` < 0.

    (S - σM)⁻¹ with S = B K⁻¹ Bᵀ is applied through one sparse LU of the
    saddle-point matrix [[K, Bᵀ], [B, σM]]: its solution for the right-hand
    side (0, -r) has the pressure part y = (S - σM)⁻¹ r. With σ < 0 both
    S - σM and the saddle matrix are nonsingular, whatever the kernel.
    """
    n, m = K.shape[0], M.shape[0]
    lu = scipy.sparse.linalg.splu(scipy.sparse.bmat([[K, B.T], [B, shift * M]], format="csc"))
    klu = scipy.sparse.linalg.splu(K)
    S = scipy.sparse.linalg.LinearOperator((m, m), matvec=lambda x: B @ klu.solve(B.T @ x), dtype=float)

    def inverse(r):
        return lu.solve(np.concatenate([np.zeros(n), -np.ravel(r)]))[n:]

    OPinv = scipy.sparse.linalg.LinearOperator((m, m), matvec=inverse, dtype=float)
    mu = scipy.sparse.linalg.eigsh(S, k=k, M=M, sigma=shift, OPinv=OPinv, which="LM", return_eigenvectors=False)
    return np.sort(mu)


def inf_sup(
    msh, u_element, p_element, norm: str = "clamped", method: str = "dense", keep: int = 8, zero_tol: float = 1e-8
) -> InfSup:
    """The discrete inf-sup constant of the pair (u_element, p_element) on `msh`
    (see the module docstring).

    method "dense": every eigenvalue (scipy.linalg.eigh on the Schur
    complement; up to a few thousand pressure dofs), and the kernel counted
    exactly. "sparse": the `keep` smallest by shift-invert Lanczos (ARPACK),
    for larger meshes; the kernel is then counted among those `keep` only,
    and a `keep` that the kernel fills is refused. μ lies in [0, 1] (clamped)
    or [0, 2] (free), so `zero_tol` is absolute.
    """
    K, B, M = operators(msh, u_element, p_element, norm)
    if method == "dense":
        mu = _dense_eigenvalues(K, B, M)
    elif method == "sparse":
        mu = _smallest_eigenvalues(K, B, M, min(keep, M.shape[0] - 1))
    else:
        raise ValueError(f"method must be dense or sparse, got {method!r}")
    kernel = int(np.count_nonzero(mu < zero_tol))
    if kernel == mu.size and method == "sparse":
        raise ValueError(f"the {mu.size} smallest eigenvalues are all in the kernel: ask for more (keep)")
    return InfSup(
        beta=float(np.sqrt(mu[kernel])) if kernel < mu.size else 0.0,
        kernel=kernel,
        spurious=kernel - (1 if norm == "clamped" else 0),
        eigenvalues=mu[:keep].copy(),
        velocity_dofs=int(K.shape[0]),
        pressure_dofs=int(M.shape[0]),
    )
