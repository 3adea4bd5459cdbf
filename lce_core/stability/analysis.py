"""Stability of one state: the unstable count by inertia, the lowest eigenpairs by SLEPc.

The operator is the symmetric part S of the quasi-static tangent, a
saddle-point matrix (`lce_core.stability.tangent`). By Sylvester's law of
inertia its LDLᵀ factor has the n_p + n_φ,free negatives the saddle point
owes plus one per unstable direction of the Hessian reduced on (u, θ), so

    unstable count = negatives of LDLᵀ(S) - n_p - n_φ,free,

and the reduced Hessian's eigenpairs are those of the pencil (S, B), B the L²
mass on u and θ. `inertia` mode counts only (one factorisation per state);
`eigen` mode also solves for the eigenpairs nearest zero by shift-invert,
whose factorisation of S at σ = 0 gives the count as well. The MUMPS
controls of both factorisations are those of `lce_core.solve.mumps`. At a
critical point's bracket only, the full non-symmetric tangent A is looked at as
well: its eigenvalue nearest zero (an LU of A) and the skew coupling of the two
lowest modes of S.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from petsc4py import PETSc
from slepc4py import SLEPc

from lce_core.solve import mumps
from lce_core.stability.classify import ModeClassifier
from lce_core.stability.tangent import QuasiStaticTangent

MODES = ("off", "inertia", "eigen")
MAX_NEGATIVE_PAIRS = 8  # negative eigenpairs sought at most beyond the n_eigs nearest zero (`_eigen`)


@dataclass
class Assessment:
    """Stability of one state: unstable count, lowest eigenvalues, skew part."""

    unstable_count: int
    eigenvalues: np.ndarray  # lowest reduced-Hessian eigenvalues (NaN: not computed)
    asymmetry: float  # ‖A - Aᵀ‖_F / ‖A + Aᵀ‖_F
    vectors: list = field(default_factory=list, repr=False)  # eigenvectors (PETSc Vec in W)
    values: list = field(default_factory=list)  # their eigenvalues (all computed)
    mass: object = field(default=None, repr=False)  # B of the pencil, for comparing modes (None: identity)

    def negative(self):
        """(eigenvalue, eigenvector) of every computed negative eigenvalue."""
        return [(lam, v) for lam, v in zip(self.values, self.vectors) if lam < 0]


class StabilityAnalysis:
    """Inertia count and lowest eigenpairs of the quasi-static tangent of a solver's state."""

    def __init__(self, solver, mode: str, n_eigs: int = 4, dt: float | None = None, tangent=None):
        if mode not in MODES[1:]:
            raise ValueError(f"stability mode must be one of {', '.join(MODES[1:])}, got {mode!r}")
        self.solver = solver
        self.mode = mode
        self.n_eigs = n_eigs
        self.comm = solver.comm
        # the operator: by default the quasi-static step tangent, its branches condensed
        # over dt (None: the last step's); or any SymmetricTangent (e.g. a RateTangent)
        self.tangent = QuasiStaticTangent(solver, dt) if tangent is None else tangent
        self.A, self.B = self.tangent.A, self.tangent.B
        self.expected_negatives = self.tangent.saddle_negatives
        self.classifier = ModeClassifier(solver, self.B)
        self._ksp = None
        self._eps = None
        self._eps_full = None  # the non-symmetric pencil (A, B), solved at critical points only
        # the negative eigenvectors of the last assessment with all_negative, and its count
        self.negative_modes, self.negative_count = None, -1

    def quasi_static_tangent(self):
        """(S, asymmetry) at the solver's state (`QuasiStaticTangent.assemble`)."""
        return self.tangent.assemble()

    # ------------------------------------------------------------ assess
    def assess(self, eigen: bool | None = None, all_negative: bool = False) -> Assessment:
        """Unstable count of the current (converged) state; eigenpairs in `eigen` mode
        (the few nearest zero; with `all_negative`, every negative one as well)."""
        eigen = (self.mode == "eigen") if eigen is None else eigen
        S, asym = self.quasi_static_tangent()
        vals = np.full(self.n_eigs, np.nan)
        pairs = []
        if eigen or all_negative:
            nneg, vals, pairs = self._eigen(S, all_negative)
            if all_negative:
                self.negative_modes = [v for lam, v in pairs if lam < 0]
                self.negative_count = nneg - self.expected_negatives
        else:
            nneg = self._inertia(S)
        return Assessment(
            nneg - self.expected_negatives, vals, asym, [v for _, v in pairs], [lam for lam, _ in pairs], self.B
        )

    def _inertia(self, S):
        """Negatives of the LDLᵀ factor of S (the persistent KSP reuses its symbolic analysis)."""
        if self._ksp is None:
            self._ksp = PETSc.KSP().create(self.comm)
            mumps.use_ldlt(self._ksp, "lce_inertia_")
        self._ksp.setOperators(S)
        self._ksp.setUp()
        nneg, _, _ = self._ksp.getPC().getFactorMatrix().getInertia()
        return int(nneg)

    def _eigen(self, S, all_negative=False):
        """Eigenpairs of the pencil (S, B) nearest zero, by shift-invert.

        The factorisation of S - σB that the spectral transform makes also gives
        the inertia: at σ = 0 the unstable count, so eigen mode factorises once
        per state. A shift-invert solve finds the eigenvalues nearest σ; with
        `all_negative` (at a critical point), when the count says there are
        negative eigenvalues that the solve at σ = 0 did not reach (a mode that
        lost its stiffness abruptly), σ moves down (-0.01, -0.1, ... in units of
        μ0/Ly²) until all of them are found, or MAX_NEGATIVE_PAIRS of them.

        That cap matters where director folds pile up: at slow ramps the nearly
        pointwise θ balance folds node after node, and the count reaches tens
        of negative eigenvalues clustered far below zero: asking Krylov-Schur for
        all of them is prohibitively slow (docs/performance.md). The mode that
        has just crossed is among those nearest zero, which the solve at σ = 0
        finds first.
        """
        if self._eps is None:
            eps = SLEPc.EPS().create(self.comm)
            eps.setProblemType(SLEPc.EPS.ProblemType.GHEP)  # B is only semi-definite: purified
            eps.setWhichEigenpairs(SLEPc.EPS.Which.TARGET_REAL)
            # The pencil is symmetric, so an eigenvalue's error is of the order of the square
            # of its residual: 1e-6 gives eigenvalues to ~1e-11 relative (measured on
            # buckling-published against 1e-8) in 2 restarts instead of 3.
            eps.setTolerances(1e-6, 500)
            eps.getST().setType(SLEPc.ST.Type.SINVERT)
            # S - σB at σ < 0: B's pattern is a subset of S's
            eps.getST().setMatStructure(PETSc.Mat.Structure.SUBSET_NONZERO_PATTERN)
            mumps.use_ldlt(eps.getST().getKSP(), "lce_eigen_")
            self._eps = eps
        eps = self._eps
        eps.setOperators(S, self.B)
        nneg, unstable, pairs = None, 0, []
        for sigma in (0.0, -1e-2, -1e-1, -1.0, -10.0, -100.0)[: None if all_negative else 1]:
            eps.setTarget(sigma)
            eps.getST().setShift(sigma)
            wanted = min(unstable, MAX_NEGATIVE_PAIRS) if all_negative else 0
            eps.setDimensions(self.n_eigs + wanted, PETSc.DECIDE)
            eps.solve()
            if nneg is None:
                nneg, _, _ = eps.getST().getKSP().getPC().getFactorMatrix().getInertia()
                unstable = int(nneg) - self.expected_negatives
            pairs = []
            for i in range(eps.getConverged()):
                v = S.createVecRight()
                pairs.append((eps.getEigenpair(i, v).real, v))
            pairs.sort(key=lambda p: p[0])
            if sum(1 for lam, _ in pairs if lam < 0) >= min(unstable, MAX_NEGATIVE_PAIRS):
                break
        # beyond the cap, the negative pairs farthest below zero are dropped (ascending order)
        negative = sum(1 for lam, _ in pairs if lam < 0)
        pairs = pairs[max(negative - MAX_NEGATIVE_PAIRS, 0) :]
        pairs = pairs[: max(self.n_eigs, min(unstable, MAX_NEGATIVE_PAIRS))]
        vals = np.full(self.n_eigs, np.nan)
        k = min(len(pairs), self.n_eigs)
        vals[:k] = [p[0] for p in pairs[:k]]
        return int(nneg), vals, pairs

    # ------------------------------------------------------------ the full, non-symmetric A
    def nonsymmetric_eigenvalue(self) -> complex:
        """The eigenvalue nearest zero of the pencil (A, B), A the full tangent of the last
        assessment (`assess` assembles it), by shift-invert on an LU of A.

        The energy test sees only the symmetric part; the dynamics of the step
        (A δw = 0 has a nonzero solution) sees A itself. Where the two disagree near
        a crossing the skew part matters (docs/stability.md). One LU and a few
        Krylov-Schur iterations: done at a critical point's bracket only. NaN when
        the solve fails or does not converge.
        """
        if self._eps_full is None:
            eps = SLEPc.EPS().create(self.comm)
            eps.setProblemType(SLEPc.EPS.ProblemType.GNHEP)
            eps.setWhichEigenpairs(SLEPc.EPS.Which.TARGET_MAGNITUDE)
            eps.setTarget(0.0)
            eps.setDimensions(2, PETSc.DECIDE)
            eps.setTolerances(1e-8, 500)
            st = eps.getST()
            st.setType(SLEPc.ST.Type.SINVERT)
            st.setShift(0.0)
            mumps.use_lu(st.getKSP())
            self._eps_full = eps
        eps = self._eps_full
        eps.setOperators(self.tangent.A, self.B)
        try:
            eps.solve()
        except PETSc.Error:
            return complex(math.nan, 0.0)
        values = [eps.getEigenvalue(i) for i in range(eps.getConverged())]
        return min(values, key=abs) if values else complex(math.nan, 0.0)

    def skew_coupling(self, v1, v2) -> float:
        """(v1ᵀ A v2 - v2ᵀ A v1) / (2 ‖v1‖_B ‖v2‖_B), A the full tangent of the last assessment.

        For two B-orthogonal eigenvectors of the symmetric part this is the skew entry
        κ of A restricted to their span, [[λ1, κ], [-κ, λ2]] in the units of the
        eigenvalues: its eigenvalues are real while |κ| < |λ2 - λ1|/2 and a complex
        pair beyond (a clustered pair is the first to be coupled).
        """
        A, B = self.tangent.A, self.B
        Av1, Av2, Bv1, Bv2 = A.createVecLeft(), A.createVecLeft(), B.createVecLeft(), B.createVecLeft()
        A.mult(v1, Av1)
        A.mult(v2, Av2)
        B.mult(v1, Bv1)
        B.mult(v2, Bv2)
        skew = v1.dot(Av2) - v2.dot(Av1)
        norm = math.sqrt(max(v1.dot(Bv1) * v2.dot(Bv2), 1e-300))
        for v in (Av1, Av2, Bv1, Bv2):
            v.destroy()
        return 0.5 * skew / norm

    # ------------------------------------------------------------ modes
    def classify(self, vec) -> dict:
        """Kind of instability an eigenvector describes (`classify.ModeClassifier`)."""
        return self.classifier.classify(vec)

    def destroy(self):
        for obj in (self._ksp, self._eps, self._eps_full):
            if obj is not None:
                obj.destroy()
        self.tangent.destroy()
